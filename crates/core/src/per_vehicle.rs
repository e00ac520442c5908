//! The per-vehicle coefficients of a mixed fleet ([`crate::Fleet`]) as the kernels use them:
//! arrays over the ring of γ_n, the affine control coefficients c0_n and c_gap_n (see
//! [`crate::Drift`]), the speed function's coefficients and σ_n √δt, and the ring split into
//! runs of consecutive vehicles of one control kind.
//!
//! A kernel picks the steering term C of each run once per step (`terms::with_steering!`) and
//! loads each vehicle's coefficients from its row, broadcast across the replica lanes: within
//! a run there is no branch per vehicle, and the expression of the speed is that of the
//! homogeneous kernel (`Coefs::speed`) with the vehicle's coefficients, so a homogeneous fleet
//! gives the bits of its model's scheme.

use crate::euler_maruyama::{Coefs, ControlKind, Law, steering};
use crate::fleet::Fleet;
use crate::params::Drift;
use crate::simd::Real;

/// One vehicle's coefficients: its drift (c0_n, c_gap_n, γ_n with the shared β and α²), its
/// speed function's and the potential's parameters, σ_n √δt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct VehicleCoefs {
    drift: Drift,
    law: Law,
    noise: f64,
}

/// Vehicles `start..end` (0-based, in ring order) share the control kind `kind`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Run {
    pub(crate) kind: ControlKind,
    pub(crate) start: usize,
    pub(crate) end: usize,
}

/// The coefficients of every vehicle of a fleet and its runs of one control kind.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PerVehicle {
    runs: Vec<Run>,
    rows: Vec<VehicleCoefs>,
    dt: f64,
}

impl PerVehicle {
    /// The coefficients of `fleet` at step `dt` with the shared β and α² of `shared` and the
    /// potential of `law`: c0_n, c_gap_n and γ_n as [`crate::Model::drift`] computes them, the
    /// function's as `EulerMaruyama::new` does, σ_n √δt.
    pub(crate) fn new(fleet: &Fleet, shared: &Drift, law: &Law, dt: f64) -> Self {
        let mut runs: Vec<Run> = Vec::new();
        let mut rows = Vec::with_capacity(fleet.len());
        for (n, v) in fleet.vehicles().iter().enumerate() {
            let mut law = law.potential_only();
            let kind = steering(v.control, &mut law);
            let (c0, c_gap) = v.control.affine();
            let drift = Drift { c0, c_gap, gamma: v.control.gamma(), ..*shared };
            rows.push(VehicleCoefs { drift, law, noise: v.sigma * dt.sqrt() });
            match runs.last_mut() {
                Some(r) if r.kind == kind => r.end = n + 1,
                _ => runs.push(Run { kind, start: n, end: n + 1 }),
            }
        }
        PerVehicle { runs, rows, dt }
    }

    /// The runs of one control kind, in ring order, covering 0..N.
    pub(crate) fn runs(&self) -> &[Run] {
        &self.runs
    }

    /// The coefficients of vehicle `n` (0-based) as values of `V`, each broadcast across
    /// the lanes.
    #[inline(always)]
    pub(crate) fn coefs<V: Real>(&self, n: usize) -> Coefs<V> {
        let v = &self.rows[n];
        Coefs::of_parts(&v.drift, &v.law, self.dt, v.noise)
    }

