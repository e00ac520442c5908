//! The exact sampler of the linear model (`time.scheme = "exact"`): one Gaussian transition
//! per record interval Δ, from matrices precomputed by phcf-theory (`exact_transition`).
//!
//! With U(x) = (αx)²/2 and a linear control, Eq. (ModMicro) is a linear SDE with additive noise
//! (an Ornstein–Uhlenbeck process on the ring, seed section 3), so its transition over Δ is
//! known exactly:
//!
//! ```text
//! y(t + Δ) = E y(t) + m + F ξ,   E = e^{A_y Δ},  m = ∫₀^Δ e^{A_y s} b_y ds,
//! F Fᵀ = Q(Δ) = ∫₀^Δ e^{A_y s} Σ_y Σ_yᵀ e^{A_yᵀ s} ds,   ξ ~ N(0, I_{2N}),
//! ```
//!
//! in the reduced coordinates y = (Δq_1, …, Δq_{N−1}, p_1, …, p_N, q_1) ∈ R^{2N}. The gap sum
//! Σ Δq_n = L is invariant (d Σ Δq_n = Σ (p_{n+1} − p_n) dt = 0), so it is not a coordinate:
//! Δq_N = L − Σ_{n<N} Δq_n is recovered after every step, and the direction of Q(Δ) that is
//! singular in the full coordinates (Δq, p, q_1) never appears (no jitter, Σ Δq_n = L to
//! rounding). F is lower triangular (a Cholesky factor). This file only applies the arrays:
//! phcf-core stays free of linear-algebra dependencies.
//!
//! Cost per replica and record: (2N)² multiply-adds for E, N(2N + 1) for F, 2N normals
//! (N = 20: 2420 multiply-adds and 40 normals, against Δ/δt · N = 2000 normals and steps of the
//! paper's scheme at δt = 0.001, Δ = 0.1).

use crate::functions::Potential;
use crate::isa::Isa;
use crate::params::Model;
use crate::state::State;

/// Replicas advanced together by [`ExactStep::advance`] (structure of arrays across
/// replicas, so that the products vectorise across lanes).
pub const EXACT_LANES: usize = 8;

/// The exact transition over one record interval as plain arrays, for a model of N vehicles
/// on a ring of length L (dimension d = 2N, coordinates as in the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct ExactStep {
    vehicles: usize,
    length: f64,
    /// E, row-major d × d.
    mean_map: Vec<f64>,
    /// m, length d.
    offset: Vec<f64>,
    /// The rows of the lower-triangular F, packed: row i holds F[i][0..=i].
    factor: Vec<f64>,
}

impl ExactStep {
    /// The transition from its arrays: E (row-major d × d), m (d) and the lower triangle of F
    /// (row-major, d × d, entries above the diagonal ignored), d = 2N.
    ///
    /// # Panics
    /// If N < 2 or the lengths are not d², d, d².
    pub fn new(
        vehicles: usize,
        length: f64,
        mean_map: Vec<f64>,
        offset: Vec<f64>,
        factor: &[f64],
    ) -> Self {
        let d = 2 * vehicles;
        assert!(vehicles >= 2, "N >= 2 vehicles");
        assert_eq!(mean_map.len(), d * d, "E is 2N × 2N");
        assert_eq!(offset.len(), d, "m has 2N entries");
        assert_eq!(factor.len(), d * d, "F is 2N × 2N");
        let factor = (0..d).flat_map(|i| factor[i * d..=i * d + i].iter().copied()).collect();
        ExactStep { vehicles, length, mean_map, offset, factor }
    }

    /// d = 2N, the dimension of y and the number of normals per step.
    pub fn dim(&self) -> usize {
        2 * self.vehicles
    }

    /// Whether this transition is for `model` (the same N and L).
    pub fn fits(&self, model: &Model) -> bool {
        self.vehicles == model.vehicles() && self.length == model.length()
    }

    /// y of lane `lane` from `state`.
    pub fn load(&self, state: &State, y: &mut [[f64; EXACT_LANES]], lane: usize) {
        let n = self.vehicles;
        for (k, &g) in state.gaps[..n - 1].iter().enumerate() {
            y[k][lane] = g;
        }
        for (k, &p) in state.speeds.iter().enumerate() {
            y[n - 1 + k][lane] = p;
        }
        y[2 * n - 1][lane] = state.lead;
    }

