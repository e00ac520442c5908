//! Stop-and-go waves: the phase speed of each linear Fourier mode in the road frame.
//!
//! Sign convention. With the DFT of this crate, x̂_j = N^{-1/2} Σ_n x_n ω^{-jn}, ω = e^{2πi/N},
//! a solution of mode j with eigenvalue λ is p_n(t) − p̄ ∝ Re[e^{λt} ω^{jn}]: its phase
//! Im λ·t + k_j n, k_j = 2πj/N, is constant along dn/dt = −Im λ/k_j (vehicles per unit time;
//! vehicle n + 1 drives ahead of vehicle n). Vehicle n is at q_n ≈ q_1 + (n − 1)h* + p*t in the
//! road frame, so the wave's crests move at
//!
//! ```text
//! c_j = p* − h* · Im λ_j / k_j,
//! ```
//!
//! taking for j ≤ N/2 the least-damped root λ_j of the factor j of the characteristic equation
//! (the mode N − j has the conjugate roots and the wave number −k_j, so the same c_j). For the
//! waves of the closed loop this root has Im λ_j > 0 (the branch with Im λ_j > 0 of
//! docs/DESIGN.md, "Stop-and-go waves"):
//! to first order in k_j, λ² + λ(βμ_j + γ) + α²μ_j + (γ/T)(1 − ω^j) = 0 with 1 − ω^j ≈ −ik_j
//! has the slow root λ ≈ i k_j/T, so Im λ_j > 0 and c_j → p* − h*/T = V(h*) − h*V'(h*) as
//! k_j → 0: the long-wave limit, −ℓ/T for the linear closed loop (−5 for the seed's Fig. 3).
//!
//! Where the two roots of mode j have the same real part (a conjugate pair λ, λ̄: the factor j
//! is real for the open loop, without control, and at j = N/2), mode j is a pair of equally
//! damped waves running both ways at p* ∓ h* Im λ/k_j; their mean phase speed, the one a
//! phase-winding estimate of the mode sees, is c_j = p* − h*(Im λ_{j,0} + Im λ_{j,1})/(2k_j) = p*.

use crate::continuous::eigenvalues;
use nalgebra::Complex;
use phcf_core::{Control, Model};

/// The travelling wave of one linear mode j (1 ≤ j ≤ N/2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeWave {
    /// The mode j (1 ≤ j ≤ ⌊N/2⌋).
    pub mode: usize,
    /// k_j = 2πj/N, the wave number per vehicle.
    pub wave_number: f64,
    /// λ_j, the least-damped root of the factor j (of a pair of equal damping, the one with
    /// Im λ ≥ 0).
    pub lambda: Complex<f64>,
    /// c_j = p* − h* Im λ_j / k_j, the phase speed in the road frame (for a pair of equal
    /// damping, with the mean Im λ of the pair: p* for a conjugate pair).
    pub speed: f64,
}

/// The wave of every mode j = 1, …, ⌊N/2⌋ of a linear model (see the module's convention),
/// with p* = [`Model::uniform_speed`] and h* = L/N.
pub fn per_mode(model: &Model) -> Vec<ModeWave> {
    let n = model.vehicles();
    let eig = eigenvalues(model);
    let (p, h) = (model.uniform_speed(), model.mean_gap());
    // Mode by mode, on the current pool's threads for long rings (the same bits).
    crate::parallel::map_modes(n / 2, |i| {
        let j = i + 1;
        let [l0, l1] = eig[j];
        let wave_number = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
        let scale = l0.norm().max(l1.norm()).max(f64::MIN_POSITIVE);
        if (l0.re - l1.re).abs() <= 1e-9 * scale {
            // Equal damping: a pair of waves running both ways (mean Im λ of the pair).
            let lambda = if l0.im >= l1.im { l0 } else { l1 };
            let speed = p - h * 0.5 * (l0.im + l1.im) / wave_number;
            return ModeWave { mode: j, wave_number, lambda, speed };
        }
        let lambda = if l1.re > l0.re { l1 } else { l0 };
        ModeWave { mode: j, wave_number, lambda, speed: p - h * lambda.im / wave_number }
    })
}

/// The wave of the least-damped (or most unstable) mode: the j ≤ N/2 of the largest Re λ_j
/// (the smallest such j), the mode a noisy or a growing run is dominated by.
pub fn dominant(model: &Model) -> ModeWave {
    per_mode(model)
        .into_iter()
        .fold(None, |best: Option<ModeWave>, w| match best {
            Some(b) if b.lambda.re >= w.lambda.re => Some(b),
            _ => Some(w),
        })
        .expect("N >= 2 has the mode j = 1")
}

