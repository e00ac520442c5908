//! The arithmetic of the kernels, written once for scalars and for vectors of lanes.
//!
//! [`Real`] is implemented by `f64` and, on x86-64, by vectors of 2 (SSE2), 4 (AVX) and 8
//! (AVX-512F) doubles whose operations are the IEEE-754 operations of each lane: the same expression
//! evaluated on any of them rounds identically, lane by lane. Nothing here fuses a
//! multiplication and an addition.
//!
//! Beside the arithmetic, [`Real`] has the few lane-wise operations of the nonlinear kernels
//! (minimum, maximum, absolute value, sign transfer, selection and a power of two from the
//! bits of a rounded value), each defined so that the scalar version gives the bits of the
//! vector instruction, NaN operands included: `min(a, b)` is `a < b ? a : b` (`minpd`),
//! `max(a, b)` is `a > b ? a : b` (`maxpd`).

use std::ops::{Add, Div, Mul, Sub};

/// A scalar or a vector of `WIDTH` doubles.
pub(crate) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// Lanes per value.
    const WIDTH: usize;
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// The first `WIDTH` values of `src`.
    fn load(src: &[f64]) -> Self;
    /// Into the first `WIDTH` values of `dst`.
    fn store(self, dst: &mut [f64]);
    /// Lane-wise `self < o ? self : o` (the semantics of `minpd`).
    fn min(self, o: Self) -> Self;
    /// Lane-wise `self > o ? self : o` (the semantics of `maxpd`).
    fn max(self, o: Self) -> Self;
    /// Lane-wise |self| (the sign bit cleared).
    fn abs(self) -> Self;
    /// Lane-wise the magnitude of `self` with the sign bit of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// Lane-wise `self < limit ? a : b`.
    fn select_lt(self, limit: Self, a: Self, b: Self) -> Self;
    /// Lane-wise 2^k from the bits of s = k + 1.5·2⁵², for integers 0 ≤ k < 1024 (the low
    /// 12 bits of s's bit pattern are k): the bits ((bits(s) + 1023) << 52).
    fn pow2_of_rounded(self) -> Self;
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
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        if self < o { self } else { o }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        if self > o { self } else { o }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn select_lt(self, limit: Self, a: Self, b: Self) -> Self {
        if self < limit { a } else { b }
    }
    #[inline(always)]
    fn pow2_of_rounded(self) -> Self {
        f64::from_bits(self.to_bits().wrapping_add(1023) << 52)
    }
}

