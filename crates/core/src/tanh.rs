//! tanh for every kernel: one source, written over [`Real`], so that the scalar kernel and the
//! SSE2 and AVX2 lanes give the same bits (bando's V(h) = (v_max/2)[tanh((h − h_c)/w) +
//! tanh(h_c/w)]).
//!
//! For |x| < 0.625 the rational approximation of Cephes (`tanh.c`, S. L. Moshier),
//! tanh x = x + x·z·P(z)/Q(z) with z = x², written as one quotient (x·Q + x·z·P)/Q; above,
//! tanh |x| = (s − 1)/(s + 1) with s = exp(2 min(|x|, 20)), whose cancellation is harmless
//! there (s ≥ e^1.25); tanh 20 rounds to 1. The exponential is Cephes' (`exp.c`):
//! y = k ln 2 + r, |r| ≤ ln 2/2, e^r = (R_Q + r R_P)/(R_Q − r R_P) with R_P, R_Q polynomials
//! in r², so s = 2^k (R_Q + r R_P)/(R_Q − r R_P) and (s − 1)/(s + 1) is one quotient too.
//! Both branches are computed and one is selected per lane (no branch), with one division,
//! and the sign is copied from x. NaN gives NaN, ±∞ gives ±1.
//!
//! Accuracy (tested against `f64::tanh` on a dense grid of [−30, 30] and across binades down
//! to 1e-300): relative error below 4 ulp (2⁻⁵⁰ ≈ 8.9e-16) everywhere.

use crate::simd::Real;

/// Cephes' P, highest degree first.
const P: [f64; 3] =
    [-9.643_991_794_250_523e-1, -9.928_772_310_019_186e1, -1.614_687_684_417_079_5e3];
/// Cephes' Q without its leading 1, highest degree first.
const Q: [f64; 3] = [1.128_116_784_916_329_3e2, 2.235_488_390_601_004_5e3, 4.844_063_053_251_255e3];

/// The rounding constant 1.5·2⁵²: t + R − R rounds t to an integer, and the low bits of
/// t + R are that integer.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// log₂ e.
const LOG2E: f64 = std::f64::consts::LOG2_E;
/// ln 2 = LN2_HI + LN2_LO, LN2_HI with 15 significant bits so that k·LN2_HI is exact.
const LN2_HI: f64 = 6.931_457_519_531_25e-1;
const LN2_LO: f64 = 1.428_606_820_309_417_2e-6;
/// Cephes' exp numerator R_P(r²), highest degree first.
const EXP_P: [f64; 3] = [1.261_771_930_748_105_9e-4, 3.029_944_077_074_419_6e-2, 1.0]; // Cephes: 9.99…9910e-1, which rounds to 1
/// Cephes' exp denominator R_Q(r²), highest degree first.
const EXP_Q: [f64; 4] = [
    3.001_985_051_386_644_5e-6,
    2.524_483_403_496_841e-3,
    2.272_655_482_081_550_3e-1,
    2.000_000_000_000_000_0,
];

/// tanh x, lane by lane (see the module).
#[inline(always)]
pub(crate) fn tanh<V: Real>(x: V) -> V {
    let a = x.abs();
    // |x| < 0.625: (x·Q + x·z·P)/Q.
    let z = a * a;
    let p = (V::splat(P[0]) * z + V::splat(P[1])) * z + V::splat(P[2]);
    let q = ((z + V::splat(Q[0])) * z + V::splat(Q[1])) * z + V::splat(Q[2]);
    // Otherwise: s = exp(y), y = 2 min(20, |x|) (minpd keeps a NaN in its second operand),
    // y = k ln 2 + r, s = 2^k (R_Q + r R_P)/(R_Q − r R_P).
    let y = V::splat(2.0) * V::splat(20.0).min(a);
    let t = y * V::splat(LOG2E) + V::splat(ROUND);
    let k = t - V::splat(ROUND);
    let r = (y - k * V::splat(LN2_HI)) - k * V::splat(LN2_LO);
    let rr = r * r;
    let rp = r * ((V::splat(EXP_P[0]) * rr + V::splat(EXP_P[1])) * rr + V::splat(EXP_P[2]));
    let rq = ((V::splat(EXP_Q[0]) * rr + V::splat(EXP_Q[1])) * rr + V::splat(EXP_Q[2])) * rr
        + V::splat(EXP_Q[3]);
    let up = t.pow2_of_rounded() * (rq + rp);
    let down = rq - rp;
    let small = V::splat(0.625);
    let num = a.select_lt(small, a * q + a * z * p, up - down);
    let den = a.select_lt(small, q, up + down);
    (num / den).copysign(x)
}

