//! The general model class of Eq. (ModMicro): the interaction potential U of the gaps and the
//! optimal-velocity function V of a gap-dependent control u_n = V(Δq_n) (DESIGN.md, "The
//! general model class"). Plain functions of one gap, with their first derivatives, for the
//! theory (the linearisation at the uniform flow) and for the reference kernel.

use crate::error::{ErrorKind, ParamError, check};

/// The interaction potential U of Eq. (ModMicro), beside the quadratic part (αx)²/2 that every
/// model has (α is a parameter of [`crate::Model`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Potential {
    /// U(x) = (αx)²/2: the paper's potential, the linear model.
    Quadratic,
    /// U(x) = (αx)²/2 − κ ln(x − d) for x > d: convex, U'(x) → −∞ as x → d, so that vehicles
    /// do not reach the contact distance d in continuous time.
    LogBarrier {
        /// κ, the strength of the barrier (> 0).
        barrier: f64,
        /// d, the contact distance (0 ≤ d < L/N).
        contact: f64,
    },
}

impl Potential {
    /// The log barrier, validated: κ > 0, d ≥ 0 (d < L/N is checked by
    /// [`crate::Model::with_potential`], which knows L/N).
    pub fn log_barrier(barrier: f64, contact: f64) -> Result<Self, ParamError> {
        let barrier = check("model.barrier (κ)", barrier, "> 0", |k| k > 0.0)?;
        let contact = check("model.contact (d)", contact, ">= 0 and < L/N", |d| d >= 0.0)?;
        Ok(Potential::LogBarrier { barrier, contact })
    }

    /// The scenario name: `quadratic` or `log-barrier`.
    pub fn name(&self) -> &'static str {
        match self {
            Potential::Quadratic => "quadratic",
            Potential::LogBarrier { .. } => "log-barrier",
        }
    }

    /// U(x) with α² = `alpha2`; −∞ side: +∞ at or below the contact distance.
    pub fn value(&self, alpha2: f64, x: f64) -> f64 {
        let quadratic = 0.5 * alpha2 * x * x;
        match *self {
            Potential::Quadratic => quadratic,
            Potential::LogBarrier { barrier, contact } if x > contact => {
                quadratic - barrier * (x - contact).ln()
            }
            Potential::LogBarrier { .. } => f64::INFINITY,
        }
    }

    /// U'(x) = α²x (− κ/(x − d) for the barrier).
    pub fn derivative(&self, alpha2: f64, x: f64) -> f64 {
        match *self {
            Potential::Quadratic => alpha2 * x,
            Potential::LogBarrier { barrier, contact } => alpha2 * x - barrier / (x - contact),
        }
    }

    /// U''(x) = α² (+ κ/(x − d)² for the barrier).
    pub fn second_derivative(&self, alpha2: f64, x: f64) -> f64 {
        match *self {
            Potential::Quadratic => alpha2,
            Potential::LogBarrier { barrier, contact } => {
                alpha2 + barrier / ((x - contact) * (x - contact))
            }
        }
    }
}

/// A nonlinear optimal-velocity function V of the closed loop u_n = V(Δq_n). The paper's
/// linear V(h) = (h − ℓ)/T is [`crate::Control::ClosedLoop`] itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedFunction {
    /// V(h) = (v_max/2) [tanh((h − h_c)/w) + tanh(h_c/w)] (Bando et al., Phys. Rev. E 51
    /// (1995) 1035: w = 1, h_c = 2, v_max = 2 is their tanh(h − 2) + tanh(2)).
    Bando {
        /// v_max, the speed as h → ∞ is v_max (1 + tanh(h_c/w))/2 (> 0).
        max_speed: f64,
        /// h_c, the gap of the inflection point (finite).
        critical_gap: f64,
        /// w, the width of the transition (> 0).
        width: f64,
    },
    /// V(h) = min(v_max, max(0, (h − ℓ)/T)): the linear law clipped to [0, v_max].
    Saturated {
        /// T, the time gap (> 0).
        time_gap: f64,
        /// ℓ, the vehicle length (≥ 0).
        vehicle_length: f64,
        /// v_max, the largest speed (> 0).
        max_speed: f64,
    },
    /// V(h) = V1 + V2 tanh(C1 (h − l_c) − C2), in the published form of Helbing & Tilch (Phys.
    /// Rev. E 58 (1998) 133: V1 = 6.75 m/s, V2 = 7.91 m/s, C1 = 0.13 m⁻¹, C2 = 1.57,
    /// l_c = 5 m, their fit of Bando et al.'s data). V is used as published, negative values
    /// included: V < 0 below h₀ = l_c + (C2 − artanh(V1/V2))/C1 when V1 < V2 (7.32 m with the
    /// published values), where a driver would rather stop. phcf does not clip it at 0, so that
    /// V stays smooth (the linearisation holds at every gap); a run that reaches such gaps has
    /// left the model's range of validity.
    Tanh {
        /// V1, the speed at the inflection point h = l_c + C2/C1 (finite).
        v1: f64,
        /// V2, half the range of V (> 0): V → V1 ± V2 as h → ±∞.
        v2: f64,
        /// C1, the steepness (> 0), per unit of gap.
        c1: f64,
        /// C2, the shift of the inflection point (finite).
        c2: f64,
        /// l_c, the vehicle length of the fit (≥ 0).
        l_c: f64,
    },
    /// V(h) = 0 for h ≤ h_st, (v_max/2)(1 − cos(π (h − h_st)/(h_go − h_st))) for
    /// h_st < h < h_go, v_max for h ≥ h_go (Orosz, Wilson, Szalai & Stépán, Phys. Rev. E 80
    /// (2009) 046205; Orosz, Wilson & Stépán, Phil. Trans. R. Soc. A 368 (2010) 4455:
    /// v_max = 30 m/s, h_st = 5 m, h_go = 35 m). V is C¹: V' = 0 at h_st and h_go from both
    /// sides, so it has no kink.
    Cosine {
        /// v_max, the speed for h ≥ h_go (> 0).
        max_speed: f64,
        /// h_st, the gap at and below which V = 0 (≥ 0).
        h_st: f64,
        /// h_go, the gap at and above which V = v_max (> h_st).
        h_go: f64,
    },
}

