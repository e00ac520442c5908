//! The exact transition of the linear model over one record interval Δ ([`Integrator::Exact`],
//! the exact sampler), with the position q_1 of vehicle 1 ([`transition`]; the arrays of
//! [`phcf_core::ExactStep`], [`kernel`], computed once per run). Its moments are those of the
//! continuous-time model at the record times ([`crate::continuous`]).
//!
//! [`Integrator::Exact`]: phcf_core::Integrator::Exact
//!
//! In the full coordinates x = (Δq_1, …, Δq_N, p_1, …, p_N, q_1) ∈ R^{2N+1}, Eq. (ModMicro) with
//! U(x) = (αx)²/2 and a linear control is dx = (A_x x + b_x) dt + Σ dW:
//!
//! ```text
//! dΔq_n = (p_{n+1} − p_n) dt,   dq_1 = p_1 dt,
//! dp_n  = [c0 + c_gap Δq_n − γ p_n + β (p_{n+1} − 2p_n + p_{n−1}) + α² (Δq_n − Δq_{n−1})] dt
//!         + σ dW_n
//! ```
//!
//! (c0, c_gap of `phcf_core::Drift`). Σ Δq_n is invariant, so the state lives on the affine
//! subspace Σ Δq_n = L: with y = R x (all but Δq_N) and x = P y + c (Δq_N = L − Σ_{n<N} y_n,
//! c = L e_{Δq_N}), y follows dy = (A_y y + b_y) dt + R Σ dW with A_y = R A_x P,
//! b_y = R (A_x c + b_x). Q(Δ) of the full coordinates is singular in the direction Σ Δq_n; that
//! of y is not (for σ > 0), so its Cholesky factor exists and nothing is regularised.
//!
//! Computation (dense 2N × 2N, nalgebra): scaling and squaring. On h = Δ/2^s with
//! ‖A_y‖₁ h ≤ 1/2, (E(h), m(h)) from the exponential of [[A_y, b_y], [0, 0]] h and Q(h) by Van
//! Loan's block exponential exp([[−A_y, ΣΣᵀ], [0, A_yᵀ]] h) = [[·, F12], [0, F22]],
//! Q(h) = F22ᵀ F12; then s doublings m(2h) = m(h) + E(h) m(h), Q(2h) = Q(h) + E(h) Q(h) E(h)ᵀ,
//! E(2h) = E(h)², each adding a positive semidefinite term, so stable and unstable modes alike
//! keep their accuracy. Cost once per run: O(s · (2N)³).

use crate::integrator::{Stability, check_dt, from_modes};
use nalgebra::{DMatrix, DVector};
use phcf_core::{ExactStep, Model};

/// The exact transition y(t + Δ) = E y(t) + m + η, η ~ N(0, Q), in the coordinates
/// y = (Δq_1, …, Δq_{N−1}, p_1, …, p_N, q_1).
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Δ, the interval.
    pub interval: f64,
    /// E = e^{A_y Δ}.
    pub mean_map: DMatrix<f64>,
    /// m = ∫₀^Δ e^{A_y s} b_y ds.
    pub offset: DVector<f64>,
    /// Q(Δ) = ∫₀^Δ e^{A_y s} ΣΣᵀ e^{A_yᵀ s} ds.
    pub covariance: DMatrix<f64>,
    /// The lower-triangular F with F Fᵀ = Q(Δ) (a zero column where Q has a zero pivot, σ = 0).
    pub factor: DMatrix<f64>,
}

/// The index of full coordinate f (0..2N+1) in y, or None for Δq_N.
fn reduced(n: usize, f: usize) -> Option<usize> {
    match f {
        f if f < n - 1 => Some(f),
        f if f == n - 1 => None,
        f => Some(f - 1),
    }
}

/// A_x and b_x in the full coordinates (Δq, p, q_1).
pub(crate) fn full_drift(model: &Model) -> (DMatrix<f64>, DVector<f64>) {
    let n = model.vehicles();
    let d = model.drift();
    let mut a = DMatrix::zeros(2 * n + 1, 2 * n + 1);
    let mut b = DVector::zeros(2 * n + 1);
    for k in 0..n {
        let (next, prev) = ((k + 1) % n, (k + n - 1) % n);
        // dΔq_k = p_{k+1} − p_k.
        a[(k, n + next)] += 1.0;
        a[(k, n + k)] -= 1.0;
        // dp_k = c0 + c_gap Δq_k − γ p_k + β (p_{k+1} − 2p_k + p_{k−1}) + α² (Δq_k − Δq_{k−1}).
        let r = n + k;
        b[r] = d.c0;
        a[(r, k)] += d.c_gap + d.alpha2;
        a[(r, prev)] -= d.alpha2;
        a[(r, n + k)] -= d.gamma + 2.0 * d.beta;
        a[(r, n + next)] += d.beta;
        a[(r, n + prev)] += d.beta;
    }
    a[(2 * n, n)] = 1.0; // dq_1 = p_1
    (a, b)
}

