//! Slow, simple, obviously correct dense references in the coordinates z = (Δq, p) ∈ R^{2N} of
//! the seed, for the tests of the per-mode computations.

use crate::modes::ModeMatrix;
use nalgebra::{Complex, DMatrix, DVector, Schur};
use phcf_core::Model;

/// The seed's A: (Ap)_n = p_{n+1} − p_n, cyclic.
pub(crate) fn a(n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |r, c| {
        if r == c {
            -1.0
        } else if c == (r + 1) % n {
            1.0
        } else {
            0.0
        }
    })
}

fn blocks(
    qq: &DMatrix<f64>,
    qp: &DMatrix<f64>,
    pq: &DMatrix<f64>,
    pp: &DMatrix<f64>,
) -> DMatrix<f64> {
    let n = qq.nrows();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(qq);
    m.view_mut((0, n), (n, n)).copy_from(qp);
    m.view_mut((n, 0), (n, n)).copy_from(pq);
    m.view_mut((n, n), (n, n)).copy_from(pp);
    m
}

/// The p-rows of B: B_pq = c_gap I − α²Aᵀ, B_pp = −βAᵀA − γI.
fn speed_rows(model: &Model) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.vehicles();
    let d = model.drift();
    let a = a(n);
    let id = DMatrix::<f64>::identity(n, n);
    let pq = &id * d.c_gap - a.transpose() * d.alpha2;
    let pp = -(a.transpose() * &a) * d.beta - &id * d.gamma;
    (pq, pp)
}

/// The seed's B (sections 3.1–3.3): [[0, A], [c_gap I − α²Aᵀ, −βAᵀA − γI]].
pub(crate) fn b(model: &Model) -> DMatrix<f64> {
    let n = model.vehicles();
    let (pq, pp) = speed_rows(model);
    blocks(&DMatrix::zeros(n, n), &a(n), &pq, &pp)
}

/// ΣΣᵀ = diag(0, σ² I).
pub(crate) fn noise(model: &Model) -> DMatrix<f64> {
    let n = model.vehicles();
    let mut q = DMatrix::zeros(2 * n, 2 * n);
    for i in n..2 * n {
        q[(i, i)] = model.sigma() * model.sigma();
    }
    q
}

/// Euler–Maruyama as a dense affine map z⁺ = M z + c + G ξ, written out from
/// p⁺ = p + δt(c0 + B_pq Δq + B_pp p) + σ√δt ξ and Δq⁺ = Δq + δt A p⁺; returns (M, G Gᵀ).
pub(crate) fn euler_maruyama(model: &Model, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.vehicles();
    let (pq, pp) = speed_rows(model);
    let a = a(n);
    let id = DMatrix::<f64>::identity(n, n);
    // p⁺ = (dt B_pq) Δq + (I + dt B_pp) p;  Δq⁺ = Δq + dt A p⁺.
    let p_from_q = &pq * dt;
    let p_from_p = &id + &pp * dt;
    let m = blocks(&(&id + &a * &p_from_q * dt), &(&a * &p_from_p * dt), &p_from_q, &p_from_p);
    let mut g = DMatrix::zeros(2 * n, n);
    g.view_mut((0, 0), (n, n)).copy_from(&(&a * dt));
    g.view_mut((n, 0), (n, n)).copy_from(&id);
    let q = &g * g.transpose() * (model.sigma() * model.sigma() * dt);
    (m, q)
}

/// The mean of Euler–Maruyama after `steps` steps from all gaps L/N and all speeds p0.
pub(crate) fn euler_maruyama_mean(model: &Model, dt: f64, steps: usize, p0: f64) -> DVector<f64> {
    let n = model.vehicles();
    let (m, _) = euler_maruyama(model, dt);
    let c0 = model.drift().c0;
    let mut z = DVector::from_fn(2 * n, |i, _| if i < n { model.mean_gap() } else { p0 });
    // The constant enters p⁺ as δt c0 and Δq⁺ as δt A (δt c0 1) = 0.
    let c = DVector::from_fn(2 * n, |i, _| if i < n { 0.0 } else { dt * c0 });
    for _ in 0..steps {
        z = &m * z + &c;
    }
    z
}

