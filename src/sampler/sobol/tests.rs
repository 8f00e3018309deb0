use super::*;
use crate::chi2;
use crate::sampler::IndependentSampler;
use crate::sampler::mix64;

/// The sampler of a film of four error groups.
type Grouped = SobolSampler<4>;

/// Sobol dimension 1 by the definition: XOR of the direction numbers of the set bits.
fn sobol_dim1_by_bits(i: u32) -> u32 {
    let v = dim1_directions();
    (0..32).filter(|b| i >> b & 1 == 1).fold(0, |x, b| x ^ v[b])
}

#[test]
fn dimension_1_matches_the_definition() {
    let hashed = (0..200_000u64).map(|k| mix64(k) as u32);
    for i in (0..70_000u32)
        .chain([u32::MAX, 0x8000_0000, 0x1234_5678])
        .chain(hashed)
    {
        assert_eq!(sobol_dim1(i), sobol_dim1_by_bits(i), "index {i:#x}");
    }
    // In lanes, each lane as one index.
    let lanes = U8::from_fn(|j| 0x9e37_79b9u32.wrapping_mul(j as u32 + 1));
    let r = sobol_dim1_reversed(lanes);
    for j in 0..8 {
        assert_eq!(r.0[j], sobol_dim1_reversed(lanes.0[j]), "lane {j}");
    }
    // The published direction numbers of Sobol dimension 1 (Burley 2020, listing 1).
    assert_eq!(
        dim1_directions()[..6],
        [
            0x8000_0000,
            0xc000_0000,
            0xa000_0000,
            0xf000_0000,
            0x8800_0000,
            0xcc00_0000
        ]
    );
    // Its first points in natural (not Gray-code) order.
    let first: Vec<f64> = (0..8)
        .map(|i| sobol_dim1(i) as f64 / 4_294_967_296.0)
        .collect();
    assert_eq!(first, [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875]);
}

#[test]
fn draws_are_deterministic_and_keyed_by_seed_pixel_and_pass() {
    fn draw(s: &mut impl Sampler) -> Vec<f32> {
        (0..6)
            .flat_map(|_| {
                let p = s.next_2d();
                [p.x, p.y, s.next_1d()]
            })
            .collect()
    }
    let a = draw(&mut SobolSampler::new(1, 2, 3));
    assert_eq!(a, draw(&mut SobolSampler::new(1, 2, 3)));
    assert_ne!(a, draw(&mut SobolSampler::new(1, 2, 4)));
    assert_ne!(a, draw(&mut SobolSampler::new(1, 3, 3)));
    assert_ne!(a, draw(&mut SobolSampler::new(2, 2, 3)));
    assert!(a.iter().all(|x| (0.0..1.0).contains(x)));
    // Four groups key the same pass otherwise.
    let g = draw(&mut Grouped::start(1, 2, 3));
    assert_eq!(g, draw(&mut Grouped::start(1, 2, 3)));
    assert_ne!(a, g);
    assert!(g.iter().all(|x| (0.0..1.0).contains(x)));
}

#[test]
fn four_groups_keep_the_key_of_format_2_states() {
    // A resumed format-2 state (always four groups) goes on with the points it started
    // with: group `pass mod 4` keyed by pixel · 4 + group, point `pass div 4`. (The first
    // draw of pixel 977, pass 4099, seed 3, written down by the build before the group
    // count was a setting.)
    let mut s = Grouped::start(3, 977, 4099);
    let p = s.next_2d();
    assert_eq!(
        (p.x.to_bits(), p.y.to_bits(), s.next_1d().to_bits()),
        FORMAT_2_DRAWS
    );
}

/// The first `next_2d` and `next_1d` of `SobolSampler::new(3, 977, 4099)` before the
/// group count was a setting, as f32 bits.
const FORMAT_2_DRAWS: (u32, u32, u32) = (0x3e4a_1940, 0x3f51_b54b, 0x3f66_381e);

/// The points of `slot` (after `skip` slots) for passes `range` of one pixel, in a film of
/// `G` error groups.
fn slot_points_in<const G: u64>(
    seed: u64,
    pixel: u64,
    skip: u32,
    range: std::ops::Range<u64>,
) -> Vec<Vec2> {
    range
        .map(|pass| {
            let mut s = SobolSampler::<G>::start(seed, pixel, pass);
            for _ in 0..skip {
                s.next_2d();
            }
            s.next_2d()
        })
        .collect()
}

/// [`slot_points_in`] of one error group, the default.
fn slot_points(seed: u64, pixel: u64, skip: u32, range: std::ops::Range<u64>) -> Vec<Vec2> {
    slot_points_in::<1>(seed, pixel, skip, range)
}