/// A_y, b_y and Σ_yΣ_yᵀ of the reduced coordinates.
fn reduced_system(model: &Model) -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>) {
    let n = model.vehicles();
    let (ax, bx) = full_drift(model);
    let (full, dim) = (2 * n + 1, 2 * n);
    let mut p = DMatrix::zeros(full, dim);
    let mut r = DMatrix::zeros(dim, full);
    for f in 0..full {
        if let Some(k) = reduced(n, f) {
            p[(f, k)] = 1.0;
            r[(k, f)] = 1.0;
        }
    }
    for k in 0..n - 1 {
        p[(n - 1, k)] = -1.0;
    }
    let mut c = DVector::zeros(full);
    c[n - 1] = model.length();
    let ay = &r * &ax * &p;
    let by = &r * (&ax * &c + &bx);
    let mut noise = DMatrix::zeros(dim, dim);
    for k in n - 1..2 * n - 1 {
        noise[(k, k)] = model.sigma() * model.sigma();
    }
    (ay, by, noise)
}

/// The exact transition of `model` over Δ = `interval`.
///
/// # Panics
/// If the model is not linear (`Model::is_linear`: the scenario refuses `exact` for it), or
/// Δ is not finite and > 0.
pub fn transition(model: &Model, interval: f64) -> Transition {
    assert!(model.is_linear(), "the exact transition needs the linear model");
    assert!(interval > 0.0 && interval.is_finite(), "Δ = {interval} must be finite and > 0");
    let (a, b, noise) = reduced_system(model);
    let dim = a.nrows();
    let norm = a.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    let (mut h, mut s) = (interval, 0);
    while norm * h > 0.5 {
        h *= 0.5;
        s += 1;
    }
    // (E(h), m(h)) = the blocks of exp([[A, b], [0, 0]] h).
    let mut aug = DMatrix::zeros(dim + 1, dim + 1);
    aug.view_mut((0, 0), (dim, dim)).copy_from(&(&a * h));
    aug.view_mut((0, dim), (dim, 1)).copy_from(&(&b * h));
    let ex = aug.exp();
    let mut e = ex.view((0, 0), (dim, dim)).into_owned();
    let mut m = ex.view((0, dim), (dim, 1)).column(0).into_owned();
    // Q(h) by Van Loan.
    let mut vl = DMatrix::zeros(2 * dim, 2 * dim);
    vl.view_mut((0, 0), (dim, dim)).copy_from(&(-&a * h));
    vl.view_mut((0, dim), (dim, dim)).copy_from(&(&noise * h));
    vl.view_mut((dim, dim), (dim, dim)).copy_from(&(a.transpose() * h));
    let f = vl.exp();
    let f12 = f.view((0, dim), (dim, dim)).into_owned();
    let f22 = f.view((dim, dim), (dim, dim)).into_owned();
    let mut q = symmetric(f22.transpose() * f12);
    for _ in 0..s {
        m = &m + &e * &m;
        q = symmetric(&q + &e * &q * e.transpose());
        e = &e * &e;
    }
    let factor = cholesky(&q);
    Transition { interval, mean_map: e, offset: m, covariance: q, factor }
}

fn symmetric(x: DMatrix<f64>) -> DMatrix<f64> {
    (&x + x.transpose()) * 0.5
}

/// The Cholesky factor of a positive semidefinite Q, lower triangular: column j is zero where
/// the pivot Q_jj − Σ_{k<j} F_jk² is not above 64 ε · max_i Q_ii (only σ = 0 in practice: for
/// σ > 0 the reduced Q(Δ) is positive definite). Row by row, in the order of y.
fn cholesky(q: &DMatrix<f64>) -> DMatrix<f64> {
    let d = q.nrows();
    let scale = (0..d).map(|i| q[(i, i)]).fold(0.0, f64::max);
    let tiny = 64.0 * f64::EPSILON * scale;
    let mut f = DMatrix::zeros(d, d);
    for j in 0..d {
        let pivot = q[(j, j)] - (0..j).map(|k| f[(j, k)] * f[(j, k)]).sum::<f64>();
        if pivot <= tiny {
            continue;
        }
        let root = pivot.sqrt();
        f[(j, j)] = root;
        for i in j + 1..d {
            let dot = (0..j).map(|k| f[(i, k)] * f[(j, k)]).sum::<f64>();
            f[(i, j)] = (q[(i, j)] - dot) / root;
        }
    }
    f
}