/// K = diag(I, I − 11ᵀ/N): removes the mean-speed component of the noise (the seed's σM of
/// section 3.1, which drives the deviation process x = (Δq, Mp)).
pub(crate) fn deviation_projector(n: usize) -> DMatrix<f64> {
    let mut k = DMatrix::identity(2 * n, 2 * n);
    for r in n..2 * n {
        for c in n..2 * n {
            k[(r, c)] -= 1.0 / n as f64;
        }
    }
    k
}

/// The eigenvalues of a real matrix by nalgebra's real Schur form. Its Francis iteration has no
/// exceptional shifts and can stall on structured matrices (dimforge/nalgebra issues #611, #764,
/// #1528; here B of N = 2 without control), so the iterations are bounded and, on a stall, the
/// Schur form of H X H is used instead: H = I − 2vvᵀ/|v|² is an orthogonal reflection (H⁻¹ = H,
/// the same eigenvalues, condition number 1) with a fixed irregular v that destroys the zeros.
pub(crate) fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let schur = Schur::try_new(m.clone(), f64::EPSILON, 10_000).or_else(|| {
        let n = m.nrows();
        let v = DVector::from_fn(n, |i, _| 1.0 + (i as f64 * 0.754_877_666).fract());
        let h = DMatrix::identity(n, n) - &v * v.transpose() * (2.0 / v.norm_squared());
        Schur::try_new(&h * m * &h, f64::EPSILON, 10_000)
    });
    schur.expect("Schur did not converge").complex_eigenvalues().iter().copied().collect()
}

/// The unitary DFT of one block, F[j, n] = N^{-1/2} ω^{-jn}.
fn dft(n: usize) -> DMatrix<Complex<f64>> {
    DMatrix::from_fn(n, n, |j, k| {
        let theta = -2.0 * std::f64::consts::PI * ((j * k) % n) as f64 / n as f64;
        Complex::new(theta.cos(), theta.sin()) / (n as f64).sqrt()
    })
}

/// The 2×2 mode blocks of F X F* for a block-circulant X (F = diag(F_N, F_N)), after checking
/// that F X F* is block diagonal.
pub(crate) fn to_modes(x: &DMatrix<f64>) -> Vec<ModeMatrix> {
    let n = x.nrows() / 2;
    let f1 = dft(n);
    let mut f = DMatrix::zeros(2 * n, 2 * n);
    f.view_mut((0, 0), (n, n)).copy_from(&f1);
    f.view_mut((n, n), (n, n)).copy_from(&f1);
    let y = &f * x.map(|v| Complex::new(v, 0.0)) * f.adjoint();
    let scale = y.norm().max(1e-300);
    for r in 0..2 * n {
        for c in 0..2 * n {
            if r % n != c % n {
                assert!(y[(r, c)].norm() <= 1e-12 * scale, "not block circulant at ({r}, {c})");
            }
        }
    }
    (0..n)
        .map(|j| ModeMatrix::new(y[(j, j)], y[(j, n + j)], y[(n + j, j)], y[(n + j, n + j)]))
        .collect()
}

/// The deviation observables of a dense covariance of (Δq, p).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Observed {
    /// E[V] = tr(C P_pp C)/(N − 1).
    pub(crate) speed_variance: f64,
    /// E[G] = tr(C P_qq C)/(N − 1).
    pub(crate) gap_variance: f64,
    /// Var(p_1) = P_pp[0, 0].
    pub(crate) vehicle_speed_variance: f64,
    /// Var(p_1 − p̄) = (C P_pp C)[0, 0].
    pub(crate) relative_speed_variance: f64,
    /// Var(Δq_1) = (C P_qq C)[0, 0] (= P_qq[0, 0] since Σ Δq_n = L is deterministic; the
    /// projection drops the rounding noise of the neutral gap-sum direction).
    pub(crate) vehicle_gap_variance: f64,
}

