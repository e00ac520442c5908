//! The eigenvalues of a mixed ring's linearisation, the structural zero set aside (see the
//! module), the stability verdict, the worst eigenvalue and how its eigenvector spreads over
//! the classes.

use super::Ring;
use nalgebra::{Complex, DMatrix, DVector, Schur};

/// |max Re λ| below this times the scale of B is marginal (neither decay nor growth).
const MARGINAL: f64 = 1e-12;

/// The share of one class in the worst eigenvector's speed components.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassWeight {
    /// The class name.
    pub class: String,
    /// Its number of vehicles.
    pub count: usize,
    /// Σ_{n in the class} |v_{p_n}|² / Σ_n |v_{p_n}|²: the fraction of the mode's speed
    /// oscillation the class carries (the shares add up to 1).
    pub share: f64,
    /// share / (count/N): above 1 the class carries more than its number of vehicles.
    pub per_vehicle: f64,
}

/// The spectrum of a mixed ring's drift B.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// The eigenvalues of B on the hyperplane Σ δΔq = 0 (and Σ δp = 0 without control), in
    /// decreasing order of the real part: 2N − 1 values (2N − 2 without control).
    pub eigenvalues: Vec<Complex<f64>>,
    /// max Re λ.
    pub max_re_lambda: f64,
    /// The eigenvalue of the largest real part (of positive imaginary part where it is one of
    /// a conjugate pair).
    pub worst: Complex<f64>,
    /// Every eigenvalue has Re λ < 0 (beyond rounding): the deviations decay, and with a
    /// control the state converges in law.
    pub stable: bool,
    /// |max Re λ| is within rounding of 0.
    pub marginal: bool,
    /// The worst eigenvector's weight per class.
    pub weights: Vec<ClassWeight>,
}

/// The reduction of a 2N×2N matrix X that preserves the hyperplane(s) of the structural
/// zeros: P X V, with V the lift of (δΔq_1..δΔq_{N−1}, δp) (or of (δΔq_1..δΔq_{N−1},
/// δp_1..δp_{N−1}) when `mean` is set aside too) and P the rows kept.
pub(crate) fn reduce(x: &DMatrix<f64>, n: usize, mean: bool) -> DMatrix<f64> {
    let keep: Vec<usize> =
        (0..2 * n).filter(|&i| i != n - 1 && !(mean && i == 2 * n - 1)).collect();
    let k = keep.len();
    // X V: column j of V is e_{keep[j]} − e_{dropped partner}.
    let mut xv = DMatrix::zeros(2 * n, k);
    for (j, &c) in keep.iter().enumerate() {
        let partner = if c < n {
            Some(n - 1)
        } else if mean {
            Some(2 * n - 1)
        } else {
            None
        };
        for r in 0..2 * n {
            xv[(r, j)] = x[(r, c)] - partner.map_or(0.0, |p| x[(r, p)]);
        }
    }
    DMatrix::from_fn(k, k, |r, c| xv[(keep[r], c)])
}

/// The lift V y of a reduced vector (see [`reduce`]).
fn lift(y: &DVector<Complex<f64>>, n: usize, mean: bool) -> DVector<Complex<f64>> {
    let keep: Vec<usize> =
        (0..2 * n).filter(|&i| i != n - 1 && !(mean && i == 2 * n - 1)).collect();
    let mut z = DVector::from_element(2 * n, Complex::new(0.0, 0.0));
    for (j, &i) in keep.iter().enumerate() {
        z[i] = y[j];
        if i < n {
            z[n - 1] -= y[j];
        } else if mean {
            z[2 * n - 1] -= y[j];
        }
    }
    z
}

/// The eigenvalues of a real square matrix: its Hessenberg form by nalgebra, then the Francis
/// iteration with exceptional shifts of `hqr.rs` (nalgebra's own real Schur form stalls on
/// the evenly spread rings, see there); nalgebra's, bounded, should that fail.
pub(crate) fn eigenvalues(m: DMatrix<f64>) -> Vec<Complex<f64>> {
    let hessenberg = m.clone().hessenberg().h();
    let mut l = super::hqr::eigenvalues(&hessenberg).unwrap_or_else(|| {
        let schur = Schur::try_new(m, f64::EPSILON, 100_000);
        let schur = schur.expect("no eigenvalue iteration converged on the linearisation");
        schur.complex_eigenvalues().iter().copied().collect()
    });
    l.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    l
}

/// An eigenvector of `m` for the eigenvalue `lambda`, by inverse iteration.
fn eigenvector(m: &DMatrix<f64>, lambda: Complex<f64>) -> DVector<Complex<f64>> {
    let k = m.nrows();
    let scale = m.amax().max(1.0);
    let shift = lambda + Complex::new(1e-10 * scale, 1e-10 * scale);
    let a = DMatrix::from_fn(k, k, |r, c| {
        Complex::new(m[(r, c)], 0.0) - if r == c { shift } else { Complex::new(0.0, 0.0) }
    });
    let lu = a.lu();
    let mut v = DVector::from_fn(k, |i, _| Complex::new(1.0 + (i as f64 * 0.37).sin(), 0.0));
    for _ in 0..3 {
        if let Some(w) = lu.solve(&v) {
            let norm = w.norm();
            v = w / Complex::new(norm, 0.0);
        }
    }
    v
}

impl Ring {
    /// The spectrum of B: eigenvalues, verdict, worst eigenvalue and its class weights.
    pub fn spectrum(&self) -> Spectrum {
        let n = self.n;
        let mean = !self.controlled();
        let b = reduce(&self.drift(), n, mean);
        let scale = b.amax().max(1.0);
        let eigenvalues = eigenvalues(b.clone());
        let worst = eigenvalues[0];
        let max_re_lambda = worst.re;
        let marginal = max_re_lambda.abs() <= MARGINAL * scale;
        let v = lift(&eigenvector(&b, worst), n, mean);
        let speed: Vec<f64> = (0..n).map(|i| v[n + i].norm_sqr()).collect();
        let total: f64 = speed.iter().sum();
        let weights = self
            .names
            .iter()
            .enumerate()
            .map(|(c, name)| {
                let members: Vec<usize> = (0..n).filter(|&i| self.classes[i] == c).collect();
                let share = members.iter().map(|&i| speed[i]).sum::<f64>() / total;
                let count = members.len();
                let per_vehicle = if count > 0 { share * n as f64 / count as f64 } else { 0.0 };
                ClassWeight { class: name.clone(), count, share, per_vehicle }
            })
            .collect();
        Spectrum {
            eigenvalues,
            max_re_lambda,
            worst,
            stable: max_re_lambda < 0.0 && !marginal,
            marginal,
            weights,
        }
    }

    /// The spectral radius of the paper's scheme at δt on the hyperplane (of the structural zero, see [`crate::mixed`]):
    /// below 1 iff the scheme's deviations decay.
    pub fn scheme_radius(&self, dt: f64) -> f64 {
        let (m, _) = self.euler_maruyama(dt);
        let m = reduce(&m, self.n, !self.controlled());
        eigenvalues(m).iter().map(|l| l.norm()).fold(0.0, f64::max)
    }
}