impl Transition {
    /// The sampling kernel's arrays (row-major) for `model`.
    pub fn kernel(&self, model: &Model) -> ExactStep {
        let d = self.mean_map.nrows();
        assert_eq!(d, 2 * model.vehicles(), "a transition of this model");
        let row_major = |x: &DMatrix<f64>| x.transpose().as_slice().to_vec();
        ExactStep::new(
            model.vehicles(),
            model.length(),
            row_major(&self.mean_map),
            self.offset.as_slice().to_vec(),
            &row_major(&self.factor),
        )
    }
}

/// The sampling kernel of `model` over Δ = `interval` (see [`transition`]).
pub fn kernel(model: &Model, interval: f64) -> ExactStep {
    transition(model, interval).kernel(model)
}

/// The stability of the exact transition over δt: ρ_j = e^{max_k Re λ_{j,k} δt}, the growth
/// rate max_{j≥1} Re λ_j of continuous time (the exact sampler has no step limit).
pub(crate) fn stability(model: &Model, dt: f64) -> Stability {
    check_dt(dt);
    let eig = crate::continuous::eigenvalues(model);
    let re = |j: usize| eig[j][0].re.max(eig[j][1].re);
    let rates: Vec<f64> = (0..model.vehicles()).map(re).collect();
    let spectral_radius = rates.iter().map(|r| (r * dt).exp()).collect();
    from_modes(model, dt, spectral_radius, &rates)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{continuous, dense, fixtures};
    use phcf_core::Control;

    /// The uncontrolled, the open-loop and the first stable closed-loop model of the fixtures, and
    /// the unstable closed loop of Fig. 3 (γT + 2(αT)² < 2 and the exact condition fails).
    fn models(n: usize) -> Vec<Model> {
        let mut m = fixtures::models(n);
        m.truncate(3);
        m.push(fixtures::fig3(n));
        m
    }

    fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).norm() / a.norm().max(b.norm()).max(1e-300)
    }

    /// e^{Mt} by its Taylor series on t/2^k, ‖M‖ t/2^k ≤ 1/2, and k squarings (independent of
    /// nalgebra's Padé).
    fn taylor_exp(m: &DMatrix<f64>, t: f64) -> DMatrix<f64> {
        let mut k = 0;
        while m.norm() * t / f64::from(1 << k) > 0.5 {
            k += 1;
        }
        let x = m * (t / f64::from(1 << k));
        let id = DMatrix::identity(m.nrows(), m.ncols());
        let (mut sum, mut term) = (id.clone(), id);
        for i in 1..30 {
            term = &term * &x / f64::from(i);
            sum += &term;
        }
        for _ in 0..k {
            sum = &sum * &sum;
        }
        sum
    }

    /// (E, m, Q) by composite Simpson quadrature with K subintervals of the integrals
    /// m = ∫ e^{As} b ds and Q = ∫ e^{As} ΣΣᵀ e^{Aᵀs} ds, e^{As} by powers of a Taylor step.
    fn quadrature(model: &Model, t: f64, k: usize) -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>) {
        let (a, b, noise) = reduced_system(model);
        let d = a.nrows();
        let step = taylor_exp(&a, t / k as f64);
        let (mut es, mut m, mut q) =
            (DMatrix::identity(d, d), DVector::zeros(d), DMatrix::zeros(d, d));
        for i in 0..=k {
            let w = if i == 0 || i == k {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            m += &es * &b * w;
            q += &es * &noise * es.transpose() * w;
            if i < k {
                es = &es * &step;
            }
        }
        let c = t / (3.0 * k as f64);
        (es, m * c, q * c)
    }

    #[test]
    fn the_full_drift_is_the_seeds_b_with_the_position_of_vehicle_1() {
        for m in models(5) {
            let (a, b) = full_drift(&m);
            let n = m.vehicles();
            assert_eq!(a.view((0, 0), (2 * n, 2 * n)).into_owned(), dense::b(&m));
            assert!((0..2 * n).all(|r| a[(r, 2 * n)] == 0.0 && b[r] == if r < n { 0.0 } else { m.drift().c0 }));
            assert_eq!(a[(2 * n, n)], 1.0);
        }
    }

    #[test]
    fn matrices_match_an_independent_quadrature() {
        for n in [3, 4, 7] {
            for m in models(n) {
                for t in [0.1, 0.7, 2.5] {
                    let tr = transition(&m, t);
                    let (e, mm, q) = quadrature(&m, t, 2000);
                    let what = format!("{m:?}, Δ = {t}");
                    assert!(rel(&tr.mean_map, &e) < 1e-11, "E: {what}");
                    let mv = DMatrix::from_column_slice(2 * n, 1, tr.offset.as_slice());
                    let qv = DMatrix::from_column_slice(2 * n, 1, mm.as_slice());
                    assert!(rel(&mv, &qv) < 1e-9, "m: {what} {mv} {qv}");
                    assert!(rel(&tr.covariance, &q) < 1e-9, "Q: {what}");
                    // The factor reproduces Q, and the reduced Q is positive definite.
                    let ff = &tr.factor * tr.factor.transpose();
                    assert!(rel(&ff, &tr.covariance) < 1e-13, "F Fᵀ: {what}");
                    assert!((0..2 * n).all(|i| tr.factor[(i, i)] > 0.0), "{what}");
                }
            }
        }
    }

    #[test]
    fn the_covariance_agrees_with_the_dense_van_loan_of_the_seeds_b() {
        // The (Δq, p) block of Q in full coordinates, x = P y: compare with dense::van_loan of B.
        for m in models(5) {
            let n = m.vehicles();
            let t = 3.0;
            let tr = transition(&m, t);
            let mut p = DMatrix::zeros(2 * n, 2 * n);
            for f in 0..2 * n {
                if let Some(k) = reduced(n, f) {
                    p[(f, k)] = 1.0;
                }
            }
            for k in 0..n - 1 {
                p[(n - 1, k)] = -1.0;
            }
            let full = &p * &tr.covariance * p.transpose();
            let want = dense::van_loan(&dense::b(&m), &dense::noise(&m), t);
            // Compare on the (Δq, p) part only (the q_1 row/column has no dense counterpart).
            assert!(rel(&full, &want) < 1e-9, "{m:?}");
        }
    }

    #[test]
    fn iterated_moments_equal_the_continuous_transient() {
        for n in [4, 9] {
            // Short and long record intervals (7.5: many doublings, the modes far from t = 0).
            for (m, dt) in models(n).into_iter().flat_map(|m| [(m, 0.4), (m, 7.5)]) {
                let tr = transition(&m, dt);
                let p0 = m.uniform_speed() + 0.3;
                let mut mean = DVector::from_fn(2 * n, |i, _| {
                    if i < n - 1 {
                        m.mean_gap()
                    } else if i < 2 * n - 1 {
                        p0
                    } else {
                        0.0
                    }
                });
                let mut cov = DMatrix::zeros(2 * n, 2 * n);
                let times: Vec<f64> = (0..=10).map(|k| k as f64 * dt).collect();
                let ct = continuous::transient(&m, &times, p0);
                for k in 1..=10 {
                    mean = &tr.mean_map * &mean + &tr.offset;
                    cov = &tr.mean_map * &cov * tr.mean_map.transpose() + &tr.covariance;
                    // p̄ = wᵀ y with w = 1/N on the speeds.
                    let w = DVector::from_fn(2 * n, |i, _| {
                        if (n - 1..2 * n - 1).contains(&i) { 1.0 / n as f64 } else { 0.0 }
                    });
                    let pbar = w.dot(&mean);
                    let var = (w.transpose() * &cov * &w)[(0, 0)];
                    let ppp = cov.view((n - 1, n - 1), (n, n)).into_owned();
                    let c =
                        DMatrix::from_fn(n, n, |r, s| f64::from(u8::from(r == s)) - 1.0 / n as f64);
                    let ev = (&c * &ppp * &c).trace() / (n - 1) as f64;
                    // Gap covariance of all N gaps, Δq_N = L − Σ others.
                    let mut g = DMatrix::zeros(n, 2 * n);
                    for i in 0..n - 1 {
                        g[(i, i)] = 1.0;
                        g[(n - 1, i)] = -1.0;
                    }
                    let pqq = &g * &cov * g.transpose();
                    let eg = (&c * &pqq * &c).trace() / (n - 1) as f64;
                    let close =
                        |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12);
                    let what = format!("{m:?} at step {k}");
                    assert!(close(pbar, ct.mean_speed[k]), "E p̄: {what}");
                    assert!(close(var, ct.mean_speed_variance[k]), "Var p̄: {what}");
                    assert!(close(ev, ct.speed_variance[k]), "E V: {what}");
                    assert!(close(eg, ct.gap_variance[k]), "E G: {what}");
                    // The mean gaps stay L/N, and E q_1 = ∫ E p_1.
                    assert!((0..n - 1).all(|i| close(mean[i], m.mean_gap())));
                }
            }
        }
    }

    #[test]
    fn sigma_zero_gives_a_zero_factor_and_the_deterministic_flow() {
        let m = Model::new(5, 35.25, 0.5, 1.0, 0.0, Control::open_loop(0.3, 2.0).unwrap()).unwrap();
        let tr = transition(&m, 1.0);
        assert!(tr.factor.iter().all(|&x| x == 0.0));
        // From p = 2 = x (the uniform flow), q_1 advances by 2.
        let y = DVector::from_fn(10, |i, _| {
            if i < 4 {
                7.05
            } else if i < 9 {
                2.0
            } else {
                0.0
            }
        });
        let next = &tr.mean_map * y + &tr.offset;
        assert!((next[9] - 2.0).abs() < 1e-12 && (next[4] - 2.0).abs() < 1e-12);
    }
}
