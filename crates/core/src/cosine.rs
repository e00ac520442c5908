//! cos x on [−π, π] for every kernel: one source, written over [`Real`], so that the scalar
//! kernel and the SSE2, AVX2 and AVX-512F lanes give the same bits (Orosz et al.'s
//! V(h) = (v_max/2)(1 − cos(π s)), s = (h − h_st)/(h_go − h_st) clamped to [0, 1], needs
//! x = π s ∈ [0, π] only).
//!
//! a = |x| is reduced to r with |r| ≤ π/4 by one of four exact reflections, each chosen per
//! lane without a branch:
//!
//! - a ≤ π/4: cos a = cos r, r = a;
//! - π/4 < a ≤ π/2: cos a = sin r, r = (π/2)_hi − a + (π/2)_lo;
//! - π/2 < a ≤ 3π/4: cos a = −sin r, r = a − (π/2)_hi − (π/2)_lo;
//! - 3π/4 < a: cos a = −cos r, r = π_hi − a + π_lo;
//!
//! with π = π_hi + π_lo, π/2 = (π/2)_hi + (π/2)_lo split as doubles, so that each difference with
//! the high part is exact (Sterbenz: a is within a factor 2 of it) and r has a relative error
//! of one rounding even where cos a is near 0. Then Cephes' polynomials (`sin.c`, S. L.
//! Moshier) on |r| ≤ π/4, z = r²: sin r = r + r·z·S(z), cos r = 1 − z/2 + z²·C(z). Both are
//! computed and one is selected per lane. NaN gives NaN; |x| > π is outside the domain (the
//! result is then not cos x).
//!
//! Accuracy (tested against `f64::cos` on a dense grid of [−π, π], at the reflection points and
//! near the zero π/2): relative error below 2 ulp (2⁻⁵¹ ≈ 4.4e-16), and cos(±π) = −1,
//! cos 0 = 1 exactly.

use crate::simd::Real;

/// Cephes' sin coefficients S, highest degree first.
const S: [f64; 6] = [
    1.589_623_015_765_465_7e-10,
    -2.505_074_776_285_780_7e-8,
    2.755_731_362_138_572_5e-6,
    -1.984_126_982_958_954e-4,
    8.333_333_333_322_118e-3,
    -1.666_666_666_666_663e-1,
];
/// Cephes' cos coefficients C, highest degree first.
const C: [f64; 6] = [
    -1.135_853_652_138_768_2e-11,
    2.087_570_084_197_473e-9,
    -2.755_731_417_929_674e-7,
    2.480_158_728_885_170_5e-5,
    -1.388_888_888_887_305_6e-3,
    4.166_666_666_666_659_3e-2,
];
/// π = PI_HI + PI_LO.
const PI_HI: f64 = std::f64::consts::PI;
const PI_LO: f64 = 1.224_646_799_147_353_2e-16;
/// π/2 = PIO2_HI + PIO2_LO.
const PIO2_HI: f64 = std::f64::consts::FRAC_PI_2;
const PIO2_LO: f64 = 6.123_233_995_736_766e-17;

/// Horner's scheme of a degree-5 polynomial, highest degree first.
#[inline(always)]
fn poly<V: Real>(c: &[f64; 6], z: V) -> V {
    let mut p = V::splat(c[0]);
    for &k in &c[1..] {
        p = p * z + V::splat(k);
    }
    p
}

/// cos x for |x| ≤ π, lane by lane (see the module).
#[inline(always)]
pub(crate) fn cos<V: Real>(x: V) -> V {
    let a = x.abs();
    let quarter = V::splat(std::f64::consts::FRAC_PI_4);
    let half = V::splat(PIO2_HI);
    let three = V::splat(3.0 * std::f64::consts::FRAC_PI_4);
    let up = (V::splat(PIO2_HI) - a) + V::splat(PIO2_LO);
    let down = (a - V::splat(PIO2_HI)) - V::splat(PIO2_LO);
    let back = (V::splat(PI_HI) - a) + V::splat(PI_LO);
    // r by the quarter of [0, π] that a is in (a ≤ π/2 below, a > π/2 above).
    let r_low = quarter.select_lt(a, up, a); // π/4 < a: up
    let r_high = three.select_lt(a, back, down); // 3π/4 < a: back
    let r = half.select_lt(a, r_high, r_low);
    let z = r * r;
    let sin = r + r * z * poly(&S, z);
    let cos = (V::splat(1.0) - V::splat(0.5) * z) + z * z * poly(&C, z);
    // The value by quarter: cos r, sin r, −sin r, −cos r.
    let first = quarter.select_lt(a, sin, cos);
    let second = three.select_lt(a, V::splat(0.0) - cos, V::splat(0.0) - sin);
    half.select_lt(a, second, first)
}

