//! rand_distr 0.6's `StandardNormal`, with its common case inlined.
//!
//! rand_distr draws a standard normal by the ZIGNOR ziggurat (Doornik 2005, "An improved
//! ziggurat method to generate normal random samples"): one 64-bit word `w` gives the layer
//! i = w mod 256 and u ∈ [−1, 1) from its top 52 bits, and x = u·x_i is returned at once when
//! |x| < x_{i+1} (about 99% of draws). [`fast`] is that test, bit for bit (the same table, the
//! same two floating-point operations); when it fails, [`slow`] hands the word back to
//! rand_distr itself, which repeats the test, fails it identically and goes on to the wedge
//! or the tail, drawing further words from the stream. So the normals are exactly
//! rand_distr's for any stream of words, which the tests check on 1.2·10⁷ draws and at every
//! layer boundary.

use rand_core::{Infallible, TryRng};
use rand_distr::{Distribution, StandardNormal};

/// x_i, the abscissae of rand_distr 0.6's 256-layer normal ziggurat (`ZIG_NORM_X` in its
/// `ziggurat_tables.rs`, MIT OR Apache-2.0), copied literal for literal so that they parse
/// to the same doubles.
#[allow(clippy::excessive_precision)]
#[rustfmt::skip]
static ZIG_NORM_X: [f64; 257] = [
    3.910757959537090045, 3.654152885361008796, 3.449278298560964462, 3.320244733839166074,
    3.224575052047029100, 3.147889289517149969, 3.083526132001233044, 3.027837791768635434,
    2.978603279880844834, 2.934366867207854224, 2.894121053612348060, 2.857138730872132548,
    2.822877396825325125, 2.790921174000785765, 2.760944005278822555, 2.732685359042827056,
    2.705933656121858100, 2.680514643284522158, 2.656283037575502437, 2.633116393630324570,
    2.610910518487548515, 2.589575986706995181, 2.569035452680536569, 2.549221550323460761,
    2.530075232158516929, 2.511544441625342294, 2.493583041269680667, 2.476149939669143318,
    2.459208374333311298, 2.442725318198956774, 2.426670984935725972, 2.411018413899685520,
    2.395743119780480601, 2.380822795170626005, 2.366237056715818632, 2.351967227377659952,
    2.337996148795031370, 2.324308018869623016, 2.310888250599850036, 2.297723348901329565,
    2.284800802722946056, 2.272108990226823888, 2.259637095172217780, 2.247375032945807760,
    2.235313384928327984, 2.223443340090905718, 2.211756642882544366, 2.200245546609647995,
    2.188902771624720689, 2.177721467738641614, 2.166695180352645966, 2.155817819875063268,
    2.145083634046203613, 2.134487182844320152, 2.124023315687815661, 2.113687150684933957,
    2.103474055713146829, 2.093379631137050279, 2.083399693996551783, 2.073530263516978778,
    2.063767547809956415, 2.054107931648864849, 2.044547965215732788, 2.035084353727808715,
    2.025713947862032960, 2.016433734904371722, 2.007240830558684852, 1.998132471356564244,
    1.989106007615571325, 1.980158896898598364, 1.971288697931769640, 1.962493064942461896,
    1.953769742382734043, 1.945116560006753925, 1.936531428273758904, 1.928012334050718257,
    1.919557336591228847, 1.911164563769282232, 1.902832208548446369, 1.894558525668710081,
    1.886341828534776388, 1.878180486290977669, 1.870072921069236838, 1.862017605397632281,
    1.854013059758148119, 1.846057850283119750, 1.838150586580728607, 1.830289919680666566,
    1.822474540091783224, 1.814703175964167636, 1.806974591348693426, 1.799287584547580199,
    1.791640986550010028, 1.784033659547276329, 1.776464495522344977, 1.768932414909077933,
    1.761436365316706665, 1.753975320315455111, 1.746548278279492994, 1.739154261283669012,
    1.731792314050707216, 1.724461502945775715, 1.717160915015540690, 1.709889657069006086,
    1.702646854797613907, 1.695431651932238548, 1.688243209434858727, 1.681080704722823338,
    1.673943330923760353, 1.666830296159286684, 1.659740822855789499, 1.652674147080648526,
    1.645629517902360339, 1.638606196773111146, 1.631603456932422036, 1.624620582830568427,
    1.617656869570534228, 1.610711622367333673, 1.603784156023583041, 1.596873794420261339,
    1.589979870021648534, 1.583101723393471438, 1.576238702733332886, 1.569390163412534456,
    1.562555467528439657, 1.555733983466554893, 1.548925085471535512, 1.542128153226347553,
    1.535342571438843118, 1.528567729435024614, 1.521803020758293101, 1.515047842773992404,
    1.508301596278571965, 1.501563685112706548, 1.494833515777718391, 1.488110497054654369,
    1.481394039625375747, 1.474683555695025516, 1.467978458615230908, 1.461278162507407830,
    1.454582081885523293, 1.447889631277669675, 1.441200224845798017, 1.434513276002946425,
    1.427828197027290358, 1.421144398672323117, 1.414461289772464658, 1.407778276843371534,
    1.401094763676202559, 1.394410150925071257, 1.387723835686884621, 1.381035211072741964,
    1.374343665770030531, 1.367648583594317957, 1.360949343030101844, 1.354245316759430606,
    1.347535871177359290, 1.340820365893152122, 1.334098153216083604, 1.327368577624624679,
    1.320630975217730096, 1.313884673146868964, 1.307128989027353860, 1.300363230327433728,
    1.293586693733517645, 1.286798664489786415, 1.279998415710333237, 1.273185207661843732,
    1.266358287014688333, 1.259516886060144225, 1.252660221891297887, 1.245787495544997903,
    1.238897891102027415, 1.231990574742445110, 1.225064693752808020, 1.218119375481726552,
    1.211153726239911244, 1.204166830140560140, 1.197157747875585931, 1.190125515422801650,
    1.183069142678760732, 1.175987612011489825, 1.168879876726833800, 1.161744859441574240,
    1.154581450355851802, 1.147388505416733873, 1.140164844363995789, 1.132909248648336975,
    1.125620459211294389, 1.118297174115062909, 1.110938046009249502, 1.103541679420268151,
    1.096106627847603487, 1.088631390649514197, 1.081114409698889389, 1.073554065787871714,
    1.065948674757506653, 1.058296483326006454, 1.050595664586207123, 1.042844313139370538,
    1.035040439828605274, 1.027181966030751292, 1.019266717460529215, 1.011292417434978441,
    1.003256679539591412, 0.995156999629943084, 0.986990747093846266, 0.978755155288937750,
    0.970447311058864615, 0.962064143217605250, 0.953602409875572654, 0.945058684462571130,
    0.936429340280896860, 0.927710533396234771, 0.918898183643734989, 0.909987953490768997,
    0.900975224455174528, 0.891855070726792376, 0.882622229578910122, 0.873271068082494550,
    0.863795545546826915, 0.854189171001560554, 0.844444954902423661, 0.834555354079518752,
    0.824512208745288633, 0.814306670128064347, 0.803929116982664893, 0.793369058833152785,
    0.782615023299588763, 0.771654424216739354, 0.760473406422083165, 0.749056662009581653,
    0.737387211425838629, 0.725446140901303549, 0.713212285182022732, 0.700661841097584448,
    0.687767892786257717, 0.674499822827436479, 0.660822574234205984, 0.646695714884388928,
    0.632072236375024632, 0.616896989996235545, 0.601104617743940417, 0.584616766093722262,
    0.567338257040473026, 0.549151702313026790, 0.529909720646495108, 0.509423329585933393,
    0.487443966121754335, 0.463634336771763245, 0.437518402186662658, 0.408389134588000746,
    0.375121332850465727, 0.335737519180459465, 0.286174591747260509, 0.215241895913273806,
    0.000000000000000000,
];

