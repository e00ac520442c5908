//! The terms of the drift of Eq. (ModMicro) that depend on the model class, as types: the
//! kernels are generic over them, and [`with_terms!`] picks the instance once per call (per
//! run of steps), so the hot loops have no branch on the model.
//!
//! a_n = C(Δq_n, p_n) + β (p_{n+1} − 2p_n + p_{n−1}) + I(Δq_n, Δq_{n−1}),
//!
//! with the control term C = γ (u_n − p_n) and the interaction I = U'(Δq_n) − U'(Δq_{n−1}).
//! The paper's linear model is [`Affine`] with [`Quadratic`], whose expression is the one the
//! kernels had before the general class, operation for operation (value stability).

use crate::cosine::cos;
use crate::euler_maruyama::Coefs;
use crate::simd::Real;
use crate::tanh::tanh;

/// The interaction I(Δq_n, Δq_{n−1}) = U'(Δq_n) − U'(Δq_{n−1}).
pub(crate) trait Interaction {
    /// U'(g), carried from one vehicle to the next (unused by [`Quadratic`]).
    fn force<V: Real>(k: &Coefs<V>, g: V) -> V;
    /// I from the gaps g = Δq_n, g_prev = Δq_{n−1} and their forces f, f_prev.
    fn interaction<V: Real>(k: &Coefs<V>, g: V, g_prev: V, f: V, f_prev: V) -> V;
}

/// The control term C(Δq_n, p_n) = γ (u_n − p_n).
pub(crate) trait Steering {
    /// C from the gap g = Δq_n and the speed p = p_n.
    fn control<V: Real>(k: &Coefs<V>, g: V, p: V) -> V;
}

/// U(x) = (αx)²/2: I = α² (Δq_n − Δq_{n−1}).
pub(crate) struct Quadratic;

impl Interaction for Quadratic {
    #[inline(always)]
    fn force<V: Real>(_: &Coefs<V>, g: V) -> V {
        g
    }
    #[inline(always)]
    fn interaction<V: Real>(k: &Coefs<V>, g: V, g_prev: V, _: V, _: V) -> V {
        k.alpha2 * (g - g_prev)
    }
}

/// U(x) = (αx)²/2 − κ ln(x − d): U'(x) = α²x − κ/(x − d), I = U'(Δq_n) − U'(Δq_{n−1}).
pub(crate) struct Barrier;

impl Interaction for Barrier {
    #[inline(always)]
    fn force<V: Real>(k: &Coefs<V>, g: V) -> V {
        k.alpha2 * g - k.barrier / (g - k.contact)
    }
    #[inline(always)]
    fn interaction<V: Real>(_: &Coefs<V>, _: V, _: V, f: V, f_prev: V) -> V {
        f - f_prev
    }
}

/// The affine controls (none, open loop, the linear closed loop): C = c0 + c_gap Δq_n − γ p_n.
pub(crate) struct Affine;

impl Steering for Affine {
    #[inline(always)]
    fn control<V: Real>(k: &Coefs<V>, g: V, p: V) -> V {
        k.c0 + k.c_gap * g - k.gamma * p
    }
}

/// Bando's V(h) = (v_max/2) [tanh((h − h_c)/w) + tanh(h_c/w)]: C = γ (V(Δq_n) − p_n), with
/// (h − h_c)·(1/w) and tanh(h_c/w) computed once by [`crate::tanh`]'s function.
pub(crate) struct Bando;

impl Steering for Bando {
    #[inline(always)]
    fn control<V: Real>(k: &Coefs<V>, g: V, p: V) -> V {
        let v = k.half_max_speed * (tanh((g - k.critical_gap) * k.inv_width) + k.bando_offset);
        k.gamma * (v - p)
    }
}

/// V(h) = min(v_max, max(0, (h − ℓ)/T)), as (h − ℓ)·(1/T): C = γ (V(Δq_n) − p_n).
pub(crate) struct Saturated;

impl Steering for Saturated {
    #[inline(always)]
    fn control<V: Real>(k: &Coefs<V>, g: V, p: V) -> V {
        let v = k.max_speed.min(k.zero.max((g - k.vehicle_length) * k.inv_time_gap));
        k.gamma * (v - p)
    }
}

/// Helbing & Tilch's V(h) = V1 + V2 tanh(C1 (h − l_c) − C2), as V1 + V2 tanh(C1 h − (C1 l_c + C2))
/// with C1 l_c + C2 computed once: C = γ (V(Δq_n) − p_n).
pub(crate) struct Tanh;

impl Steering for Tanh {
    #[inline(always)]
    fn control<V: Real>(k: &Coefs<V>, g: V, p: V) -> V {
        let v = k.v1 + k.v2 * tanh(k.c1 * g - k.tanh_shift);
        k.gamma * (v - p)
    }
}

