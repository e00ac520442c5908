//! The collision watch of one replica: checked at every step of the scheme, not only at the
//! record times.

use crate::functions::Potential;
use crate::params::Model;

/// Whether, and when first, a replica's gaps fell below the collision gap, and whether a gap
/// reached the contact distance d of the log barrier (the step cannot be continued: the
/// replica has *collided* and stops).
///
/// Steps are counted from the start: the initial state is step 0, the state after the k-th
/// step of the scheme is step k (time k δt). A collision at step k is a state of step k with
/// min_n Δq_n < `collision_gap`; a contact is one with min_n Δq_n ≤ d (never for the
/// quadratic potential), which is also a collision. After a contact the watch ignores
/// further steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionWatch {
    collision_gap: f64,
    contact: f64,
    first_collision: Option<u64>,
    contact_step: Option<u64>,
}

impl CollisionWatch {
    /// A watch of `model` with the gap `collision_gap` (the scenario's
    /// `analysis.collision_gap`; [`Model::default_collision_gap`] by default), before any step.
    pub fn new(model: &Model, collision_gap: f64) -> Self {
        let contact = match model.potential() {
            Potential::LogBarrier { contact, .. } => contact,
            Potential::Quadratic => f64::NEG_INFINITY,
        };
        CollisionWatch { collision_gap, contact, first_collision: None, contact_step: None }
    }

    /// The state of step `step` has the smallest gap `min_gap`. Returns true when the replica
    /// has reached contact (now or before): it cannot be continued.
    #[inline]
    pub fn observe(&mut self, step: u64, min_gap: f64) -> bool {
        if self.contact_step.is_some() {
            return true;
        }
        if self.first_collision.is_none()
            && (min_gap < self.collision_gap || min_gap <= self.contact)
        {
            self.first_collision = Some(step);
        }
        if min_gap <= self.contact {
            self.contact_step = Some(step);
        }
        self.contact_step.is_some()
    }

    /// [`Self::observe`] with the smallest gap of `state`.
    pub fn observe_state(&mut self, step: u64, state: &crate::State) -> bool {
        let m = state.gaps().iter().fold(f64::INFINITY, |m, &g| if m < g { m } else { g });
        self.observe(step, m)
    }

    /// True when `min_gap` would change the watch (a fast test of the kernels' common case).
    #[inline(always)]
    pub(crate) fn is_news(&self, min_gap: f64) -> bool {
        min_gap < self.collision_gap || min_gap <= self.contact
    }

    /// The first step with a gap below the collision gap (or at contact), if any.
    pub fn first_collision(&self) -> Option<u64> {
        self.first_collision
    }

    /// The step at which a gap reached the contact distance d, if any.
    pub fn contact(&self) -> Option<u64> {
        self.contact_step
    }

    /// The collision gap.
    pub fn collision_gap(&self) -> f64 {
        self.collision_gap
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Control;

    #[test]
    fn collisions_and_contacts_are_kept_from_their_first_step() {
        let m = Model::new(4, 20.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 3.0).unwrap())
            .unwrap();
        let mut w = CollisionWatch::new(&m, 3.0);
        assert!(!w.observe(0, 5.0) && !w.observe(1, 3.0));
        assert!(!w.observe(2, 2.9) && !w.observe(3, 1.0) && !w.observe(4, -1.0));
        assert_eq!((w.first_collision(), w.contact()), (Some(2), None));
        let b = m.with_potential(Potential::log_barrier(1.0, 1.0).unwrap()).unwrap();
        let mut w = CollisionWatch::new(&b, 0.5);
        assert!(!w.observe(0, 5.0) && !w.observe(1, 1.0 + 1e-12));
        assert!(w.observe(7, 1.0) && w.observe(8, 5.0));
        assert_eq!((w.first_collision(), w.contact()), (Some(7), Some(7)));
        assert!(!CollisionWatch::new(&b, 0.5).observe(0, f64::NAN));
    }
}