/// Vector types with `std::arch` operations. Their methods are `#[inline(always)]` wrappers
/// of the intrinsics, meant to be inlined into functions compiled for the instruction set
/// (`#[target_feature]`), where the intrinsics inline in turn.
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::Real;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Sub};

    macro_rules! vector {
        ($name:ident, $raw:ty, $width:expr, $feature:literal,
         $add:ident, $sub:ident, $mul:ident, $div:ident, $splat:ident, $load:ident, $store:ident,
         $min:ident, $max:ident, $and:ident, $andnot:ident, $or:ident, $lt:expr, $blend:ident,
         $cast_i:ident, $cast_d:ident, $add64:ident, $splat64:ident, $shl64:ident) => {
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
            impl Div for $name {
                type Output = $name;
                #[inline(always)]
                fn div(self, o: $name) -> $name {
                    // SAFETY: as for `add`.
                    $name(unsafe { $div(self.0, o.0) })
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
                #[inline(always)]
                fn min(self, o: Self) -> Self {
                    // SAFETY: as for `add`.
                    $name(unsafe { $min(self.0, o.0) })
                }
                #[inline(always)]
                fn max(self, o: Self) -> Self {
                    // SAFETY: as for `add`.
                    $name(unsafe { $max(self.0, o.0) })
                }
                #[inline(always)]
                fn abs(self) -> Self {
                    // SAFETY: as for `add`.
                    $name(unsafe { $andnot($splat(-0.0), self.0) })
                }
                #[inline(always)]
                fn copysign(self, sign: Self) -> Self {
                    // SAFETY: as for `add`.
                    unsafe {
                        let s = $splat(-0.0);
                        $name($or($andnot(s, self.0), $and(s, sign.0)))
                    }
                }
                #[inline(always)]
                fn select_lt(self, limit: Self, a: Self, b: Self) -> Self {
                    // SAFETY: as for `add`.
                    unsafe {
                        let lt = $lt(self.0, limit.0);
                        $name($blend(b.0, a.0, lt))
                    }
                }
                #[inline(always)]
                fn pow2_of_rounded(self) -> Self {
                    // SAFETY: as for `add` (the 64-bit integer operations are SSE2 or AVX2).
                    unsafe {
                        let bits = $add64($cast_i(self.0), $splat64(1023));
                        $name($cast_d($shl64::<52>(bits)))
                    }
                }
            }
        };
    }

    /// SSE2 has no variable blend (that is SSE4.1): (m & a) | (!m & b).
    #[inline(always)]
    unsafe fn blend_sse2(b: __m128d, a: __m128d, mask: __m128d) -> __m128d {
        // SAFETY: SSE2 is the x86-64 baseline.
        unsafe { _mm_or_pd(_mm_and_pd(mask, a), _mm_andnot_pd(mask, b)) }
    }

    #[inline(always)]
    unsafe fn lt_avx(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: as for `add`.
        unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(a, b) }
    }

    /// AVX-512F has no floating-point bitwise operations (those are AVX-512DQ): the same bits
    /// through the integer ones.
    #[inline(always)]
    unsafe fn and_512(a: __m512d, b: __m512d) -> __m512d {
        // SAFETY: only used in functions compiled for AVX-512F (see the module).
        unsafe {
            _mm512_castsi512_pd(_mm512_and_si512(_mm512_castpd_si512(a), _mm512_castpd_si512(b)))
        }
    }

    /// `!a & b`, as `andnpd`.
    #[inline(always)]
    unsafe fn andnot_512(a: __m512d, b: __m512d) -> __m512d {
        // SAFETY: as for `and_512`.
        unsafe {
            let (a, b) = (_mm512_castpd_si512(a), _mm512_castpd_si512(b));
            _mm512_castsi512_pd(_mm512_andnot_si512(a, b))
        }
    }

    #[inline(always)]
    unsafe fn or_512(a: __m512d, b: __m512d) -> __m512d {
        // SAFETY: as for `and_512`.
        unsafe {
            _mm512_castsi512_pd(_mm512_or_si512(_mm512_castpd_si512(a), _mm512_castpd_si512(b)))
        }
    }

    /// The lanes where a < b (ordered, quiet), as a mask register.
    #[inline(always)]
    unsafe fn lt_512(a: __m512d, b: __m512d) -> __mmask8 {
        // SAFETY: as for `and_512`.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b) }
    }

    /// `mask ? a : b` lane by lane (the argument order of `blendvpd`).
    #[inline(always)]
    unsafe fn blend_512(b: __m512d, a: __m512d, mask: __mmask8) -> __m512d {
        // SAFETY: as for `and_512`.
        unsafe { _mm512_mask_blend_pd(mask, b, a) }
    }

    vector!(
        F64x2,
        __m128d,
        2,
        "SSE2",
        _mm_add_pd,
        _mm_sub_pd,
        _mm_mul_pd,
        _mm_div_pd,
        _mm_set1_pd,
        _mm_loadu_pd,
        _mm_storeu_pd,
        _mm_min_pd,
        _mm_max_pd,
        _mm_and_pd,
        _mm_andnot_pd,
        _mm_or_pd,
        _mm_cmplt_pd,
        blend_sse2,
        _mm_castpd_si128,
        _mm_castsi128_pd,
        _mm_add_epi64,
        _mm_set1_epi64x,
        _mm_slli_epi64
    );
    vector!(
        F64x4,
        __m256d,
        4,
        "AVX",
        _mm256_add_pd,
        _mm256_sub_pd,
        _mm256_mul_pd,
        _mm256_div_pd,
        _mm256_set1_pd,
        _mm256_loadu_pd,
        _mm256_storeu_pd,
        _mm256_min_pd,
        _mm256_max_pd,
        _mm256_and_pd,
        _mm256_andnot_pd,
        _mm256_or_pd,
        lt_avx,
        _mm256_blendv_pd,
        _mm256_castpd_si256,
        _mm256_castsi256_pd,
        _mm256_add_epi64,
        _mm256_set1_epi64x,
        _mm256_slli_epi64
    );
    vector!(
        F64x8,
        __m512d,
        8,
        "AVX-512F",
        _mm512_add_pd,
        _mm512_sub_pd,
        _mm512_mul_pd,
        _mm512_div_pd,
        _mm512_set1_pd,
        _mm512_loadu_pd,
        _mm512_storeu_pd,
        _mm512_min_pd,
        _mm512_max_pd,
        and_512,
        andnot_512,
        or_512,
        lt_512,
        blend_512,
        _mm512_castpd_si512,
        _mm512_castsi512_pd,
        _mm512_add_epi64,
        _mm512_set1_epi64,
        _mm512_slli_epi64
    );
}