pub(crate) fn observe(p: &DMatrix<f64>) -> Observed {
    let n = p.nrows() / 2;
    let c = DMatrix::from_fn(n, n, |r, k| f64::from(u8::from(r == k)) - 1.0 / n as f64);
    let pqq = p.view((0, 0), (n, n)).into_owned();
    let ppp = p.view((n, n), (n, n)).into_owned();
    let cpc = &c * &ppp * &c;
    let cqc = &c * &pqq * &c;
    Observed {
        speed_variance: cpc.trace() / (n - 1) as f64,
        gap_variance: cqc.trace() / (n - 1) as f64,
        vehicle_speed_variance: ppp[(0, 0)],
        relative_speed_variance: cpc[(0, 0)],
        vehicle_gap_variance: cqc[(0, 0)],
    }
}

/// The limit of P_{k+1} = M P_k Mᵀ + Q from P_0 = 0, by doubling
/// (P_{2k} = P_k + M^k P_k M^{kᵀ}), iterated until it stops changing.
pub(crate) fn discrete_stationary(m: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let (mut mk, mut p) = (m.clone(), q.clone());
    for _ in 0..64 {
        let next = &p + &mk * &p * mk.transpose();
        let change = (&next - &p).norm();
        p = next;
        mk = &mk * &mk;
        if change <= 1e-15 * p.norm() {
            return p;
        }
    }
    panic!("the dense discrete Lyapunov iteration did not converge");
}

/// The stationary covariance of the deviation process x = (Δq − L/N, Mp) of section 3.1 for a
/// stable B: the dense Lyapunov equation B P + P Bᵀ + K ΣΣᵀ K = 0 restricted to the invariant
/// subspace {Σ Δq_n = 0, Σ p_n = 0} (which removes the structural zero mode and the mean speed),
/// solved with the Kronecker product in the coordinates (Δq_1..Δq_{N−1}, p_1..p_{N−1}).
pub(crate) fn continuous_deviation_stationary(model: &Model) -> DMatrix<f64> {
    let n = model.vehicles();
    let r = 2 * (n - 1);
    // E embeds y ∈ R^{2N−2} (Δq_N = −Σ others, p_N = −Σ others); S keeps the first N−1 of each.
    let mut e = DMatrix::zeros(2 * n, r);
    let mut s = DMatrix::zeros(r, 2 * n);
    for block in 0..2 {
        for i in 0..n - 1 {
            e[(block * n + i, block * (n - 1) + i)] = 1.0;
            e[(block * n + n - 1, block * (n - 1) + i)] = -1.0;
            s[(block * (n - 1) + i, block * n + i)] = 1.0;
        }
    }
    let k = deviation_projector(n);
    let bt = &s * b(model) * &e;
    let qt = &s * &k * noise(model) * k.transpose() * s.transpose();
    // vec(B P + P Bᵀ) = (I ⊗ B + B ⊗ I) vec P.
    let id = DMatrix::<f64>::identity(r, r);
    let op = id.kronecker(&bt) + bt.kronecker(&id);
    let rhs = -DVector::from_column_slice(qt.as_slice());
    let vec = op.lu().solve(&rhs).expect("a stable B gives a regular Lyapunov operator");
    let pt = DMatrix::from_column_slice(r, r, vec.as_slice());
    &e * pt * e.transpose()
}

/// P(t) = ∫_0^t e^{Bs} Q e^{Bᵀs} ds by Van Loan's block exponential: exp([[−B, Q], [0, Bᵀ]] t) =
/// [[·, F12], [0, F22]] and P(t) = F22ᵀ F12.
pub(crate) fn van_loan(b: &DMatrix<f64>, q: &DMatrix<f64>, t: f64) -> DMatrix<f64> {
    let n = b.nrows();
    let mut c = DMatrix::zeros(2 * n, 2 * n);
    c.view_mut((0, 0), (n, n)).copy_from(&(-b * t));
    c.view_mut((0, n), (n, n)).copy_from(&(q * t));
    c.view_mut((n, n), (n, n)).copy_from(&(b.transpose() * t));
    let f = c.exp();
    let f12 = f.view((0, n), (n, n)).into_owned();
    let f22 = f.view((n, n), (n, n)).into_owned();
    f22.transpose() * f12
}