/// The exponent bits of [2, 4): `into_float_with_exponent(1)` of rand.
const EXP_TWO: u64 = (1023 + 1) << 52;

/// The ziggurat's first test on word `w`: (x, true) when x is rand_distr's normal for `w`
/// alone, (x, false) when rand_distr goes on to the wedge or the tail.
#[inline(always)]
pub(crate) fn fast(w: u64) -> (f64, bool) {
    let i = (w & 0xff) as usize;
    let u = f64::from_bits((w >> 12) | EXP_TWO) - 3.0;
    let x = u * ZIG_NORM_X[i];
    (x, x.abs() < ZIG_NORM_X[i + 1])
}

/// [`fast`] on 4 words with AVX: the table read by scalar loads (gathers are slower on the
/// machines measured), the same two floating-point operations per lane. Returns x and the
/// mask of the lanes whose normal is x (bit l for word l).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn fast_x4_avx2(w: &[u64]) -> (std::arch::x86_64::__m256d, i32) {
    use std::arch::x86_64::*;
    let w: &[u64; 4] = w[..4].try_into().unwrap();
    let i = w.map(|w| (w & 0xff) as usize);
    let t = &ZIG_NORM_X;
    let xi = _mm256_set_pd(t[i[3]], t[i[2]], t[i[1]], t[i[0]]);
    let next = _mm256_set_pd(t[i[3] + 1], t[i[2] + 1], t[i[1] + 1], t[i[0] + 1]);
    // SAFETY: `w` holds 4 words (unaligned load).
    let w = unsafe { _mm256_loadu_si256(w.as_ptr().cast()) };
    let bits = _mm256_or_si256(_mm256_srli_epi64::<12>(w), _mm256_set1_epi64x(EXP_TWO as i64));
    let u = _mm256_sub_pd(_mm256_castsi256_pd(bits), _mm256_set1_pd(3.0));
    let x = _mm256_mul_pd(u, xi);
    let abs = _mm256_and_pd(x, _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX)));
    (x, _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(abs, next)))
}