    /// N.
    pub(crate) fn len(&self) -> usize {
        self.rows.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fleet::Vehicle;
    use crate::params::{Control, Model};
    use crate::rng::ReplicaStream;
    use crate::state::State;
    use crate::{EulerMaruyama, SpeedFunction};

    /// Three classes in blocks (a linear closed loop, Bando, none), σ per vehicle.
    pub(crate) fn mixed(model: &Model) -> Fleet {
        let bando = Control::feedback(0.9, SpeedFunction::bando(2.0, 7.0, 1.5).unwrap()).unwrap();
        let linear = Control::closed_loop(1.7, 1.2, 4.5).unwrap();
        let vehicles = (0..model.vehicles())
            .map(|n| match n % 7 {
                0..=2 => Vehicle { class: 0, control: bando, sigma: 0.8 + 0.01 * n as f64 },
                3 | 4 => Vehicle { class: 1, control: linear, sigma: 0.2 },
                _ => Vehicle { class: 2, control: Control::None, sigma: 0.5 },
            })
            .collect();
        Fleet::new(vec!["human".into(), "automated".into(), "free".into()], vehicles).unwrap()
    }

    #[test]
    fn runs_cover_the_ring_by_kind() {
        let model = crate::fixtures::fig3();
        let p = EulerMaruyama::new(&model, 0.01).with_fleet(&mixed(&model));
        let p = p.fleet().unwrap();
        assert_eq!(p.len(), 20);
        let kinds: Vec<(ControlKind, usize, usize)> =
            p.runs().iter().map(|r| (r.kind, r.start, r.end)).collect();
        assert_eq!(kinds[0], (ControlKind::Bando, 0, 3));
        assert_eq!(kinds[1], (ControlKind::Affine, 3, 7));
        assert_eq!(kinds.last().unwrap().2, 20);
        let homogeneous =
            EulerMaruyama::new(&model, 0.01).with_fleet(&Fleet::homogeneous(&model, "all"));
        assert_eq!(homogeneous.fleet().unwrap().runs().len(), 1);
    }

    /// A homogeneous fleet through the per-vehicle kernel gives the bits of the plain scheme.
    #[test]
    fn a_homogeneous_fleet_is_its_model_bit_for_bit() {
        for model in crate::euler_maruyama::tests::models() {
            let plain = EulerMaruyama::new(&model, 0.01);
            let fleet = plain.clone().with_fleet(&Fleet::homogeneous(&model, "all"));
            let mut a = State::perturbed(&model, None, 1, 0.3).unwrap();
            let mut b = a.clone();
            let mut stream = ReplicaStream::new(4, 2);
            let mut xi = vec![0.0; model.vehicles()];
            for _ in 0..3000 {
                stream.fill_step(&mut xi);
                let (ma, mb) = (plain.step(&mut a, &xi), fleet.step(&mut b, &xi));
                assert_eq!(ma.to_bits(), mb.to_bits());
            }
            assert_eq!(a, b, "{:?}", model.control().function_name());
        }
    }

    /// Each vehicle of a mixed ring steps as the vehicle of a homogeneous ring of its own
    /// control and σ would, from the same state and normals.
    #[test]
    fn each_vehicle_takes_its_own_law() {
        let model = crate::fixtures::fig3();
        let fleet = mixed(&model);
        let scheme = EulerMaruyama::new(&model, 0.01).with_fleet(&fleet);
        let start = State::perturbed(&model, None, 2, 0.4).unwrap();
        let xi: Vec<f64> = (0..20).map(|n| (n as f64 * 0.37).sin()).collect();
        let mut mixed_state = start.clone();
        scheme.step(&mut mixed_state, &xi);
        for (n, v) in fleet.vehicles().iter().enumerate() {
            let own =
                Model::new(20, model.length(), model.alpha(), model.beta(), v.sigma, v.control)
                    .unwrap();
            let mut s = start.clone();
            EulerMaruyama::new(&own, 0.01).step(&mut s, &xi);
            assert_eq!(s.speeds()[n].to_bits(), mixed_state.speeds()[n].to_bits(), "vehicle {n}");
        }
    }

    /// Every lane of a mixed group equals its replica alone (the scalar mixed step) bit for
    /// bit on every instruction set, under both potentials, for odd and even N.
    #[test]
    fn mixed_lanes_are_their_replicas_alone_on_every_isa() {
        use crate::{Isa, Potential, ReplicaGroup};
        for isa in Isa::supported() {
            for (n, lanes) in [(20, 8), (7, 5), (9, 8)] {
                for u in [Potential::Quadratic, Potential::log_barrier(0.02, 3.0).unwrap()] {
                    let model = Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, Control::None)
                        .unwrap()
                        .with_potential(u)
                        .unwrap();
                    let scheme = EulerMaruyama::new(&model, 0.01).with_fleet(&mixed(&model));
                    let start = State::perturbed(&model, None, 1, 0.2).unwrap();
                    let mut group = ReplicaGroup::from_state(&model, &start, 0.0, 9, 30, lanes);
                    group.set_isa(isa);
                    group.advance(&scheme, 700);
                    let mut xi = vec![0.0; n];
                    for l in 0..lanes {
                        let (mut s, mut stream) =
                            (start.clone(), ReplicaStream::new(9, 30 + l as u32));
                        for _ in 0..700 {
                            stream.fill_step(&mut xi);
                            scheme.step(&mut s, &xi);
                        }
                        assert_eq!(group.state(l), s, "{} N={n} lane {l} {}", isa.name(), u.name());
                    }
                }
            }
        }
    }
}
