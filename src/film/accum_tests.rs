//! The film's exactness: any grouping of passes gives the same bits.

use super::*;
use crate::film::sums::to_fixed;
use crate::film::{ErrorGroups, Layer, MAX_SAMPLE, StateReader, rgb_of, write_state};
use rand_core::Rng;

/// Deterministic samples with a wide dynamic range: mostly 0..1, some fireflies up to
/// 1e6, some tiny values, and a NaN now and then.
fn sample(pixel: usize, pass: u32) -> Vec3 {
    let mut rng = rand_pcg::Pcg32::new(pixel as u64 * 7919 + u64::from(pass), 0xda3e39cb94b95bdb);
    let mut u = || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
    let kind = u();
    let scale = if kind < 0.02 {
        1e6
    } else if kind < 0.1 {
        1e-9
    } else {
        1.0
    };
    if kind > 0.995 {
        return Vec3::new(f32::NAN, 0.0, 0.0);
    }
    Vec3::new(u() * scale, u() * scale, u() * scale)
}

fn pass_samples(w: usize, h: usize, pass: u32) -> Vec<Vec3> {
    (0..w * h).map(|i| sample(i, pass)).collect()
}

/// A deterministic first visible surface: some misses, some far depths.
fn surface(pixel: usize, pass: u32) -> SurfaceSample {
    let mut rng = rand_pcg::Pcg32::new(pixel as u64 * 31 + u64::from(pass), 0x5851f42d4c957f2d);
    let mut u = || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
    if u() < 0.2 {
        return SurfaceSample::MISS;
    }
    SurfaceSample {
        albedo: Vec3::new(u(), u(), u()),
        normal: Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize(),
        depth: u() * 1e3 + if u() < 0.1 { 1e20 } else { 0.0 },
    }
}

/// A film of the given passes in one error group, recording the surface layers too.
fn film_of(w: usize, h: usize, passes: impl IntoIterator<Item = u32>) -> Film {
    film_in(ErrorGroups::One, w, h, passes)
}

/// [`film_of`] in `groups`.
fn film_in(groups: ErrorGroups, w: usize, h: usize, passes: impl IntoIterator<Item = u32>) -> Film {
    let mut f = Film::with_layout(w, h, true, groups);
    for p in passes {
        let surfaces: Vec<SurfaceSample> = (0..w * h).map(|i| surface(i, p)).collect();
        f.add_pass(p, &pass_samples(w, h, p), Some(&surfaces));
    }
    f
}

/// Writes each film as a state and merges the files in the given order.
fn merged(films: &[Film], order: &[usize]) -> Film {
    let dir = tempfile::tempdir().expect("tempdir");
    let header = crate::film::state::test_header(films[0].width(), films[0].height(), 64);
    let (w, h, groups) = (films[0].width(), films[0].height(), films[0].error_groups());
    let mut out = Film::with_layout(w, h, true, groups);
    for &i in order {
        let path = dir.path().join(format!("s{i}.plstate"));
        write_state(&films[i], &header, &path).expect("write state");
        StateReader::open(&path)
            .expect("open state")
            .add_into(&mut out)
            .expect("merge");
    }
    out
}

fn assert_same_bits(a: &Film, b: &Film, what: &str) {
    assert_eq!(a.error_groups(), b.error_groups(), "{what}: error groups");
    assert_eq!(a.sums(), b.sums(), "{what}: sums");
    assert_eq!(a.surface_sums(), b.surface_sums(), "{what}: surface sums");
    assert_eq!(a.dropped, b.dropped, "{what}: dropped samples");
    assert_eq!(a.first_dropped, b.first_dropped, "{what}: first dropped");
    assert_eq!(a.pass_set(), b.pass_set(), "{what}: passes");
    let (ma, mb) = (a.mean(), b.mean());
    let bits = |m: &Image| -> Vec<u32> { m.data.iter().flatten().map(|c| c.to_bits()).collect() };
    assert_eq!(bits(&ma), bits(&mb), "{what}: image bits");
    for layer in Layer::ALL {
        let (la, lb) = (a.layer_image(layer), b.layer_image(layer));
        // One group gives no variance layer; every other layer is there.
        assert_eq!(
            la.is_some(),
            layer != Layer::Variance || a.estimates_error(),
            "{what}: {} layer",
            layer.name()
        );
        assert_eq!(
            la.as_ref().map(bits),
            lb.as_ref().map(bits),
            "{what}: {} layer bits",
            layer.name()
        );
    }
}