/// tanh x of the scalar kernel (the same bits as every vector lane).
pub(crate) fn tanh_f64(x: f64) -> f64 {
    tanh(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::ulps;

    /// The stated bound, 4 ulp, on a dense grid of [−30, 30], across binades down to 1e-300,
    /// at the branch point 0.625 and at the clamp 20; exact values at 0, ±∞ and NaN.
    #[test]
    fn tanh_is_within_4_ulp_of_std() {
        let mut worst = (0.0f64, 0.0f64);
        let mut check = |x: f64| {
            let e = ulps(tanh_f64(x), x.tanh());
            if e > worst.0 {
                worst = (e, x);
            }
        };
        for i in -3_000_000..=3_000_000 {
            check(i as f64 * 1e-5);
        }
        for e in -300..2 {
            for m in [1.0, 1.234_567, 3.3, 7.77] {
                check(m * 10f64.powi(e));
                check(-m * 10f64.powi(e));
            }
        }
        for x in [0.625, 20.0, 18.0, 19.5, 40.0, 1e300, f64::MAX, f64::MIN_POSITIVE] {
            for x in [x, x.next_up(), x.next_down(), -x] {
                check(x);
            }
        }
        eprintln!("tanh: worst {} ulp at x = {}", worst.0, worst.1);
        assert!(worst.0 <= 4.0, "{} ulp at x = {}", worst.0, worst.1);
        assert_eq!(tanh_f64(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh_f64(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(tanh_f64(f64::INFINITY), 1.0);
        assert_eq!(tanh_f64(f64::NEG_INFINITY), -1.0);
        assert!(tanh_f64(f64::NAN).is_nan());
    }

    /// The SSE2, AVX2 and AVX-512F lanes give the scalar bits.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_lanes_give_the_scalar_bits() {
        use crate::simd::x86::{F64x2, F64x4, F64x8};
        let xs: Vec<f64> = (0..4000)
            .map(|i| (i as f64 - 2000.0) * 0.0137)
            .chain([f64::NAN, f64::INFINITY, -0.0, 0.625, 1e-310])
            .collect();
        let want: Vec<u64> = xs.iter().map(|&x| tanh_f64(x).to_bits()).collect();
        let mut got = vec![0.0; xs.len()];
        for (c, out) in xs.chunks(2).zip(got.chunks_mut(2)) {
            if c.len() == 2 {
                tanh(F64x2::load(c)).store(out);
            } else {
                out[0] = tanh_f64(c[0]);
            }
        }
        assert!(got.iter().zip(&want).all(|(g, w)| g.to_bits() == *w), "SSE2");
        if crate::Isa::Avx2.is_supported() {
            #[target_feature(enable = "avx2")]
            fn run(xs: &[f64], got: &mut [f64]) {
                for (c, out) in xs.chunks_exact(4).zip(got.chunks_exact_mut(4)) {
                    tanh(F64x4::load(c)).store(out);
                }
            }
            let mut got = want.iter().map(|&w| f64::from_bits(w)).collect::<Vec<_>>();
            // SAFETY: `Isa::Avx2` is supported (checked above): AVX2.
            unsafe { run(&xs, &mut got) };
            assert!(got.iter().zip(&want).all(|(g, w)| g.to_bits() == *w), "AVX2");
        }
        if crate::Isa::Avx512.is_supported() {
            #[target_feature(enable = "avx512f")]
            fn run(xs: &[f64], got: &mut [f64]) {
                for (c, out) in xs.chunks(8).zip(got.chunks_mut(8)) {
                    if c.len() == 8 {
                        crate::tanh::tanh(F64x8::load(c)).store(out);
                    } else {
                        c.iter().zip(out).for_each(|(&x, o)| *o = tanh_f64(x));
                    }
                }
            }
            let mut got = vec![0.0; xs.len()];
            // SAFETY: `Isa::Avx512` is supported (checked above): AVX-512F.
            unsafe { run(&xs, &mut got) };
            assert!(got.iter().zip(&want).all(|(g, w)| g.to_bits() == *w), "AVX-512F");
        } else {
            eprintln!("tanh: no AVX-512F on this host, its lanes not checked");
        }
    }
}
