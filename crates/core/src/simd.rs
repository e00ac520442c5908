//! The arithmetic of the kernels, written once for scalars and for vectors of lanes.
//!
//! [`Real`] is implemented by `f64` and, on x86-64, by vectors of 2 (SSE2) and 4 (AVX)
//! doubles whose operations are the IEEE-754 operations of each lane: the same expression
//! evaluated on any of them rounds identically, lane by lane. Nothing here fuses a
//! multiplication and an addition.

use std::ops::{Add, Mul, Sub};

/// A scalar or a vector of `WIDTH` doubles.
pub(crate) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self>
{
    /// Lanes per value.
    const WIDTH: usize;
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// The first `WIDTH` values of `src`.
    fn load(src: &[f64]) -> Self;
    /// Into the first `WIDTH` values of `dst`.
    fn store(self, dst: &mut [f64]);
}

impl Real for f64 {
    const WIDTH: usize = 1;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn load(src: &[f64]) -> Self {
        src[0]
    }
    #[inline(always)]
    fn store(self, dst: &mut [f64]) {
        dst[0] = self;
    }
}

/// Vector types with `std::arch` operations. Their methods are `#[inline(always)]` wrappers
/// of the intrinsics, meant to be inlined into functions compiled for the instruction set
/// (`#[target_feature]`), where the intrinsics inline in turn.
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::Real;
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Sub};

    macro_rules! vector {
        ($name:ident, $raw:ty, $width:expr, $feature:literal,
         $add:ident, $sub:ident, $mul:ident, $splat:ident, $load:ident, $store:ident) => {
            #[doc = concat!($width, " doubles (", $feature, ").")]
            #[derive(Clone, Copy, Debug)]
            pub(crate) struct $name(pub(crate) $raw);

            impl Add for $name {
                type Output = $name;
                #[inline(always)]
                fn add(self, o: $name) -> $name {
                    // SAFETY: only used in functions compiled for the feature (see the module).
                    $name(unsafe { $add(self.0, o.0) })
                }
            }
            impl Sub for $name {
                type Output = $name;
                #[inline(always)]
                fn sub(self, o: $name) -> $name {
                    // SAFETY: as for `add`.
                    $name(unsafe { $sub(self.0, o.0) })
                }
            }
            impl Mul for $name {
                type Output = $name;
                #[inline(always)]
                fn mul(self, o: $name) -> $name {
                    // SAFETY: as for `add`.
                    $name(unsafe { $mul(self.0, o.0) })
                }
            }
            impl Real for $name {
                const WIDTH: usize = $width;
                #[inline(always)]
                fn splat(x: f64) -> Self {
                    // SAFETY: as for `add`.
                    $name(unsafe { $splat(x) })
                }
                #[inline(always)]
                fn load(src: &[f64]) -> Self {
                    let src = &src[..$width];
                    // SAFETY: `src` holds WIDTH doubles (unaligned load); feature as above.
                    $name(unsafe { $load(src.as_ptr()) })
                }
                #[inline(always)]
                fn store(self, dst: &mut [f64]) {
                    let dst = &mut dst[..$width];
                    // SAFETY: `dst` holds WIDTH doubles (unaligned store); feature as above.
                    unsafe { $store(dst.as_mut_ptr(), self.0) }
                }
            }
        };
    }

    vector!(
        F64x2,
        __m128d,
        2,
        "SSE2",
        _mm_add_pd,
        _mm_sub_pd,
        _mm_mul_pd,
        _mm_set1_pd,
        _mm_loadu_pd,
        _mm_storeu_pd
    );
    vector!(
        F64x4,
        __m256d,
        4,
        "AVX",
        _mm256_add_pd,
        _mm256_sub_pd,
        _mm256_mul_pd,
        _mm256_set1_pd,
        _mm256_loadu_pd,
        _mm256_storeu_pd
    );
}
