//! A mixed fleet: every vehicle of the ring with its own control port and noise (docs/DESIGN.md,
//! "Mixed fleets"). The Hamiltonian part of Eq. (ModMicro) — α, β and the potential U — is the
//! interaction between neighbours and stays the [`Model`]'s; what a vehicle owns is its term
//! γ_n (u_n − p_n) and its σ_n:
//!
//! dp_n = [γ_n (u_n(Δq_n) − p_n) + β (p_{n+1} − 2p_n + p_{n−1}) + U'(Δq_n) − U'(Δq_{n−1})] dt
//!        + σ_n dW_n,
//!
//! with Δq_n = q_{n+1} − q_n: vehicle n follows vehicle n + 1 (its leader), and vehicle N
//! follows vehicle 1 around the ring.

use crate::error::{ErrorKind, ParamError, check};
use crate::params::{Control, Model};

/// One vehicle's own law: its class, its control port and its noise intensity σ_n.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// The index of its class in [`Fleet::classes`].
    pub class: usize,
    /// Its control port (validated by [`Control`]'s constructors).
    pub control: Control,
    /// σ_n ≥ 0.
    pub sigma: f64,
}

/// The vehicles of a ring in ring order (`vehicles()[n]` is vehicle n + 1 of the seed, whose
/// gap is Δq_n = q_{n+1} − q_n), with the names of their classes.
#[derive(Debug, Clone, PartialEq)]
pub struct Fleet {
    classes: Vec<String>,
    vehicles: Vec<Vehicle>,
}

impl Fleet {
    /// A fleet of `vehicles` in ring order whose classes are named by `classes`: at least two
    /// vehicles, every class index in range, every σ_n ≥ 0 and finite.
    ///
    /// # Errors
    /// A class index out of range, fewer than two vehicles or a bad σ_n.
    pub fn new(classes: Vec<String>, vehicles: Vec<Vehicle>) -> Result<Self, ParamError> {
        if vehicles.len() < 2 {
            return Err(ParamError::new(
                ErrorKind::OutOfRange,
                "road.vehicles (N)",
                vehicles.len(),
                "an integer >= 2",
            ));
        }
        for v in &vehicles {
            if v.class >= classes.len() {
                return Err(ParamError::new(
                    ErrorKind::OutOfRange,
                    "fleet (class index)",
                    v.class,
                    format!("below the number of classes, {}", classes.len()),
                ));
            }
            check("fleet.sigma (σ)", v.sigma, ">= 0", |s| s >= 0.0)?;
        }
        Ok(Fleet { classes, vehicles })
    }

    /// The homogeneous fleet of `model`: one class named `name`, every vehicle with the model's
    /// control and σ.
    pub fn homogeneous(model: &Model, name: &str) -> Self {
        let v = Vehicle { class: 0, control: model.control(), sigma: model.sigma() };
        Fleet { classes: vec![name.to_string()], vehicles: vec![v; model.vehicles()] }
    }

    /// The class names, in the order of the scenario's `[[fleet]]` tables.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// The vehicles in ring order.
    pub fn vehicles(&self) -> &[Vehicle] {
        &self.vehicles
    }

    /// N, the number of vehicles.
    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    /// Never true: a fleet has at least two vehicles.
    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// Whether every vehicle has the same control and σ (its classes may still differ by name).
    pub fn is_homogeneous(&self) -> bool {
        let first = &self.vehicles[0];
        self.vehicles.iter().all(|v| v.control == first.control && v.sigma == first.sigma)
    }

    /// The vehicles of class `class`, by their ring index (0-based).
    pub fn members(&self, class: usize) -> impl Iterator<Item = usize> + '_ {
        self.vehicles.iter().enumerate().filter(move |(_, v)| v.class == class).map(|(n, _)| n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validates_and_describes_a_fleet() {
        let model =
            Model::new(4, 40.0, 1.0, 0.5, 0.2, Control::closed_loop(1.0, 2.0, 5.0).unwrap())
                .unwrap();
        let fleet = Fleet::homogeneous(&model, "human");
        assert!(fleet.is_homogeneous());
        assert_eq!(fleet.members(0).collect::<Vec<_>>(), vec![0, 1, 2, 3]);
        let mut vehicles = fleet.vehicles().to_vec();
        vehicles[2] = Vehicle { class: 1, control: Control::None, sigma: 0.1 };
        let mixed = Fleet::new(vec!["human".into(), "automated".into()], vehicles.clone()).unwrap();
        assert!(!mixed.is_homogeneous());
        assert_eq!(mixed.members(1).collect::<Vec<_>>(), vec![2]);
        assert!(Fleet::new(vec!["human".into()], vehicles.clone()).is_err());
        vehicles[2].sigma = -1.0;
        assert!(Fleet::new(vec!["human".into(), "automated".into()], vehicles).is_err());
    }
}