/// True when every elementary interval of area 2^-k (2^a × 2^(k−a) cells, all a) holds
/// exactly one of the 2^k points.
fn is_0k2_net(points: &[Vec2], k: u32) -> bool {
    assert_eq!(points.len(), 1 << k);
    (0..=k).all(|a| {
        let (nx, ny) = (1usize << a, 1usize << (k - a));
        let mut seen = vec![false; 1 << k];
        points.iter().all(|p| {
            let cell = (p.x * nx as f32) as usize * ny + (p.y * ny as f32) as usize;
            !std::mem::replace(&mut seen[cell], true)
        })
    })
}

/// Pass number `k` of error group `group` of `groups` (passes are dealt to the groups in
/// turn).
fn group_pass(groups: u64, group: u64, k: u64) -> u64 {
    k * groups + group
}

/// True when, in a film of `G` groups, the `2^k` passes `start..start + 2^k` of `group`
/// are a (0, k, 2)-net in slot `skip` of `pixel`.
fn group_block_is_a_net<const G: u64>(
    pixel: u64,
    skip: u32,
    group: u64,
    k: u32,
    start: u64,
) -> bool {
    let pts: Vec<Vec2> = (start..start + (1 << k))
        .flat_map(|q| {
            let pass = group_pass(G, group, q);
            slot_points_in::<G>(3, pixel, skip, pass..pass + 1)
        })
        .collect();
    is_0k2_net(&pts, k)
}