/// The long-wave limit of c_j as k_j → 0: V(h*) − h*V'(h*) for a closed loop (−ℓ/T for the
/// linear one), x for the open loop (V' = 0: the slow root is real, λ ≈ −α²k²/γ); `None`
/// without control, where the long waves are a pair moving at p* ± h*α.
pub fn long_wave_speed(model: &Model) -> Option<f64> {
    let (p, h) = (model.uniform_speed(), model.mean_gap());
    match model.control() {
        Control::None => None,
        Control::OpenLoop { speed, .. } => Some(speed),
        Control::ClosedLoop { time_gap, .. } => Some(p - h / time_gap),
        Control::Feedback { function, .. } => function.derivative(h).ok().map(|v| p - h * v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuous::stability;
    use crate::fixtures::fig3;
    use crate::linearisation::Linearisation;
    use phcf_core::SpeedFunction;

    #[test]
    fn figure_3_waves_run_backwards_towards_minus_l_over_t() {
        let m = fig3(20);
        let w = dominant(&m);
        assert_eq!(w.mode, 1);
        assert_eq!(w.mode, stability(&m).worst_mode, "the unstable mode");
        assert!(w.lambda.re > 0.0 && w.lambda.im > 0.0, "the branch with Im λ > 0: {w:?}");
        // c_1 = p* − h*·Im λ_1/k_1 computed here from the seed's factor of mode 1 by the
        // quadratic formula, written out with the parameters of Fig. 3 (α = 0.5, β = γ = T = 1,
        // ℓ = 5, h* = 7.05, p* = (h* − ℓ)/T = 2.05), independently of `characteristic` and
        // `quadratic_roots`: λ² + (βμ + γ)λ + α²μ + (γ/T)(1 − ω) = 0, ω = e^{ik}, k = 2π/N,
        // μ = |1 − ω|² = 2 − 2cos k; the root of larger real part is the unstable one.
        let k = 2.0 * std::f64::consts::PI / 20.0;
        let mu = 2.0 - 2.0 * k.cos();
        let a = Complex::new(mu + 1.0, 0.0);
        let b = 0.25 * mu + (1.0 - Complex::from_polar(1.0, k));
        let s = (a * a - 4.0 * b).sqrt();
        let lambda = [(-a + s) / 2.0, (-a - s) / 2.0];
        let lambda = if lambda[0].re >= lambda[1].re { lambda[0] } else { lambda[1] };
        // The root is an eigenvalue of the dense 2N × 2N matrix B (an independent solver).
        let dense = crate::dense::eigenvalues(&crate::dense::b(&m));
        let nearest = dense.iter().map(|l| (l - lambda).norm()).fold(f64::INFINITY, f64::min);
        assert!(nearest < 1e-9, "λ_1 = {lambda} is {nearest:e} from every eigenvalue of B");
        let c1 = 2.05 - 7.05 * lambda.im / k;
        assert!((w.speed - c1).abs() <= 1e-10 * c1.abs(), "c_1 = {} vs {c1}", w.speed);
        // docs/DESIGN.md: "on N = 20 mode 1 moves at about −4.2" (c_1 = −4.2185).
        assert!((c1 - (-4.2)).abs() < 0.05, "c_1 = {c1}");
        assert!((long_wave_speed(&m).unwrap() - (-5.0)).abs() < 1e-14, "−ℓ/T");
        // c_1 → −ℓ/T as N grows at fixed h* (k_1 = 2π/N → 0), with an O(k²) error. (On longer
        // rings the most unstable mode is no longer j = 1: k ≈ 0.236, c ≈ −4.49 for N = 80.)
        let mut prev = f64::INFINITY;
        for n in [20, 40, 80, 160, 320] {
            let err = (per_mode(&fig3(n))[0].speed + 5.0).abs();
            assert!(err < prev, "N = {n}: |c_1 + 5| = {err}");
            prev = err;
        }
        assert!(prev < 5e-3, "{prev}");
    }

    #[test]
    fn every_closed_loop_wave_has_im_lambda_positive_and_solves_its_factor() {
        for m in [fig3(20), fig3(7)] {
            for w in per_mode(&m) {
                // (At j = N/2 the factor is real, here with two real roots: a standing wave.)
                assert!(w.lambda.im > 0.0 || 2 * w.mode == m.vehicles(), "{w:?}");
                let eig = eigenvalues(&m)[w.mode];
                assert!(eig.contains(&w.lambda));
                assert!(w.lambda.re >= eig[0].re.min(eig[1].re));
                // The conjugate mode N − j: conjugate roots and wave number −k_j, same c_j.
                let other = eigenvalues(&m)[m.vehicles() - w.mode];
                let conj = other.iter().map(|l| l.conj()).any(|l| (l - w.lambda).norm() < 1e-12);
                assert!(conj, "{other:?} vs {w:?}");
            }
        }
    }

    #[test]
    fn a_nonlinear_wave_is_that_of_its_linearisation() {
        let v = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let m = Model::new(20, 40.0, 0.0, 0.0, 0.1, Control::feedback(1.0, v).unwrap()).unwrap();
        let lin = Linearisation::of(&m).unwrap();
        // h* = 2: V = tanh 2, V' = 1 (the inflection point).
        let want = 2.0f64.tanh() - 2.0;
        assert!((long_wave_speed(&m).unwrap() - want).abs() < 1e-14);
        assert!((long_wave_speed(lin.model()).unwrap() - want).abs() < 1e-12);
    }

    #[test]
    fn equally_damped_pairs_run_both_ways_with_mean_speed_p_star() {
        let open = Control::open_loop(0.1, 2.05).unwrap();
        let models = [
            Model::new(20, 141.0, 0.5, 1.0, 1.0, open).unwrap(),
            Model::new(20, 141.0, 0.5, 0.0, 1.0, Control::None).unwrap(),
        ];
        for m in models {
            for w in per_mode(&m) {
                assert!((w.speed - m.uniform_speed()).abs() < 1e-12, "{m:?}: {w:?}");
                assert!(w.lambda.im >= 0.0);
            }
        }
    }
}