/// Where a speed function has no derivative (the kinks of [`SpeedFunction::Saturated`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kink {
    /// The gap h at which V is not differentiable.
    pub gap: f64,
}

impl SpeedFunction {
    /// Bando's function, validated: v_max > 0, h_c finite, w > 0.
    pub fn bando(max_speed: f64, critical_gap: f64, width: f64) -> Result<Self, ParamError> {
        let max_speed = check("control.max_speed (v_max)", max_speed, "> 0", |v| v > 0.0)?;
        let critical_gap =
            check("control.critical_gap (h_c)", critical_gap, "a real number", |_| true)?;
        let width = check("control.width (w)", width, "> 0", |w| w > 0.0)?;
        Ok(SpeedFunction::Bando { max_speed, critical_gap, width })
    }

    /// The saturated linear function, validated: T > 0, ℓ ≥ 0, v_max > 0.
    pub fn saturated(
        time_gap: f64,
        vehicle_length: f64,
        max_speed: f64,
    ) -> Result<Self, ParamError> {
        let time_gap = check("control.time_gap (T)", time_gap, "> 0", |t| t > 0.0)?;
        let vehicle_length =
            check("control.vehicle_length (ℓ)", vehicle_length, ">= 0", |l| l >= 0.0)?;
        let max_speed = check("control.max_speed (v_max)", max_speed, "> 0", |v| v > 0.0)?;
        Ok(SpeedFunction::Saturated { time_gap, vehicle_length, max_speed })
    }

    /// Helbing & Tilch's function, validated: V1 and C2 finite, V2 > 0, C1 > 0, l_c ≥ 0.
    pub fn tanh(v1: f64, v2: f64, c1: f64, c2: f64, l_c: f64) -> Result<Self, ParamError> {
        let v1 = check("control.v1 (V1)", v1, "a real number", |_| true)?;
        let v2 = check("control.v2 (V2)", v2, "> 0", |v| v > 0.0)?;
        let c1 = check("control.c1 (C1)", c1, "> 0", |c| c > 0.0)?;
        let c2 = check("control.c2 (C2)", c2, "a real number", |_| true)?;
        let l_c = check("control.l_c (l_c)", l_c, ">= 0", |l| l >= 0.0)?;
        Ok(SpeedFunction::Tanh { v1, v2, c1, c2, l_c })
    }

    /// Orosz et al.'s cosine function, validated: v_max > 0, h_st ≥ 0, h_go > h_st.
    pub fn cosine(max_speed: f64, h_st: f64, h_go: f64) -> Result<Self, ParamError> {
        let max_speed = check("control.max_speed (v_max)", max_speed, "> 0", |v| v > 0.0)?;
        let h_st = check("control.h_st (h_st)", h_st, ">= 0", |h| h >= 0.0)?;
        let allowed = format!("> 0 and > control.h_st = {h_st}");
        let h_go = check("control.h_go (h_go)", h_go, &allowed, |h| h > h_st && h > 0.0)?;
        Ok(SpeedFunction::Cosine { max_speed, h_st, h_go })
    }