#[test]
fn every_aligned_block_of_a_groups_passes_is_a_0k2_net() {
    // The index shuffle maps aligned blocks onto aligned blocks and the Owen scramble keeps
    // the net: in each error group, its first 2^k passes, and its next 2^k, are
    // (0, k, 2)-nets in every slot. With one group, those are the pixel's passes.
    for pixel in [0, 1, 977] {
        for skip in [0, 1, 7] {
            for k in 1..=10 {
                let n = 1u64 << k;
                for start in [0, n, 5 * n] {
                    let what = |g: u64, group: u64| {
                        format!(
                            "{g} groups, pixel {pixel} slot {skip} group {group}: its passes {start}..{} are not a (0,{k},2)-net",
                            start + n
                        )
                    };
                    assert!(
                        group_block_is_a_net::<1>(pixel, skip, 0, k, start),
                        "{}",
                        what(1, 0)
                    );
                    for group in [0, 3] {
                        assert!(
                            group_block_is_a_net::<4>(pixel, skip, group, k, start),
                            "{}",
                            what(4, group)
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn four_groups_in_one_pixel_are_not_one_net() {
    // What the groups cost: the first 16 passes of a pixel of four groups are four nets
    // of 4 points with unrelated scrambles, not one net of 16 (one group's are).
    let in_order = |pts: Vec<Vec2>| is_0k2_net(&pts, 4);
    assert!(in_order(slot_points_in::<1>(3, 5, 0, 0..16)));
    assert!(!in_order(slot_points_in::<4>(3, 5, 0, 0..16)));
}

#[test]
fn the_error_groups_are_scrambled_independently() {
    // The same point index in two groups: different scrambles, so different points.
    let pass = |group| group_pass(4, group, 7);
    let a = slot_points_in::<4>(3, 5, 0, pass(0)..pass(0) + 1);
    let b = slot_points_in::<4>(3, 5, 0, pass(1)..pass(1) + 1);
    assert_ne!(a, b);
}

#[test]
fn every_slot_is_uniform_across_pixels() {
    // Pass 0 of 20,000 pixels: 78 points per bin of a 16×16 grid.
    for skip in [0, 1, 2, 9] {
        let pts: Vec<Vec2> = (0..20_000u64)
            .map(|px| slot_points(5, px, skip, 0..1)[0])
            .collect();
        chi2::assert_uniform_2d(pts.iter().map(|p| (p.x, p.y)), 16, &format!("slot {skip}"));
    }
}

#[test]
fn different_slots_are_not_correlated() {
    // Within one pixel, the pairs (slot a, slot b) over 4096 passes must fill the square
    // (each slot alone is stratified; unshuffled copies would lie on a curve).
    let n = 4096;
    for (a, b) in [(0u32, 1u32), (1, 2), (0, 5)] {
        let mut pairs_x = Vec::new();
        let mut pairs_1d = Vec::new();
        for pass in 0..n {
            let mut s = SobolSampler::new(9, 42, pass);
            let mut xs = Vec::new();
            for _ in 0..=b {
                xs.push(s.next_2d());
            }
            pairs_x.push((xs[a as usize].x, xs[b as usize].y));
            let mut s = SobolSampler::new(9, 42, pass);
            let ys: Vec<f32> = (0..=b).map(|_| s.next_1d()).collect();
            pairs_1d.push((ys[a as usize], ys[b as usize]));
        }
        chi2::assert_uniform_2d(pairs_x.into_iter(), 16, &format!("2-D slots {a}, {b}"));
        chi2::assert_uniform_2d(pairs_1d.into_iter(), 16, &format!("1-D slots {a}, {b}"));
    }
}

/// A smooth integrand over the unit square with a known integral: e^x · y², ∫ = (e − 1)/3.
fn smooth(p: Vec2) -> f64 {
    (p.x as f64).exp() * (p.y as f64).powi(2)
}
const SMOOTH_INTEGRAL: f64 = (std::f64::consts::E - 1.0) / 3.0;

/// RMS error over `pixels` pixels of the 256-sample estimate of [`smooth`] from slot 3.
fn rms_error(pixels: u64, draw: impl Fn(u64, u64) -> Vec2) -> f64 {
    let n = 256;
    let sq: f64 = (0..pixels)
        .map(|px| {
            let est = (0..n).map(|pass| smooth(draw(px, pass))).sum::<f64>() / n as f64;
            (est - SMOOTH_INTEGRAL).powi(2)
        })
        .sum();
    (sq / pixels as f64).sqrt()
}

fn independent_slot3(px: u64, pass: u64) -> Vec2 {
    let mut s = IndependentSampler::new(1, px, pass);
    (0..3).for_each(|_| {
        s.next_2d();
    });
    s.next_2d()
}

/// The stratification gain in RMS error over independent numbers.
fn gain(draw: impl Fn(u64, u64) -> Vec2) -> f64 {
    rms_error(1000, independent_slot3) / rms_error(1000, draw)
}

#[test]
fn stratification_cuts_the_error_of_a_smooth_integral_at_least_4x() {
    // Independent: RMS error σ_f/√256 with σ_f ≈ 0.33; its own relative uncertainty over
    // 1000 pixels is ≈ 1/√2000 ≈ 2 %. Owen-scrambled Sobol converges as n^-1.5 on smooth
    // integrands, so the gain at 256 samples is far above 4 (about 20 is measured).
    let g = gain(|px, pass| {
        let mut s = SobolSampler::new(1, px, pass);
        (0..3).for_each(|_| {
            s.next_2d();
        });
        s.next_2d()
    });
    println!("sobol gain over independent: {g:.1}×");
    assert!(g >= 4.0, "gain {g:.2}");
}

#[test]
fn a_broken_scramble_fails_the_stratification_test() {
    // The same sampler with the Owen scramble replaced by a hash that does not nest (every
    // output bit depends on every input bit): points are merely uniform, the gain ~1.
    let broken = |px: u64, pass: u64| {
        let mut s = SobolSampler::new(1, px, pass);
        (0..3).for_each(|_| {
            s.next_2d();
        });
        let (s_index, s_x, s_y) = s.next_seeds();
        let full_hash = |x: u32, seed: u32| (mix64(u64::from(x) ^ u64::from(seed) << 32)) as u32;
        let i = shuffle(s.rindex.reverse_bits(), s_index);
        Vec2::new(
            unit_f32::<u32, f32>(full_hash(i.reverse_bits(), s_x)),
            unit_f32::<u32, f32>(full_hash(sobol_dim1(i), s_y)),
        )
    };
    let g = gain(broken);
    println!("broken gain: {g:.2}×");
    assert!(
        g < 4.0,
        "the stratification test passes a broken scramble: {g:.2}"
    );
}

#[test]
fn one_dimensional_draws_are_stratified() {
    // The first 2^k passes of a group put one point of a 1-D slot in each interval of
    // length 2^-k.
    for skip in [0, 3] {
        for k in [4, 8] {
            let mut seen = vec![false; 1 << k];
            for q in 0..1u64 << k {
                let mut s = Grouped::start(2, 11, group_pass(4, 2, q));
                (0..skip).for_each(|_| {
                    s.next_1d();
                });
                let x = s.next_1d();
                let cell = (x * (1 << k) as f32) as usize;
                assert!(
                    !std::mem::replace(&mut seen[cell], true),
                    "k {k} slot {skip}"
                );
            }
        }
    }
}

/// `owen(sobol_d(shuffle(pass div G)))` for `G` groups, with every reversal written out,
/// against the fast draws.
fn fast_draws_equal_the_definition_in<const G: u64>() {
    for pass in [0u64, 1, 2, 3, 77, 1023, 65_537, 4_000_000_000] {
        let mut s = SobolSampler::<G>::start(5, 123, pass);
        let mut t = SobolSampler::<G>::start(5, 123, pass);
        for _ in 0..4 {
            let (s_index, s_x, s_y) = t.next_seeds();
            let i = shuffle((pass / G) as u32, s_index);
            let want = Vec2::new(
                unit_f32::<u32, f32>(owen(i.reverse_bits(), s_x)),
                unit_f32::<u32, f32>(owen(sobol_dim1(i), s_y)),
            );
            assert_eq!(s.next_2d(), want, "{G} groups, pass {pass}");
            let (s_index, s_x, _) = t.next_seeds();
            let i = shuffle((pass / G) as u32, s_index);
            assert_eq!(
                s.next_1d(),
                unit_f32::<u32, f32>(owen(i.reverse_bits(), s_x))
            );
        }
    }
}

#[test]
fn fast_draws_equal_the_definition() {
    fast_draws_equal_the_definition_in::<1>();
    fast_draws_equal_the_definition_in::<4>();
}