#[test]
fn any_split_and_merge_order_gives_the_same_bits() {
    let (w, h) = (9, 7);
    for groups in ErrorGroups::ALL {
        let whole = film_in(groups, w, h, 0..64);
        assert!(whole.dropped() > 0, "the samples include NaNs");
        // Passes added in reverse order, in one film.
        assert_same_bits(
            &whole,
            &film_in(groups, w, h, (0..64).rev()),
            &format!("{groups} groups, reversed"),
        );
        for (split, order) in [
            (std::iter::once(0..64).collect::<Vec<_>>(), vec![0]),
            (vec![0..1, 1..64], vec![1, 0]),
            (vec![0..13, 13..30, 30..64], vec![2, 0, 1]),
            (vec![0..13, 13..30, 30..64], vec![0, 1, 2]),
        ] {
            let films: Vec<Film> = split
                .iter()
                .map(|r| film_in(groups, w, h, r.clone()))
                .collect();
            assert_same_bits(
                &whole,
                &merged(&films, &order),
                &format!("{groups} groups, {split:?} in order {order:?}"),
            );
        }
    }
}

#[test]
fn the_group_count_changes_no_bit_of_the_image_of_the_same_samples() {
    // The image is the sum over groups: the same samples in one group or four give the
    // same integers, so the same mean bits and the same layers (so the independent
    // sampler, whose numbers do not depend on the groups, renders the same image).
    let (w, h) = (9, 7);
    let (one, four) = (
        film_of(w, h, 0..37),
        film_in(ErrorGroups::Four, w, h, 0..37),
    );
    let bits = |m: &Image| -> Vec<u32> { m.data.iter().flatten().map(|c| c.to_bits()).collect() };
    assert_eq!(bits(&one.mean()), bits(&four.mean()));
    for layer in [Layer::Albedo, Layer::Normal, Layer::Depth] {
        assert_eq!(
            bits(&one.layer_image(layer).unwrap()),
            bits(&four.layer_image(layer).unwrap())
        );
    }
    assert_eq!(one.dropped(), four.dropped());
    assert_eq!(one.first_dropped(), four.first_dropped());
    for i in 0..w * h {
        assert_eq!(
            rgb_of(one.pixel_sums(i)),
            rgb_of(four.pixel_sums(i)),
            "pixel {i}"
        );
        assert_eq!(one.pixel_sums(i).len(), 1);
        assert_eq!(four.pixel_sums(i).len(), 4);
    }
    // A film allocates 48 bytes of image sums per pixel and group.
    assert_eq!(std::mem::size_of_val(one.sums()), 48 * w * h);
    assert_eq!(std::mem::size_of_val(four.sums()), 4 * 48 * w * h);
    // A film of four groups takes a state of one only as the error it is.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("one.plstate");
    write_state(&one, &crate::film::state::test_header(w, h, 64), &path).unwrap();
    let mut other = Film::with_layout(w, h, true, ErrorGroups::Four);
    let e = StateReader::open(&path)
        .unwrap()
        .add_into(&mut other)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(
            "one.plstate: the file holds 1 error group and the render it joins 4 error groups"
        ),
        "{e}"
    );
}

/// The same sums in f64, as the film kept them before, do depend on the order: the
/// fixed-point scheme is what makes the test above pass (not the samples being easy).
#[test]
fn f64_sums_of_the_same_samples_depend_on_the_order() {
    let (w, h) = (9, 7);
    let sum = |order: &mut dyn Iterator<Item = u32>| -> Vec<f64> {
        let mut s = vec![0.0f64; w * h];
        for p in order {
            for (i, v) in pass_samples(w, h, p).iter().enumerate() {
                if v.is_finite() {
                    s[i] += f64::from(v.x);
                }
            }
        }
        s
    };
    assert_ne!(sum(&mut (0..64)), sum(&mut (0..64).rev()));
}

#[test]
fn mean_of_many_passes_is_exact() {
    // Alternating 0.1 and 1e4 (fireflies) over 20 000 passes: the mean is (0.1 + 1e4) / 2
    // of the f32 inputs; only the final rounding to f32 remains.
    let mut film = Film::new(3, 2);
    let (lo, hi) = (0.1f32, 1.0e4f32);
    for i in 0..20_000u32 {
        let v = if i % 2 == 0 { lo } else { hi };
        film.add_pass(i, &[Vec3::splat(v); 6], None);
    }
    let exact = ((f64::from(lo) + f64::from(hi)) / 2.0) as f32;
    for p in &film.mean().data {
        for &c in p {
            assert!((c - exact).abs() <= exact * f32::EPSILON, "{c} vs {exact}");
        }
    }
}