/// Orosz et al.'s V(h) = (v_max/2)(1 − cos(π s)), s = (h − h_st)/(h_go − h_st) clamped to
/// [0, 1], as π s = min(π, max(0, (h − h_st)·(π/(h_go − h_st)))) with [`crate::cosine`]'s cos:
/// C = γ (V(Δq_n) − p_n).
pub(crate) struct Cosine;

impl Steering for Cosine {
    #[inline(always)]
    fn control<V: Real>(k: &Coefs<V>, g: V, p: V) -> V {
        let x = k.pi.min(k.zero.max((g - k.stop_gap) * k.pi_over_span));
        let v = k.half_max_speed * (k.one - cos(x));
        k.gamma * (v - p)
    }
}

/// `with_terms!(kinds, f::<T…>(args…))` calls `f::<T…, I, C>(args…)` with the [`Interaction`]
/// I and the [`Steering`] C of `kinds` (a `(PotentialKind, ControlKind)` pair).
macro_rules! with_terms {
    ($kinds:expr, $f:ident ($($arg:expr),* $(,)?)) => {
        $crate::terms::with_terms!($kinds, $f::<>($($arg),*))
    };
    ($kinds:expr, $f:ident :: <$($v:ty),*> ($($arg:expr),* $(,)?)) => {{
        use $crate::euler_maruyama::{ControlKind as C, PotentialKind as P};
        use $crate::terms::{Affine, Bando, Barrier, Cosine, Quadratic, Saturated, Tanh};
        match $kinds {
            (P::Quadratic, C::Affine) => $f::<$($v,)* Quadratic, Affine>($($arg),*),
            (P::Quadratic, C::Bando) => $f::<$($v,)* Quadratic, Bando>($($arg),*),
            (P::Quadratic, C::Saturated) => $f::<$($v,)* Quadratic, Saturated>($($arg),*),
            (P::Barrier, C::Affine) => $f::<$($v,)* Barrier, Affine>($($arg),*),
            (P::Barrier, C::Bando) => $f::<$($v,)* Barrier, Bando>($($arg),*),
            (P::Barrier, C::Saturated) => $f::<$($v,)* Barrier, Saturated>($($arg),*),
            (P::Quadratic, C::Tanh) => $f::<$($v,)* Quadratic, Tanh>($($arg),*),
            (P::Barrier, C::Tanh) => $f::<$($v,)* Barrier, Tanh>($($arg),*),
            (P::Quadratic, C::Cosine) => $f::<$($v,)* Quadratic, Cosine>($($arg),*),
            (P::Barrier, C::Cosine) => $f::<$($v,)* Barrier, Cosine>($($arg),*),
            (_, C::Mixed) => unreachable!("a mixed fleet runs the kernels of crate::per_vehicle"),
        }
    }};
}
pub(crate) use with_terms;

/// `with_potential!(kind, f::<T…>(args…))` calls `f::<T…, I>(args…)` with the [`Interaction`]
/// I of `kind` (a `PotentialKind`): a mixed fleet's kernels, whose steering is chosen per run.
macro_rules! with_potential {
    ($kind:expr, $f:ident ($($arg:expr),* $(,)?)) => {
        $crate::terms::with_potential!($kind, $f::<>($($arg),*))
    };
    ($kind:expr, $f:ident :: <$($v:ty),*> ($($arg:expr),* $(,)?)) => {{
        use $crate::euler_maruyama::PotentialKind as P;
        use $crate::terms::{Barrier, Quadratic};
        match $kind {
            P::Quadratic => $f::<$($v,)* Quadratic>($($arg),*),
            P::Barrier => $f::<$($v,)* Barrier>($($arg),*),
        }
    }};
}
pub(crate) use with_potential;

/// `with_steering!(kind, f::<T…>(args…))` calls `f::<T…, C>(args…)` with the [`Steering`] C
/// of `kind` (a `ControlKind` other than `Mixed`): one run of a mixed fleet.
macro_rules! with_steering {
    ($kind:expr, $f:ident ($($arg:expr),* $(,)?)) => {
        $crate::terms::with_steering!($kind, $f::<>($($arg),*))
    };
    ($kind:expr, $f:ident :: <$($v:ty),*> ($($arg:expr),* $(,)?)) => {{
        use $crate::euler_maruyama::ControlKind as C;
        use $crate::terms::{Affine, Bando, Cosine, Saturated, Tanh};
        match $kind {
            C::Affine => $f::<$($v,)* Affine>($($arg),*),
            C::Bando => $f::<$($v,)* Bando>($($arg),*),
            C::Saturated => $f::<$($v,)* Saturated>($($arg),*),
            C::Tanh => $f::<$($v,)* Tanh>($($arg),*),
            C::Cosine => $f::<$($v,)* Cosine>($($arg),*),
            C::Mixed => unreachable!("a run has one control kind"),
        }
    }};
}
pub(crate) use with_steering;
