//! The fixed-point sums a film keeps per pixel (see [`super::Film`] for the scheme).

use crate::math::Vec3;

/// Fractional bits of the fixed-point sums.
pub const FRACTION_BITS: i32 = 40;
/// The value of one unit of a fixed-point sum, 2^-40 ≈ 9.1e-13.
pub const QUANTUM: f64 = 1.0 / (1u64 << FRACTION_BITS) as f64;
/// Sample channels of this magnitude or more (2^55 ≈ 3.6e16) are dropped and counted.
pub const MAX_SAMPLE: f32 = (1u64 << 55) as f32;
/// The most error groups a film keeps (the size of the per-group arrays that are not
/// allocated per pixel).
pub const MAX_ERROR_GROUPS: usize = 4;

/// How many interleaved **error groups** a film deals its passes to (pass `p` to group
/// `p mod K`), each with sums of its own and, with the Sobol sampler, a scramble of its
/// own. Their independent means are what the per-pixel error estimate is made of.
///
/// Two counts are rendered: one group, the default, where the Sobol sampler runs one
/// point set through all passes (the best stratification, no error estimate), and four,
/// which give each pixel's estimate 3 degrees of freedom for a quarter-size point set per
/// group. Two groups would leave 1 degree of freedom (a per-pixel estimate with a relative
/// spread of 141 %); eight cost twice the variance of four for 7. Powers of two keep every
/// aligned block of `2^k ≥ K` passes an equal number of whole nets per group.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ErrorGroups {
    /// One group: no error estimate (the default).
    #[default]
    One,
    /// Four groups: the error estimate, with 3 degrees of freedom per pixel.
    Four,
}

impl ErrorGroups {
    /// Every count a film can have.
    pub const ALL: [ErrorGroups; 2] = [ErrorGroups::One, ErrorGroups::Four];

    /// The number of groups.
    pub const fn count(self) -> usize {
        match self {
            ErrorGroups::One => 1,
            ErrorGroups::Four => 4,
        }
    }

    /// The groups of `n`, if `n` is a count a film can have.
    pub fn from_count(n: u64) -> Option<ErrorGroups> {
        ErrorGroups::ALL.into_iter().find(|g| g.count() as u64 == n)
    }

    /// True when the groups give an error estimate (two or more of them).
    pub const fn estimate_error(self) -> bool {
        self.count() >= 2
    }
}

impl std::fmt::Display for ErrorGroups {
    /// The count, `1` or `4`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.count())
    }
}

impl std::str::FromStr for ErrorGroups {
    type Err = String;
    /// `1` or `4`.
    fn from_str(s: &str) -> Result<ErrorGroups, String> {
        s.trim()
            .parse::<u64>()
            .ok()
            .and_then(ErrorGroups::from_count)
            .ok_or_else(|| format!("error group count '{s}' is not one pathlight renders (1 or 4)"))
    }
}

/// `round(v · 2^40)` (ties to even) of a finite `|v| < 2^55`, from the bits of `v`: the
/// same integer as `(f64::from(v) * 2^40).round_ties_even() as i128`, without the slow
/// float-to-i128 conversion.
#[inline]
pub(super) fn to_fixed(v: f32) -> i128 {
    // Radiance samples are nearly all below 2^11: then |v · 2^40| < 2^51 is exact in
    // f64, and adding and subtracting 1.5 · 2^52 (whose ulp is 1) rounds it to an
    // integer, ties to even — a few instructions instead of the bit surgery below.
    if v.abs() < 2048.0 {
        const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
        let x = f64::from(v) * (1u64 << 40) as f64;
        return i128::from(((x + ROUND) - ROUND) as i64);
    }
    let bits = v.to_bits();
    let exp = ((bits >> 23) & 0xff) as i32;
    let frac = bits & 0x7f_ffff;
    // Subnormals have no implicit bit and the exponent of the smallest normal.
    let (m, e) = if exp == 0 {
        (frac, 1)
    } else {
        (frac | 0x80_0000, exp)
    };
    // |v| = m · 2^(e − 150), so |v| · 2^40 = m · 2^(e − 110).
    let shift = e - 110;
    let mag: i128 = if shift >= 0 {
        i128::from(m) << shift
    } else if shift > -32 {
        let s = (-shift) as u32;
        let (q, r) = (m >> s, m & ((1u32 << s) - 1));
        let half = 1u32 << (s - 1);
        i128::from(q + u32::from(r > half || (r == half && q & 1 == 1)))
    } else {
        0 // below a quarter of a quantum (m < 2^24 ≤ 2^31): rounds to 0
    };
    if bits >> 31 == 1 { -mag } else { mag }
}

/// A sample channel as a fixed-point term, or `None` if the sample is to be dropped.
#[inline]
pub(super) fn fixed3(v: Vec3) -> Option<[i128; 3]> {
    let ok = |c: f32| c.is_finite() && c.abs() < MAX_SAMPLE;
    (ok(v.x) && ok(v.y) && ok(v.z)).then(|| [to_fixed(v.x), to_fixed(v.y), to_fixed(v.z)])
}

/// `a + b` per channel, or `None` on overflow.
fn checked_add3(a: &[i128; 3], b: &[i128; 3]) -> Option<[i128; 3]> {
    Some([
        a[0].checked_add(b[0])?,
        a[1].checked_add(b[1])?,
        a[2].checked_add(b[2])?,
    ])
}

fn put3(out: &mut Vec<u8>, v: &[i128; 3]) {
    for c in v {
        out.extend_from_slice(&c.to_le_bytes());
    }
}