    /// The scenario name: `bando`, `saturated`, `tanh` or `cosine`.
    pub fn name(&self) -> &'static str {
        match self {
            SpeedFunction::Bando { .. } => "bando",
            SpeedFunction::Saturated { .. } => "saturated",
            SpeedFunction::Tanh { .. } => "tanh",
            SpeedFunction::Cosine { .. } => "cosine",
        }
    }

    /// V(h).
    pub fn value(&self, h: f64) -> f64 {
        match *self {
            SpeedFunction::Bando { max_speed, critical_gap, width } => {
                0.5 * max_speed
                    * (((h - critical_gap) / width).tanh() + (critical_gap / width).tanh())
            }
            SpeedFunction::Saturated { time_gap, vehicle_length, max_speed } => {
                ((h - vehicle_length) / time_gap).max(0.0).min(max_speed)
            }
            SpeedFunction::Tanh { v1, v2, c1, c2, l_c } => v1 + v2 * (c1 * (h - l_c) - c2).tanh(),
            SpeedFunction::Cosine { max_speed, h_st, h_go } => {
                let s = ((h - h_st) / (h_go - h_st)).clamp(0.0, 1.0);
                0.5 * max_speed * (1.0 - (std::f64::consts::PI * s).cos())
            }
        }
    }

    /// V'(h), or the kink where V has none.
    pub fn derivative(&self, h: f64) -> Result<f64, Kink> {
        match *self {
            SpeedFunction::Bando { max_speed, critical_gap, width } => {
                let t = ((h - critical_gap) / width).tanh();
                Ok(0.5 * max_speed * (1.0 - t * t) / width)
            }
            SpeedFunction::Saturated { time_gap, vehicle_length, max_speed } => {
                let upper = vehicle_length + time_gap * max_speed;
                if h == vehicle_length || h == upper {
                    Err(Kink { gap: h })
                } else if h > vehicle_length && h < upper {
                    Ok(1.0 / time_gap)
                } else {
                    Ok(0.0)
                }
            }
            SpeedFunction::Tanh { v2, c1, c2, l_c, .. } => {
                let t = (c1 * (h - l_c) - c2).tanh();
                Ok(v2 * c1 * (1.0 - t * t))
            }
            SpeedFunction::Cosine { max_speed, h_st, h_go } => {
                let span = h_go - h_st;
                if h <= h_st || h >= h_go {
                    Ok(0.0)
                } else {
                    let x = std::f64::consts::PI / span;
                    Ok(0.5 * max_speed * x * (x * (h - h_st)).sin())
                }
            }
        }
    }
}