#[test]
fn bad_samples_are_dropped_and_located() {
    let mut film = Film::new(2, 2);
    let big = MAX_SAMPLE;
    let below = f32::from_bits(MAX_SAMPLE.to_bits() - 1);
    assert_eq!(film.add_pass(5, &[Vec3::splat(1.0); 4], None), 0);
    assert_eq!(
        film.add_pass(
            3,
            &[
                Vec3::ONE,
                Vec3::new(0.0, big, 0.0),
                Vec3::ONE,
                Vec3::splat(below)
            ],
            None
        ),
        1
    );
    assert_eq!(
        film.add_pass(
            9,
            &[
                Vec3::splat(f32::NAN),
                Vec3::ONE,
                Vec3::new(0.0, 0.0, f32::NEG_INFINITY),
                Vec3::ONE
            ],
            None
        ),
        2
    );
    assert_eq!(film.dropped(), 3);
    // Lowest pass first: pass 3, pixel 1 = column 1 of film row 0, the picture's bottom row.
    assert_eq!(film.first_dropped(), Some((1, 1, 3)));
    let img = film.mean();
    // Bottom row (image row 1): pixel 0 has 2 of 3 samples, pixel 1 has 2 of 3.
    assert_eq!(img.get(0, 1), [1.0; 3]);
    assert_eq!(img.get(1, 1), [1.0; 3]);
    // Top row: pixel 3 holds the largest sample kept.
    let kept = ((2.0 + f64::from(below)) / 3.0) as f32;
    assert_eq!(img.get(1, 0), [kept; 3]);
}

#[test]
fn pass_sets_join_and_refuse_overlaps() {
    let mut s = PassSet::new();
    s.insert(10..20).unwrap();
    s.insert(0..5).unwrap();
    s.insert(5..10).unwrap();
    assert_eq!(
        s.ranges().to_vec(),
        std::iter::once(0..20).collect::<Vec<_>>()
    );
    assert_eq!(s.insert(19..25), Err(0..20));
    s.insert(30..40).unwrap();
    assert_eq!(s.count(), 30);
    assert_eq!(s.to_string(), "0..20, 30..40");
    assert_eq!(s.missing(64).to_string(), "20..30, 40..64");
    assert_eq!(s.missing(35).to_string(), "20..30");
    assert!(s.contains(39) && !s.contains(40));
}

#[test]
fn merging_overflowing_sums_is_an_error() {
    use crate::film::sums::{GROUP_BYTES, checked_add_groups, read_group_le, write_groups_le};
    let p = [
        [0, 1, 2],
        [3, 4, 5],
        [i128::MAX - 5, 0, 0],
        [-7, i128::MIN, 8],
    ];
    let mut one = [[0i128; 3]; 4];
    one[2] = [6, 0, 0];
    assert_eq!(checked_add_groups(&mut p.clone(), &one), None);
    let mut q = p;
    assert_eq!(checked_add_groups(&mut q, &[[0; 3]; 4]), Some(()));
    assert_eq!(q, p);
    let mut b = Vec::new();
    write_groups_le(&p, &mut b);
    assert_eq!(b.len(), 4 * GROUP_BYTES);
    let back: Vec<[i128; 3]> = b.chunks_exact(GROUP_BYTES).map(read_group_le).collect();
    assert_eq!(back, p);
    let s = SurfaceSums {
        albedo: [1, -2, 3],
        normal: [i128::MIN, 0, i128::MAX],
        depth: 7,
        hits: u64::MAX,
    };
    let mut b = Vec::new();
    s.write_le(&mut b);
    assert_eq!(b.len(), SurfaceSums::BYTES);
    assert_eq!(SurfaceSums::read_le(&b), s);
    assert_eq!(s.checked_add(&s), None);
}

#[test]
fn fixed_point_conversion_matches_its_definition() {
    let reference = |v: f32| (f64::from(v) * (1u64 << 40) as f64).round_ties_even() as i128;
    let mut rng = rand_pcg::Pcg32::new(1, 2);
    let check = |v: f32| {
        assert_eq!(to_fixed(v), reference(v), "{v:e} ({:#x})", v.to_bits());
    };
    // Every exponent, from subnormals to just below 2^55, both signs, random mantissas;
    // and the ties: odd multiples of half a quantum.
    for exp in 0..(127 + 55) {
        for _ in 0..200 {
            let bits = (exp << 23) | (rng.next_u32() & 0x7f_ffff);
            check(f32::from_bits(bits));
            check(-f32::from_bits(bits));
        }
    }
    for k in [1u32, 3, 5, 7, 1001, 1 << 20 | 1] {
        check(k as f32 * 2f32.powi(-41));
        check(-(k as f32) * 2f32.powi(-41));
    }
    check(0.0);
    check(-0.0);
    check(f32::from_bits(MAX_SAMPLE.to_bits() - 1));
}