fn get3(b: &[u8]) -> [i128; 3] {
    let word = |i: usize| i128::from_le_bytes(b[16 * i..16 * i + 16].try_into().expect("16 bytes"));
    [word(0), word(1), word(2)]
}

/// Bytes of one group's R, G, B sums in a state file (three `i128`).
pub const GROUP_BYTES: usize = 48;

/// Σ of each channel over a pixel's groups (`sums` holds one entry per group), in units of
/// [`QUANTUM`].
#[inline]
pub fn rgb_of(sums: &[[i128; 3]]) -> [i128; 3] {
    // Each group sum is below 2^127 (2^32 passes of terms below 2^95) and so is their
    // total: no overflow.
    let mut s = [0i128; 3];
    for g in sums {
        add3(&mut s, g);
    }
    s
}

/// Adds `other` to `sums` group by group; `None` (with `sums` part-way) on overflow.
pub(super) fn checked_add_groups(sums: &mut [[i128; 3]], other: &[[i128; 3]]) -> Option<()> {
    for (s, o) in sums.iter_mut().zip(other) {
        *s = checked_add3(s, o)?;
    }
    Some(())
}

/// The bytes of a pixel's group sums in a state file (little-endian: r, g, b of group 0,
/// then group 1, …).
pub(super) fn write_groups_le(sums: &[[i128; 3]], out: &mut Vec<u8>) {
    for g in sums {
        put3(out, g);
    }
}

/// One group's sums from the [`GROUP_BYTES`] bytes [`write_groups_le`] wrote.
pub(super) fn read_group_le(b: &[u8]) -> [i128; 3] {
    get3(b)
}

/// What a camera ray saw first: the guide values of the surface layers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSample {
    /// The surface's albedo (`Kd + Ks`; a light's radiance clamped to 1; 0 for a miss).
    pub albedo: Vec3,
    /// The world-space shading normal (0 for a miss).
    pub normal: Vec3,
    /// Distance from the camera along the ray (+inf for a miss).
    pub depth: f32,
}

impl SurfaceSample {
    /// A camera ray that hit nothing.
    pub const MISS: SurfaceSample = SurfaceSample {
        albedo: Vec3::ZERO,
        normal: Vec3::ZERO,
        depth: f32::INFINITY,
    };
}

/// The exact sums of one pixel's surface layers: 120 bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SurfaceSums {
    /// Σ albedo, in units of [`QUANTUM`].
    pub albedo: [i128; 3],
    /// Σ shading normal, in units of [`QUANTUM`].
    pub normal: [i128; 3],
    /// Σ depth over the samples that hit a surface, in units of [`QUANTUM`].
    pub depth: i128,
    /// How many samples hit a surface.
    pub hits: u64,
}

impl SurfaceSums {
    /// Bytes in a state file.
    pub const BYTES: usize = 120;

    /// The sample's terms, each channel clamped into the fixed-point range (guide values
    /// are not dropped: the sample's radiance decides that).
    #[inline]
    pub(super) fn terms(s: &SurfaceSample) -> SurfaceSums {
        let fix = |c: f32| {
            if c.is_nan() {
                0
            } else {
                to_fixed(c.clamp(-MAX_SAMPLE.next_down(), MAX_SAMPLE.next_down()))
            }
        };
        let hit = s.depth.is_finite();
        SurfaceSums {
            albedo: [fix(s.albedo.x), fix(s.albedo.y), fix(s.albedo.z)],
            normal: [fix(s.normal.x), fix(s.normal.y), fix(s.normal.z)],
            depth: if hit { fix(s.depth) } else { 0 },
            hits: u64::from(hit),
        }
    }

    #[inline]
    pub(super) fn add(&mut self, t: &SurfaceSums) {
        for c in 0..3 {
            self.albedo[c] += t.albedo[c];
            self.normal[c] += t.normal[c];
        }
        self.depth += t.depth;
        self.hits += t.hits;
    }

    /// `self + other`, or `None` on overflow.
    pub fn checked_add(&self, other: &SurfaceSums) -> Option<SurfaceSums> {
        Some(SurfaceSums {
            albedo: checked_add3(&self.albedo, &other.albedo)?,
            normal: checked_add3(&self.normal, &other.normal)?,
            depth: self.depth.checked_add(other.depth)?,
            hits: self.hits.checked_add(other.hits)?,
        })
    }

    /// The bytes of the state file (little-endian: albedo, normal, depth, hits).
    pub fn write_le(&self, out: &mut Vec<u8>) {
        put3(out, &self.albedo);
        put3(out, &self.normal);
        out.extend_from_slice(&self.depth.to_le_bytes());
        out.extend_from_slice(&self.hits.to_le_bytes());
    }

    /// Inverse of [`SurfaceSums::write_le`]; `b` holds [`SurfaceSums::BYTES`] bytes.
    pub fn read_le(b: &[u8]) -> SurfaceSums {
        SurfaceSums {
            albedo: get3(&b[0..48]),
            normal: get3(&b[48..96]),
            depth: i128::from_le_bytes(b[96..112].try_into().expect("16 bytes")),
            hits: u64::from_le_bytes(b[112..120].try_into().expect("8 bytes")),
        }
    }
}

#[inline]
pub(super) fn add3(s: &mut [i128; 3], t: &[i128; 3]) {
    // Cannot overflow within one film (see the module doc).
    for c in 0..3 {
        s[c] += t[c];
    }
}