    /// The state of lane `lane` of y: Δq_N = L − Σ_{n<N} Δq_n.
    #[allow(clippy::needless_range_loop)] // k indexes y and the state
    pub fn store(&self, y: &[[f64; EXACT_LANES]], lane: usize, state: &mut State) {
        let n = self.vehicles;
        state.gaps.resize(n, 0.0);
        state.speeds.resize(n, 0.0);
        let mut sum = 0.0;
        for k in 0..n - 1 {
            state.gaps[k] = y[k][lane];
            sum += y[k][lane];
        }
        state.gaps[n - 1] = self.length - sum;
        for k in 0..n {
            state.speeds[k] = y[n - 1 + k][lane];
        }
        state.lead = y[2 * n - 1][lane];
    }

    /// The observables of every lane of y, in the order of [`crate::OBSERVABLES`], and
    /// whether the lane's state is finite: for each lane the bits of
    /// [`crate::Observables::of`] and [`State::is_finite`] on the state that
    /// [`ExactStep::store`] gives (Δq_N = L − Σ_{n<N} Δq_n), with the same operations in the
    /// same order per lane (the sums start at the neutral element of f64's `Sum`, as the
    /// iterator sums there do), eight lanes per vector operation.
    pub fn observables(
        &self,
        model: &Model,
        y: &[[f64; EXACT_LANES]],
    ) -> ([[f64; 6]; EXACT_LANES], [bool; EXACT_LANES]) {
        assert!(y.len() == self.dim() && self.fits(model), "y of this transition's model");
        match Isa::current() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::current` is supported on this machine, and `Isa::Avx512`
            // guarantees AVX-512F.
            Isa::Avx512 => unsafe { self.observables_avx512(model, y) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above; `Isa::Avx2` guarantees AVX.
            Isa::Avx2 => unsafe { self.observables_avx(model, y) },
            _ => self.observables_body(model, y),
        }
    }

    /// [`Self::observables_body`] compiled for AVX-512F (the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn observables_avx512(
        &self,
        model: &Model,
        y: &[[f64; EXACT_LANES]],
    ) -> ([[f64; 6]; EXACT_LANES], [bool; EXACT_LANES]) {
        self.observables_body(model, y)
    }

    /// [`Self::observables_body`] compiled for AVX (the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn observables_avx(
        &self,
        model: &Model,
        y: &[[f64; EXACT_LANES]],
    ) -> ([[f64; 6]; EXACT_LANES], [bool; EXACT_LANES]) {
        self.observables_body(model, y)
    }

    /// The lanes' observables, written as [`crate::Observables::of`] is, one loop over the
    /// vehicles per sum.
    #[inline(always)]
    fn observables_body(
        &self,
        model: &Model,
        y: &[[f64; EXACT_LANES]],
    ) -> ([[f64; 6]; EXACT_LANES], [bool; EXACT_LANES]) {
        const L: usize = EXACT_LANES;
        let n = self.vehicles;
        let nf = n as f64;
        let (gaps, rest) = y.split_at(n - 1);
        let (speeds, lead) = rest.split_at(n);
        let h = model.mean_gap();
        let a2 = model.alpha() * model.alpha();
        let quadratic = model.potential() == Potential::Quadratic;
        let u = model.potential();
        // The neutral element of `Iterator::sum` of f64, where Observables::of's sums start.
        let zero = std::iter::empty::<f64>().sum::<f64>();
        // One pass over the vehicles for the sums that do not need p̄ (each sum still in
        // vehicle order: only independent sums share the loop, so their additions overlap):
        // Δq_N as `store` computes it (a sum from +0.0), Σ p, Σ p², and over Δq_1..Δq_{N−1}
        // the gap variance's sum, the minimum and the potential's sum, which Δq_N then ends.
        let mut sum = [0.0f64; L];
        let (mut s, mut kinetic) = ([zero; L], [zero; L]);
        let (mut gv, mut min, mut pot) = ([zero; L], [f64::INFINITY; L], [zero; L]);
        // The pass, for a potential term U(x) (a macro, not a closure: closures are not
        // inlined into the `target_feature` callers), written once per potential so that the
        // quadratic one's loop has no call in it.
        macro_rules! pass {
            ($u:expr) => {{
                let term = $u;
                macro_rules! gap_terms {
                    ($g:expr) => {{
                        let g: &[f64; L] = $g;
                        for l in 0..L {
                            gv[l] += (g[l] - h) * (g[l] - h);
                            min[l] = min[l].min(g[l]);
                            pot[l] += term(g[l]);
                        }
                    }};
                }
                for (g, p) in gaps.iter().zip(speeds) {
                    for l in 0..L {
                        sum[l] += g[l];
                        s[l] += p[l];
                        kinetic[l] += p[l] * p[l];
                    }
                    gap_terms!(g);
                }
                let p = &speeds[n - 1];
                for l in 0..L {
                    s[l] += p[l];
                    kinetic[l] += p[l] * p[l];
                }
                let last: [f64; L] = std::array::from_fn(|l| self.length - sum[l]);
                gap_terms!(&last);
                last
            }};
        }
        let last = if quadratic { pass!(|x: f64| x * x) } else { pass!(|x: f64| u.value(a2, x)) };
        let mean: [f64; L] = std::array::from_fn(|l| s[l] / nf);
        let mut v = [zero; L];
        for p in speeds {
            for l in 0..L {
                v[l] += (p[l] - mean[l]) * (p[l] - mean[l]);
            }
        }
        let potential: [f64; L] =
            std::array::from_fn(|l| if quadratic { 0.5 * a2 * pot[l] } else { pot[l] });
        let gaps = || gaps.iter().chain(std::iter::once(&last));
        // 0·x is ±0 for a finite x and NaN for ±∞ and NaN: the sum is NaN iff some entry of
        // the lane's state is not finite (a float sum, so that it vectorises).
        let mut check = [0.0f64; L];
        for row in gaps().chain(speeds).chain(lead) {
            for l in 0..L {
                check[l] += row[l] * 0.0;
            }
        }
        let finite = check.map(|c| c == 0.0);
        let obs = std::array::from_fn(|l| {
            [
                mean[l],
                v[l] / (nf - 1.0),
                gv[l] / (nf - 1.0),
                min[l],
                speeds[0][l],
                (0.5 * kinetic[l] + potential[l]) / nf,
            ]
        });
        (obs, finite)
    }

    /// One exact step of every lane: y ← E y + m + F ξ, with `ξ[j][lane]` the j-th normal of the
    /// lane; `next` is scratch of d rows. Each lane's arithmetic is the same sequence of IEEE
    /// operations, fused multiply-adds (`f64::mul_add`, correctly rounded on every machine: in
    /// hardware with FMA, in software without) starting from m_i, E_ij y_j for j = 0, 1, …,
    /// then F_ij ξ_j for j ≤ i; so a lane's result does not depend on the other lanes, the
    /// instruction set or the machine.
    ///
    /// # Panics
    /// If y, ξ or `next` do not have d rows.
    pub fn advance(
        &self,
        y: &mut [[f64; EXACT_LANES]],
        xi: &[[f64; EXACT_LANES]],
        next: &mut [[f64; EXACT_LANES]],
    ) {
        let d = self.dim();
        assert!(y.len() == d && xi.len() == d && next.len() == d, "rows of y, ξ, next = 2N");
        match Isa::current() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::current` is supported on this machine, and `Isa::Avx512`
            // guarantees AVX-512F.
            Isa::Avx512 => unsafe { self.advance_avx512(y, xi, next) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above; `Isa::Avx2` guarantees AVX2 and FMA.
            Isa::Avx2 => unsafe { self.advance_avx2(y, xi, next) },
            _ => self.advance_body::<4>(y, xi, next),
        }
    }