/// [`fast`] on 8 words with AVX-512F: the same two floating-point operations per lane, the
/// table read by two gathers (scalar loads were 1.8× slower per normal on the machine
/// measured, see BENCHMARKS.md). Returns x and the mask of the lanes whose normal is x (bit l
/// for word l).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn fast_x8_avx512(w: std::arch::x86_64::__m512i) -> (std::arch::x86_64::__m512d, u8) {
    use std::arch::x86_64::*;
    let t = ZIG_NORM_X.as_ptr();
    let i = _mm512_and_si512(w, _mm512_set1_epi64(0xff));
    // SAFETY: every index is < 256, so i and i + 1 are in the table of 257.
    let (xi, next) =
        unsafe { (_mm512_i64gather_pd::<8>(i, t), _mm512_i64gather_pd::<8>(i, t.add(1))) };
    let bits = _mm512_or_si512(_mm512_srli_epi64::<12>(w), _mm512_set1_epi64(EXP_TWO as i64));
    let u = _mm512_sub_pd(_mm512_castsi512_pd(bits), _mm512_set1_pd(3.0));
    let x = _mm512_mul_pd(u, xi);
    (x, _mm512_cmp_pd_mask::<_CMP_LT_OQ>(_mm512_abs_pd(x), next))
}

/// The normal whose first word `w` failed [`fast`]: rand_distr's own sampler, fed `w` again
/// and then the following words of `rng`.
#[cold]
#[inline(never)]
pub(crate) fn slow<R: TryRng<Error = Infallible>>(w: u64, rng: &mut R) -> f64 {
    StandardNormal.sample(&mut Replay { first: Some(w), rng })
}

/// The normal drawn from `rng`'s next words: the same value and the same words as
/// `StandardNormal.sample(rng)`.
#[inline(always)]
pub(crate) fn sample<R: TryRng<Error = Infallible>>(rng: &mut R) -> f64 {
    let Ok(w) = rng.try_next_u64();
    match fast(w) {
        (x, true) => x,
        _ => slow(w, rng),
    }
}

/// A word source that yields `first` once, then the words of `rng`.
struct Replay<'a, R> {
    first: Option<u64>,
    rng: &'a mut R,
}

