//! The instruction sets the kernels are compiled for, chosen at run time.

/// An instruction set of the kernels ([`crate::ReplicaStream`], [`crate::ReplicaGroup`]).
///
/// Every kernel is one portable Rust source compiled twice: for the baseline of the target
/// (SSE2 on x86-64) and, on x86-64, for AVX2 behind `is_x86_feature_detected!`. The AVX2
/// code runs the same integer and IEEE-754 operations in the same order, with no fused
/// multiply-add (Rust never contracts `a * b + c`), so **both produce bit-identical
/// results**: the choice changes the speed, never the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64), available everywhere.
    Portable,
    /// x86-64 AVX2 (256-bit integer lanes: four Philox multiplications per instruction).
    Avx2,
}

impl Isa {
    /// The fastest instruction set of this machine.
    pub fn best() -> Isa {
        if Isa::Avx2.is_supported() { Isa::Avx2 } else { Isa::Portable }
    }

    /// True when this machine runs `self`.
    pub fn is_supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 => false,
        }
    }

    /// The name: `portable` or `avx2`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
        }
    }

    /// The instruction set named `name` (`portable` or `avx2`), if this machine runs it.
    pub fn from_name(name: &str) -> Option<Isa> {
        let isa = match name {
            "portable" => Isa::Portable,
            "avx2" => Isa::Avx2,
            _ => return None,
        };
        isa.is_supported().then_some(isa)
    }
}
