//! The film's exactness: any grouping of passes gives the same bits.

use super::*;
use crate::film::sums::to_fixed;
use crate::film::{Layer, MAX_SAMPLE, StateReader, write_state};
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

/// A film of the given passes, recording the surface layers too.
fn film_of(w: usize, h: usize, passes: impl IntoIterator<Item = u32>) -> Film {
    let mut f = Film::with_surface_layers(w, h, true);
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
    let mut out = Film::with_surface_layers(films[0].width(), films[0].height(), true);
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
    assert_eq!(a.sums(), b.sums(), "{what}: sums");
    assert_eq!(a.surface_sums(), b.surface_sums(), "{what}: surface sums");
    assert_eq!(a.dropped, b.dropped, "{what}: dropped samples");
    assert_eq!(a.first_dropped, b.first_dropped, "{what}: first dropped");
    assert_eq!(a.pass_set(), b.pass_set(), "{what}: passes");
    let (ma, mb) = (a.mean(), b.mean());
    let bits = |m: &Image| -> Vec<u32> { m.data.iter().flatten().map(|c| c.to_bits()).collect() };
    assert_eq!(bits(&ma), bits(&mb), "{what}: image bits");
    for layer in Layer::ALL {
        let (la, lb) = (a.layer_image(layer).unwrap(), b.layer_image(layer).unwrap());
        assert_eq!(bits(&la), bits(&lb), "{what}: {} layer bits", layer.name());
    }
}

#[test]
fn any_split_and_merge_order_gives_the_same_bits() {
    let (w, h) = (9, 7);
    let whole = film_of(w, h, 0..64);
    assert!(whole.dropped() > 0, "the samples include NaNs");
    // Passes added in reverse order, in one film.
    assert_same_bits(&whole, &film_of(w, h, (0..64).rev()), "reversed");
    for (split, order) in [
        (std::iter::once(0..64).collect::<Vec<_>>(), vec![0]),
        (vec![0..1, 1..64], vec![1, 0]),
        (vec![0..13, 13..30, 30..64], vec![2, 0, 1]),
        (vec![0..13, 13..30, 30..64], vec![0, 1, 2]),
    ] {
        let films: Vec<Film> = split.iter().map(|r| film_of(w, h, r.clone())).collect();
        assert_same_bits(
            &whole,
            &merged(&films, &order),
            &format!("{split:?} in order {order:?}"),
        );
    }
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
    let mut p = PixelSums::default();
    p.groups[2] = [i128::MAX - 5, 0, 0];
    let mut one = PixelSums::default();
    one.groups[2] = [6, 0, 0];
    assert_eq!(p.checked_add(&one), None);
    assert_eq!(p.checked_add(&PixelSums::default()), Some(p));
    let mut b = Vec::new();
    p.write_le(&mut b);
    assert_eq!(b.len(), PixelSums::BYTES);
    assert_eq!(PixelSums::read_le(&b), p);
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