impl<R: TryRng<Error = Infallible>> TryRng for Replay<'_, R> {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        self.try_next_u64().map(|w| w as u32)
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        match self.first.take() {
            Some(w) => Ok(w),
            None => self.rng.try_next_u64(),
        }
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        // rand_distr's normal never asks for bytes; kept word-consistent anyway.
        super::philox::fill_bytes(dst, || {
            let Ok(w) = self.try_next_u64();
            w
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::philox::philox4x32_10;

    /// Words of a counter: Philox4x32-10 of (i, 0, 0, tag) under key (1, 2), two per block,
    /// so that the comparisons see well-mixed words.
    struct Words {
        tag: u32,
        i: u32,
        spare: Option<u64>,
        used: u64,
    }

    impl Words {
        fn new(tag: u32) -> Self {
            Words { tag, i: 0, spare: None, used: 0 }
        }
    }

    impl TryRng for Words {
        type Error = Infallible;
        fn try_next_u32(&mut self) -> Result<u32, Infallible> {
            self.try_next_u64().map(|w| w as u32)
        }
        fn try_next_u64(&mut self) -> Result<u64, Infallible> {
            self.used += 1;
            if let Some(w) = self.spare.take() {
                return Ok(w);
            }
            let x = philox4x32_10([self.i, 0, 0, self.tag], [1, 2]);
            self.i += 1;
            self.spare = Some(u64::from(x[3]) << 32 | u64::from(x[2]));
            Ok(u64::from(x[1]) << 32 | u64::from(x[0]))
        }
        fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
            for chunk in dst.chunks_mut(8) {
                let w = self.try_next_u64()?.to_le_bytes();
                chunk.copy_from_slice(&w[..chunk.len()]);
            }
            Ok(())
        }
    }

    /// 1.2·10⁷ draws from the same words: identical bits, and the same number of words used.
    #[test]
    fn same_normals_and_words_as_rand_distr_on_twelve_million_draws() {
        let (mut a, mut b) = (Words::new(7), Words::new(7));
        let mut slow_draws = 0u64;
        for k in 0..12_000_000u64 {
            let want: f64 = StandardNormal.sample(&mut a);
            let before = b.used;
            let got = sample(&mut b);
            slow_draws += u64::from(b.used - before > 1);
            assert_eq!(got.to_bits(), want.to_bits(), "draw {k}: {got} vs {want}");
            assert_eq!(a.used, b.used, "draw {k}: words used differ");
        }
        // The tail and the wedges were exercised: about 1.2% of draws take more than one word.
        assert!(slow_draws > 100_000, "only {slow_draws} draws took the slow path");
    }

    /// At every layer i and on both signs, words whose u puts x = u·x_i within a few steps of
    /// the threshold x_{i+1} (the grid of u is 2⁻⁵¹) give rand_distr's normal and words.
    #[test]
    fn same_normals_as_rand_distr_at_every_layer_boundary() {
        for i in 0..256u64 {
            let ratio = ZIG_NORM_X[i as usize + 1] / ZIG_NORM_X[i as usize];
            for sign in [-1.0, 1.0] {
                // u = −1 + m·2⁻⁵¹, so m = (u + 1)·2⁵¹.
                let centre = ((sign * ratio + 1.0) * 2f64.powi(51)).round() as i64;
                for m in centre - 4..=centre + 4 {
                    let m = m.clamp(0, (1 << 52) - 1) as u64;
                    let w = m << 12 | i;
                    let (mut a, mut b) = (Words::new(i as u32), Words::new(i as u32));
                    let want: f64 =
                        StandardNormal.sample(&mut Replay { first: Some(w), rng: &mut a });
                    let got = match fast(w) {
                        (x, true) => x,
                        _ => slow(w, &mut b),
                    };
                    assert_eq!(got.to_bits(), want.to_bits(), "layer {i}, m {m}");
                    assert_eq!(a.used, b.used, "layer {i}, m {m}: words used differ");
                }
            }
        }
    }

    /// The AVX-512F common case is [`fast`] lane by lane, bit for bit, on 8·10⁵ mixed words
    /// and on words at every layer boundary.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx512_lanes_are_the_scalar_test() {
        if !crate::Isa::Avx512.is_supported() {
            eprintln!("ziggurat: no AVX-512F on this host, its lanes not checked");
            return;
        }
        #[target_feature(enable = "avx512f")]
        fn check(w: &[u64; 8]) {
            use std::arch::x86_64::*;
            let want = w.map(fast);
            // SAFETY: `w` holds 8 words (unaligned load).
            let (x, ok) = fast_x8_avx512(unsafe { _mm512_loadu_epi64(w.as_ptr().cast()) });
            // SAFETY: a vector of eight doubles is eight f64.
            let x = unsafe { std::mem::transmute::<__m512d, [f64; 8]>(x) };
            for (l, (v, pass)) in want.iter().enumerate() {
                assert_eq!(x[l].to_bits(), v.to_bits(), "word {:#x}", w[l]);
                assert_eq!(ok >> l & 1 == 1, *pass, "word {:#x}", w[l]);
            }
        }
        let mut words = Words::new(3);
        let mut rejected = 0;
        for _ in 0..100_000 {
            let w: [u64; 8] = std::array::from_fn(|_| words.try_next_u64().unwrap());
            rejected += w.iter().filter(|&&w| !fast(w).1).count();
            // SAFETY: `Isa::Avx512` is supported (checked above): AVX-512F.
            unsafe { check(&w) };
        }
        assert!(rejected > 1000, "only {rejected} words failed the test");
        for i in 0..256u64 {
            let ratio = ZIG_NORM_X[i as usize + 1] / ZIG_NORM_X[i as usize];
            for sign in [-1.0, 1.0] {
                let centre = ((sign * ratio + 1.0) * 2f64.powi(51)).round() as i64;
                let w: [u64; 8] = std::array::from_fn(|d| {
                    let m = (centre - 4 + d as i64).clamp(0, (1 << 52) - 1) as u64;
                    m << 12 | i
                });
                // SAFETY: `Isa::Avx512` is supported (checked above): AVX-512F.
                unsafe { check(&w) };
            }
        }
    }

    /// x_0..x_254 are rand_distr's: with u = 1/2 (exact), rand_distr returns x_i/2.
    #[test]
    fn the_table_is_rand_distr_s() {
        for i in 0..255u64 {
            let w = (3u64 << 50) << 12 | i; // u = −1 + 1.5 = 0.5
            let mut rng = Words::new(0);
            let x: f64 = StandardNormal.sample(&mut Replay { first: Some(w), rng: &mut rng });
            assert_eq!(rng.used, 0, "layer {i} took the fast path");
            assert_eq!((2.0 * x).to_bits(), ZIG_NORM_X[i as usize].to_bits(), "x_{i}");
        }
        assert_eq!(ZIG_NORM_X[256], 0.0);
    }
}