/// cos x of the scalar kernel (the same bits as every vector lane).
#[cfg(test)]
pub(crate) fn cos_f64(x: f64) -> f64 {
    cos(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::ulps;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    /// The stated bound, 2 ulp, on a dense grid of [−π, π], near the reflection points π/4,
    /// π/2, 3π/4, π and near 0; the exact values at 0 and ±π.
    #[test]
    fn cos_is_within_2_ulp_of_std() {
        let mut worst = (0.0f64, 0.0f64);
        let mut check = |x: f64| {
            let e = ulps(cos_f64(x), x.cos());
            if e > worst.0 {
                worst = (e, x);
            }
        };
        for i in -2_000_000..=2_000_000 {
            check(i as f64 * (PI / 2_000_000.0));
        }
        for x in [FRAC_PI_4, FRAC_PI_2, 3.0 * FRAC_PI_4, PI, 1e-300, 1e-8, 0.5] {
            let (mut lo, mut hi) = (x, x);
            for _ in 0..2000 {
                check(lo);
                check(-lo);
                if hi <= PI {
                    check(hi);
                }
                (lo, hi) = (lo.next_down(), hi.next_up());
            }
        }
        eprintln!("cos: worst {} ulp at x = {}", worst.0, worst.1);
        assert!(worst.0 <= 2.0, "{} ulp at x = {}", worst.0, worst.1);
        assert_eq!(cos_f64(0.0), 1.0);
        assert_eq!(cos_f64(PI), -1.0);
        assert_eq!(cos_f64(-PI), -1.0);
        assert!(cos_f64(f64::NAN).is_nan());
    }

    /// The SSE2, AVX2 and AVX-512F lanes give the scalar bits.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_lanes_give_the_scalar_bits() {
        use crate::simd::x86::{F64x2, F64x4, F64x8};
        let xs: Vec<f64> = (0..4096)
            .map(|i| (i as f64 - 2048.0) * (PI / 2048.0))
            .chain([FRAC_PI_2, FRAC_PI_2.next_up(), FRAC_PI_4, 3.0 * FRAC_PI_4, -0.0, f64::NAN])
            .chain([1e-310, PI.next_down(), 0.1, 0.2, -PI, PI, 1e-8, -1e-8, 2.0, -2.0])
            .collect();
        let want: Vec<u64> = xs.iter().map(|&x| cos_f64(x).to_bits()).collect();
        let same = |got: &[f64]| got.iter().zip(&want).all(|(g, w)| g.to_bits() == *w);
        let mut got = vec![0.0; xs.len()];
        for (c, out) in xs.chunks_exact(2).zip(got.chunks_exact_mut(2)) {
            cos(F64x2::load(c)).store(out);
        }
        assert!(same(&got), "SSE2");
        if crate::Isa::Avx2.is_supported() {
            #[target_feature(enable = "avx2")]
            fn run(xs: &[f64], got: &mut [f64]) {
                for (c, out) in xs.chunks_exact(4).zip(got.chunks_exact_mut(4)) {
                    cos(F64x4::load(c)).store(out);
                }
            }
            let mut got = vec![0.0; xs.len()];
            // SAFETY: `Isa::Avx2` is supported (checked above): AVX2.
            unsafe { run(&xs, &mut got) };
            assert!(same(&got), "AVX2");
        }
        if crate::Isa::Avx512.is_supported() {
            #[target_feature(enable = "avx512f")]
            fn run(xs: &[f64], got: &mut [f64]) {
                for (c, out) in xs.chunks_exact(8).zip(got.chunks_exact_mut(8)) {
                    cos(F64x8::load(c)).store(out);
                }
            }
            let mut got = vec![0.0; xs.len()];
            // SAFETY: `Isa::Avx512` is supported (checked above): AVX-512F.
            unsafe { run(&xs, &mut got) };
            assert!(same(&got), "AVX-512F");
        } else {
            eprintln!("cos: no AVX-512F on this host, its lanes not checked");
        }
    }
}