    /// [`Self::advance_body`] compiled for AVX2 and FMA (wider vectors, the fused
    /// multiply-adds in hardware: the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn advance_avx2(
        &self,
        y: &mut [[f64; EXACT_LANES]],
        xi: &[[f64; EXACT_LANES]],
        next: &mut [[f64; EXACT_LANES]],
    ) {
        self.advance_body::<4>(y, xi, next);
    }

    /// [`Self::advance_body`] compiled for AVX-512F (one vector of 8 lanes; the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn advance_avx512(
        &self,
        y: &mut [[f64; EXACT_LANES]],
        xi: &[[f64; EXACT_LANES]],
        next: &mut [[f64; EXACT_LANES]],
    ) {
        self.advance_body::<8>(y, xi, next);
    }

    /// Rows in chunks of C (then 1): C independent accumulators per lane hide the latency
    /// of the additions, while each row still sums in its own fixed order (so C changes
    /// nothing but the speed: 8 for AVX-512's 32 registers, 4 otherwise).
    #[inline(always)]
    fn advance_body<const C: usize>(
        &self,
        y: &mut [[f64; EXACT_LANES]],
        xi: &[[f64; EXACT_LANES]],
        next: &mut [[f64; EXACT_LANES]],
    ) {
        let d = self.dim();
        let mut i = 0;
        while i + C <= d {
            self.rows::<C>(i, y, xi, next);
            i += C;
        }
        while i < d {
            self.rows::<1>(i, y, xi, next);
            i += 1;
        }
        y.copy_from_slice(next);
    }

    /// Rows i0 .. i0 + R of y⁺ = m + E y + F ξ into `next`: for each row i, m_i, then
    /// + E_ij y_j for j = 0, …, d − 1, then + F_ij ξ_j for j = 0, …, i.
    #[inline(always)]
    fn rows<const R: usize>(
        &self,
        i0: usize,
        y: &[[f64; EXACT_LANES]],
        xi: &[[f64; EXACT_LANES]],
        next: &mut [[f64; EXACT_LANES]],
    ) {
        let d = self.dim();
        let mut acc: [[f64; EXACT_LANES]; R] =
            std::array::from_fn(|r| [self.offset[i0 + r]; EXACT_LANES]);
        let e: [&[f64]; R] =
            std::array::from_fn(|r| &self.mean_map[(i0 + r) * d..(i0 + r + 1) * d]);
        for (j, yj) in y.iter().enumerate() {
            for r in 0..R {
                let c = e[r][j];
                for l in 0..EXACT_LANES {
                    acc[r][l] = c.mul_add(yj[l], acc[r][l]);
                }
            }
        }
        // Row i of the packed factor starts at i(i + 1)/2.
        let f: [&[f64]; R] = std::array::from_fn(|r| {
            let i = i0 + r;
            &self.factor[i * (i + 1) / 2..=i * (i + 1) / 2 + i]
        });
        for (j, xj) in xi[..=i0].iter().enumerate() {
            for r in 0..R {
                let c = f[r][j];
                for l in 0..EXACT_LANES {
                    acc[r][l] = c.mul_add(xj[l], acc[r][l]);
                }
            }
        }
        for r in 1..R {
            for j in i0 + 1..=i0 + r {
                let c = f[r][j];
                for l in 0..EXACT_LANES {
                    acc[r][l] = c.mul_add(xi[j][l], acc[r][l]);
                }
            }
        }
        next[i0..i0 + R].copy_from_slice(&acc);
    }

    /// The slow reference of [`ExactStep::advance`] for one state (the same operations on
    /// plain vectors): the new state from `state` and the d normals ξ.
    #[allow(clippy::needless_range_loop)] // the matrix-vector product written out
    pub fn step_one(&self, state: &State, xi: &[f64]) -> State {
        let (n, d) = (self.vehicles, self.dim());
        assert_eq!(xi.len(), d, "2N normals");
        let mut y: Vec<f64> = state.gaps[..n - 1].to_vec();
        y.extend_from_slice(&state.speeds);
        y.push(state.lead);
        let mut out = vec![0.0; d];
        let mut packed = 0;
        for i in 0..d {
            let mut acc = self.offset[i];
            for j in 0..d {
                acc = self.mean_map[i * d + j].mul_add(y[j], acc);
            }
            for j in 0..=i {
                acc = self.factor[packed + j].mul_add(xi[j], acc);
            }
            packed += i + 1;
            out[i] = acc;
        }
        let mut gaps = out[..n - 1].to_vec();
        let mut sum = 0.0;
        for g in &gaps {
            sum += g;
        }
        gaps.push(self.length - sum);
        State::from_parts(gaps, out[n - 1..2 * n - 1].to_vec(), out[2 * n - 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A transition of N = 3 with irregular entries.
    fn step() -> ExactStep {
        let d = 6;
        let e = (0..d * d).map(|k| ((k * 7 + 3) % 11) as f64 / 13.0 - 0.3).collect();
        let m = (0..d).map(|k| 0.1 * k as f64 - 0.2).collect();
        let f: Vec<f64> = (0..d * d).map(|k| ((k * 5 + 1) % 9) as f64 / 7.0).collect();
        ExactStep::new(3, 9.0, e, m, &f)
    }

    #[test]
    fn lanes_equal_the_reference_bit_for_bit_and_keep_the_ring() {
        let s = step();
        let states: Vec<State> = (0..EXACT_LANES)
            .map(|l| {
                let x = l as f64 * 0.37;
                State::from_parts(vec![2.0 + x, 3.0 - x, 4.0], vec![1.0, x, -x], 0.5 * x)
            })
            .collect();
        let xi: Vec<[f64; EXACT_LANES]> =
            (0..6).map(|j| std::array::from_fn(|l| ((j * 8 + l) as f64 * 0.61).sin())).collect();
        let mut y = vec![[0.0; EXACT_LANES]; 6];
        let mut next = y.clone();
        for (l, st) in states.iter().enumerate() {
            s.load(st, &mut y, l);
        }
        // Every chunk size of the portable body gives the bits of the dispatched kernel.
        for chunk in 0..3 {
            let (mut y2, mut next2) = (y.clone(), next.clone());
            match chunk {
                0 => s.advance_body::<1>(&mut y2, &xi, &mut next2),
                1 => s.advance_body::<4>(&mut y2, &xi, &mut next2),
                _ => s.advance_body::<8>(&mut y2, &xi, &mut next2),
            }
            let mut y3 = y.clone();
            s.advance(&mut y3, &xi, &mut next2);
            assert_eq!(y2, y3, "chunk {chunk}");
        }
        s.advance(&mut y, &xi, &mut next);
        let mut got = State::from_parts(vec![0.0; 3], vec![0.0; 3], 0.0);
        for (l, st) in states.iter().enumerate() {
            s.store(&y, l, &mut got);
            let column: Vec<f64> = xi.iter().map(|r| r[l]).collect();
            let want = s.step_one(st, &column);
            assert_eq!(got, want, "lane {l}");
            assert!((got.gaps().iter().sum::<f64>() - 9.0).abs() < 1e-14);
        }
        // By hand, lane 0, row 0: m_0 + Σ_j E_0j y_j + F_00 ξ_0.
        let y0 = [2.0, 3.0, 1.0, 0.0, 0.0, 0.0];
        let e0: f64 = (0..6).map(|j| (((j * 7 + 3) % 11) as f64 / 13.0 - 0.3) * y0[j]).sum();
        let want = -0.2 + e0 + (1.0 / 7.0) * xi[0][0];
        s.store(&y, 0, &mut got);
        assert!((got.gaps()[0] - want).abs() < 1e-14);
    }

    /// The lanes' observables are those of the stored states bit for bit: random states
    /// (with ±0.0, ties for the minimum, and a non-finite lane), under the quadratic and the
    /// log-barrier potential, on every instruction set of this machine.
    #[test]
    fn lane_observables_equal_the_observables_of_the_stored_states() {
        use crate::{Control, Observables};
        let n = 7;
        let s =
            ExactStep::new(n, 50.0, vec![0.0; 4 * n * n], vec![0.0; 2 * n], &vec![0.0; 4 * n * n]);
        let mut xs = vec![0.0; 2 * n * EXACT_LANES];
        crate::ReplicaStream::new(3, 1).fill_step(&mut xs);
        let mut y: Vec<[f64; EXACT_LANES]> = (0..2 * n)
            .map(|k| std::array::from_fn(|l| 50.0 / n as f64 + xs[k * EXACT_LANES + l]))
            .collect();
        y[n][1] = -0.0;
        y[n + 1][1] = 0.0;
        y[0][2] = y[1][2];
        y[3][3] = f64::NAN;
        y[2 * n - 1][4] = f64::INFINITY;
        let closed = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let quadratic = Model::new(n, 50.0, 0.5, 1.0, 1.0, closed).unwrap();
        let barrier = quadratic.with_potential(Potential::log_barrier(0.3, 1.0).unwrap()).unwrap();
        for model in [quadratic, barrier] {
            let mut state = State::from_parts(vec![0.0; n], vec![0.0; n], 0.0);
            let bits = |o: &[f64; 6]| o.map(f64::to_bits);
            for (name, (obs, finite)) in [
                ("dispatched", s.observables(&model, &y)),
                ("portable", s.observables_body(&model, &y)),
            ] {
                for l in 0..EXACT_LANES {
                    s.store(&y, l, &mut state);
                    let want = Observables::of(&model, &state).to_array();
                    assert_eq!(bits(&obs[l]), bits(&want), "{name}, lane {l}");
                    assert_eq!(finite[l], state.is_finite(), "{name}, lane {l}");
                }
            }
        }
    }
}
