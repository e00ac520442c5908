//! The instruction sets the kernels are compiled for, chosen at run time: the one place where
//! phcf asks the machine what it runs (`is_x86_feature_detected!`) and reads `PHCF_KERNEL`.

use std::sync::OnceLock;

/// An instruction set of the kernels ([`crate::ReplicaStream`], [`crate::ReplicaGroup`],
/// [`crate::BaoabGroup`], [`crate::ExactStep`], and phcf-ensemble's wave estimator).
///
/// Every kernel is one portable Rust source compiled for the baseline of the target (SSE2 on
/// x86-64) and, on x86-64, for AVX2 and AVX-512F. The vector code runs the same integer and
/// IEEE-754 operations in the same order (no fused multiply-add where the scalar code has
/// none: Rust never contracts `a * b + c`; `f64::mul_add` is correctly rounded everywhere), so
/// **all produce bit-identical results**: the choice changes the speed, never the output.
///
/// # What a supported value guarantees
/// When [`Isa::is_supported`] holds (as it does for every value that [`Isa::best`],
/// [`Isa::current`], [`Isa::from_name`] and [`Isa::supported`] return, and for every value a
/// kernel stores: their `set_isa` checks it), this machine runs:
/// - [`Isa::Portable`]: the target's baseline (SSE2 on x86-64);
/// - [`Isa::Avx2`]: AVX, AVX2 and FMA;
/// - [`Isa::Avx512`]: AVX-512F, AVX, AVX2 and FMA.
///
/// That guarantee is the proof behind every call of a `#[target_feature]` function in phcf:
/// the kernels dispatch on a supported `Isa`, never on a detection of their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64), available everywhere.
    Portable,
    /// x86-64 AVX2 with FMA (256-bit integer lanes: four Philox multiplications per
    /// instruction).
    Avx2,
    /// x86-64 AVX-512F (512-bit lanes: eight Philox multiplications per instruction, the
    /// kernel of a [`crate::ReplicaGroup`] on one vector of eight doubles, mask registers for
    /// the ziggurat's test), with AVX2 and FMA. [`crate::ReplicaStream`] runs its AVX2 code
    /// under it.
    Avx512,
}

impl Isa {
    /// The fastest instruction set of this machine.
    pub fn best() -> Isa {
        [Isa::Avx512, Isa::Avx2].into_iter().find(|i| i.is_supported()).unwrap_or(Isa::Portable)
    }

    /// The instruction set of this process, the default of every kernel: the one that the
    /// environment variable `PHCF_KERNEL` names (`portable`, `avx2` or `avx512`) when this
    /// machine runs it, else [`Isa::best`] (`PHCF_KERNEL` unset, `scalar`, or an instruction
    /// set this machine lacks). Read once per process.
    pub fn current() -> Isa {
        static CURRENT: OnceLock<Isa> = OnceLock::new();
        *CURRENT.get_or_init(|| {
            std::env::var("PHCF_KERNEL")
                .ok()
                .and_then(|k| Isa::from_name(&k))
                .unwrap_or_else(Isa::best)
        })
    }

    /// True when this machine runs `self` (see the guarantees above).
    pub fn is_supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                // The AVX-512 paths also run AVX2 and FMA code (ReplicaStream, the narrow
                // helpers, the exact step).
                std::arch::is_x86_feature_detected!("avx512f") && Isa::Avx2.is_supported()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The process's instruction set is supported, and `PHCF_KERNEL` (when the tests run
    /// under it) chooses it.
    #[test]
    fn the_current_instruction_set_is_supported_and_follows_phcf_kernel() {
        let current = Isa::current();
        assert!(current.is_supported());
        match std::env::var("PHCF_KERNEL").ok().and_then(|k| Isa::from_name(&k)) {
            Some(isa) => assert_eq!(current, isa),
            None => assert_eq!(current, Isa::best()),
        }
        assert_eq!(Isa::supported()[0], Isa::Portable);
        assert!(Isa::supported().contains(&Isa::best()));
    }
}
