//! The instruction sets the kernels are compiled for, chosen at run time.

/// An instruction set of the kernels ([`crate::ReplicaStream`], [`crate::ReplicaGroup`]).
///
/// Every kernel is one portable Rust source compiled for the baseline of the target (SSE2 on
/// x86-64) and, on x86-64, for AVX2 and AVX-512F behind `is_x86_feature_detected!`. The vector
/// code runs the same integer and IEEE-754 operations in the same order, with no fused
/// multiply-add (Rust never contracts `a * b + c`), so **all produce bit-identical results**:
/// the choice changes the speed, never the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64), available everywhere.
    Portable,
    /// x86-64 AVX2 (256-bit integer lanes: four Philox multiplications per instruction).
    Avx2,
    /// x86-64 AVX-512F (512-bit lanes: eight Philox multiplications per instruction, the
    /// kernel of a [`crate::ReplicaGroup`] on one vector of eight doubles, mask registers for
    /// the ziggurat's test). [`crate::ReplicaStream`] runs its AVX2 code under it.
    Avx512,
}

impl Isa {
    /// The fastest instruction set of this machine.
    pub fn best() -> Isa {
        [Isa::Avx512, Isa::Avx2].into_iter().find(|i| i.is_supported()).unwrap_or(Isa::Portable)
    }

    /// True when this machine runs `self`.
    pub fn is_supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                // The AVX-512 paths also run AVX2 code (ReplicaStream, the narrow helpers).
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx2")
            }
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 | Isa::Avx512 => false,
        }
    }

    /// The name: `portable`, `avx2` or `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// The instruction set named `name` (`portable`, `avx2` or `avx512`), if this machine runs
    /// it.
    pub fn from_name(name: &str) -> Option<Isa> {
        let isa = match name {
            "portable" => Isa::Portable,
            "avx2" => Isa::Avx2,
            "avx512" => Isa::Avx512,
            _ => return None,
        };
        isa.is_supported().then_some(isa)
    }

    /// Every instruction set this machine runs, the portable one first.
    pub fn supported() -> Vec<Isa> {
        [Isa::Portable, Isa::Avx2, Isa::Avx512].into_iter().filter(|i| i.is_supported()).collect()
    }
}