/// Checks the contact distance of a potential against the uniform gap L/N.
pub(crate) fn check_contact(potential: &Potential, mean_gap: f64) -> Result<(), ParamError> {
    match *potential {
        Potential::LogBarrier { contact, .. } if contact >= mean_gap => Err(ParamError::new(
            ErrorKind::OutOfRange,
            "model.contact (d)",
            contact,
            format!(">= 0 and < L/N = {mean_gap}"),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of U and V agree with the derivatives (to O(h²) of the difference).
    #[test]
    fn derivatives_are_those_of_the_values() {
        let barrier = Potential::log_barrier(2.0, 1.5).unwrap();
        let bando = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let saturated = SpeedFunction::saturated(1.0, 5.0, 3.0).unwrap();
        let tanh = SpeedFunction::tanh(6.75, 7.91, 0.13, 1.57, 5.0).unwrap();
        let cosine = SpeedFunction::cosine(3.0, 2.0, 10.0).unwrap();
        let e = 1e-5;
        for x in [1.7, 2.0, 3.3, 7.05, 12.0] {
            for u in [Potential::Quadratic, barrier] {
                let d = (u.value(0.25, x + e) - u.value(0.25, x - e)) / (2.0 * e);
                assert!((d - u.derivative(0.25, x)).abs() < 1e-6, "{u:?} U' at {x}");
                let d2 = (u.derivative(0.25, x + e) - u.derivative(0.25, x - e)) / (2.0 * e);
                assert!((d2 - u.second_derivative(0.25, x)).abs() < 1e-5, "{u:?} U'' at {x}");
            }
            for v in [bando, saturated, tanh, cosine] {
                let d = (v.value(x + e) - v.value(x - e)) / (2.0 * e);
                assert!((d - v.derivative(x).unwrap()).abs() < 1e-6, "{v:?} V' at {x}");
            }
        }
        // The cosine's V' is continuous at h_st and h_go (0 on both sides): differences across
        // them are O(e) and the derivative there is 0.
        for x in [2.0, 10.0] {
            assert_eq!(cosine.derivative(x), Ok(0.0));
            let d = (cosine.value(x + e) - cosine.value(x - e)) / (2.0 * e);
            assert!(d.abs() < 1e-4, "cosine V' across {x}: {d}");
        }
    }

    /// Helbing & Tilch's published values: V(l_c) = V1 − V2 tanh C2 < 0 (used as published),
    /// V = 0 at h₀ = l_c + (C2 − artanh(V1/V2))/C1 ≈ 7.32 m, V → V1 + V2 = 14.66 m/s.
    #[test]
    fn tanh_of_helbing_and_tilch() {
        let v = SpeedFunction::tanh(6.75, 7.91, 0.13, 1.57, 5.0).unwrap();
        assert!((v.value(5.0) - (6.75 - 7.91 * 1.57f64.tanh())).abs() < 1e-14);
        assert!(v.value(5.0) < 0.0);
        let h0 = 5.0 + (1.57 - (6.75f64 / 7.91).atanh()) / 0.13;
        assert!(v.value(h0).abs() < 1e-13 && (h0 - 7.32).abs() < 5e-3, "h0 = {h0}");
        assert!((v.value(1e4) - 14.66).abs() < 1e-12);
    }

    /// Orosz et al.'s cosine: 0 up to h_st, v_max/2 half-way, v_max from h_go on.
    #[test]
    fn cosine_of_orosz_et_al() {
        let v = SpeedFunction::cosine(30.0, 5.0, 35.0).unwrap();
        assert_eq!(
            (v.value(0.0), v.value(5.0), v.value(35.0), v.value(50.0)),
            (0.0, 0.0, 30.0, 30.0)
        );
        assert!((v.value(20.0) - 15.0).abs() < 1e-13);
        let want = 15.0 * (1.0 - (std::f64::consts::PI * 0.25).cos());
        assert!((v.value(12.5) - want).abs() < 1e-13);
    }

    #[test]
    fn bando_of_the_1995_paper() {
        let v = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        for h in [0.0, 1.0, 2.0, 4.0] {
            let want = (h - 2.0f64).tanh() + 2.0f64.tanh();
            assert!((v.value(h) - want).abs() < 1e-15, "V({h})");
        }
        assert_eq!(v.value(0.0), 0.0);
    }

    #[test]
    fn saturated_clips_and_has_kinks() {
        let v = SpeedFunction::saturated(2.0, 5.0, 1.0).unwrap();
        assert_eq!(v.value(4.0), 0.0);
        assert_eq!(v.value(6.0), 0.5);
        assert_eq!(v.value(9.0), 1.0);
        assert_eq!(v.derivative(5.0), Err(Kink { gap: 5.0 }));
        assert_eq!(v.derivative(7.0), Err(Kink { gap: 7.0 }));
        assert_eq!(v.derivative(6.0), Ok(0.5));
        assert_eq!(v.derivative(8.0), Ok(0.0));
    }

    #[test]
    fn rejects_bad_parameters() {
        assert_eq!(Potential::log_barrier(0.0, 1.0).unwrap_err().key(), "model.barrier");
        assert_eq!(Potential::log_barrier(1.0, -1.0).unwrap_err().key(), "model.contact");
        assert_eq!(SpeedFunction::bando(0.0, 2.0, 1.0).unwrap_err().key(), "control.max_speed");
        assert_eq!(
            SpeedFunction::bando(2.0, f64::NAN, 1.0).unwrap_err().key(),
            "control.critical_gap"
        );
        assert_eq!(SpeedFunction::bando(2.0, 2.0, 0.0).unwrap_err().key(), "control.width");
        assert_eq!(SpeedFunction::saturated(0.0, 5.0, 1.0).unwrap_err().key(), "control.time_gap");
        assert_eq!(
            SpeedFunction::saturated(1.0, -5.0, 1.0).unwrap_err().key(),
            "control.vehicle_length"
        );
        assert_eq!(
            SpeedFunction::saturated(1.0, 5.0, -1.0).unwrap_err().key(),
            "control.max_speed"
        );
        let tanh = |v1, v2, c1, c2, l| SpeedFunction::tanh(v1, v2, c1, c2, l).unwrap_err().key();
        assert_eq!(tanh(f64::NAN, 1.0, 1.0, 1.0, 1.0), "control.v1");
        assert_eq!(tanh(1.0, 0.0, 1.0, 1.0, 1.0), "control.v2");
        assert_eq!(tanh(1.0, 1.0, -1.0, 1.0, 1.0), "control.c1");
        assert_eq!(tanh(1.0, 1.0, 1.0, f64::INFINITY, 1.0), "control.c2");
        assert_eq!(tanh(1.0, 1.0, 1.0, 1.0, -1.0), "control.l_c");
        assert!(SpeedFunction::tanh(-1.0, 1.0, 1.0, -2.0, 0.0).is_ok());
        assert_eq!(SpeedFunction::cosine(0.0, 5.0, 35.0).unwrap_err().key(), "control.max_speed");
        assert_eq!(SpeedFunction::cosine(1.0, -5.0, 35.0).unwrap_err().key(), "control.h_st");
        let e = SpeedFunction::cosine(1.0, 5.0, 5.0).unwrap_err();
        assert_eq!((e.key(), e.allowed()), ("control.h_go", "> 0 and > control.h_st = 5"));
    }
}
