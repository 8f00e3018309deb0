//! Pinning Embree's instruction set. Embree picks the widest kernels the CPU supports, and
//! kernels of different widths may round differently, so bit-identical images across
//! machines need the same instruction set on each (its device configuration `isa=`).

use std::fmt;
use std::str::FromStr;

/// An instruction set Embree has kernels for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// SSE2 (every x86-64 CPU).
    Sse2,
    /// SSE4.2.
    Sse42,
    /// AVX.
    Avx,
    /// AVX2.
    Avx2,
    /// AVX-512 (Skylake-X and later).
    Avx512,
}

impl Isa {
    /// Every instruction set, narrowest first.
    pub const ALL: [Isa; 5] = [Isa::Sse2, Isa::Sse42, Isa::Avx, Isa::Avx2, Isa::Avx512];

    /// Its name, as `--isa` and Embree's configuration spell it.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Sse2 => "sse2",
            Isa::Sse42 => "sse4.2",
            Isa::Avx => "avx",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// The Embree device configuration that selects it.
    pub fn config(self) -> String {
        format!("isa={}", self.name())
    }

    /// True when this CPU can run it.
    pub fn supported(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            match self {
                Isa::Sse2 => has!("sse2"),
                Isa::Sse42 => has!("sse4.2"),
                Isa::Avx => has!("avx"),
                Isa::Avx2 => has!("avx2") && has!("fma"),
                Isa::Avx512 => {
                    has!("avx512f")
                        && has!("avx512dq")
                        && has!("avx512cd")
                        && has!("avx512bw")
                        && has!("avx512vl")
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Isa {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Isa::ALL.into_iter().find(|i| i.name() == s).ok_or_else(|| {
            format!("unknown instruction set '{s}' (expected sse2, sse4.2, avx, avx2 or avx512)")
        })
    }
}
