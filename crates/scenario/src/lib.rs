//! phcf-scenario: the scenario format of phcf (TOML files and `--set` overrides), loaded into
//! the validated model, time grid and options of a run, with one-line errors.
//!
//! ```
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/closed-loop.toml")).unwrap();
//! let s = phcf_scenario::parse(&text, "closed-loop.toml", &["time.horizon=10".into(), "analysis.stationary_from=4".into()])?;
//! assert_eq!(s.model.vehicles(), 20);
//! assert_eq!(s.grid.horizon(), 10.0);
//! # Ok::<(), phcf_scenario::ScenarioError>(())
//! ```
//!
//! A scenario has exactly these tables (docs/DESIGN.md, "Scenario files"); every key, with its
//! type, range, default and the kinds that take it, is in the table below, which the crate
//! generates from its key table ([`keys_markdown`]; the README holds the same table):
//!
//! ```toml
//! name = "closed-loop"       # the output folder runs/<name>
//! [road]     vehicles = 20, length = 141.0                   # N, L
//! [model]    alpha = 0.5, beta = 1.0, sigma = 1.0            # α, β, σ
//!            potential = "quadratic"                         # or "log-barrier": barrier, contact
//! [control]  kind = "closed-loop"                            # "none" | "open-loop" | "closed-loop"
//!            function = "linear"                             # closed-loop only
//!            gamma = 1.0, time_gap = 1.0, vehicle_length = 5.0   # γ, T, ℓ
//!            # "bando": max_speed, critical_gap, width; "saturated": time_gap, vehicle_length,
//!            # max_speed; open-loop: gamma and speed (x); none: gamma absent or 0
//! [initial]  kind = "uniform", speed = 2.05                  # optional table; speed optional
//!            mode = 1, amplitude = 0.5                       # optional, both or neither
//! [time]     dt = 0.001, horizon = 250.0, record_every = 0.1 # whole numbers of steps
//!            scheme = "euler-maruyama"                       # the paper's, the default
//! [ensemble] replicas = 1000, seed = 1
//! [analysis] stationary_from = 100.0                         # optional
//!            collision_gap = 5.0                             # optional
//! ```
//!
#![doc = include_str!("../keys.md")]
//!
//! Rules beyond the ranges of the core constructors ([`Model::new`], [`Control::open_loop`],
//! [`Control::closed_loop`], [`TimeGrid::new`]), whose messages are kept:
//! - a real accepts a TOML integer or float (`length = 141`); an integer key accepts only
//!   TOML integers; every number must be finite (TOML allows `inf` and `nan`);
//! - the keys of `[model]`, `[control]` and `[time]` depend on their kinds (`model.potential`;
//!   `control.kind`, then `control.function` under the closed loop; `time.scheme`): a key that
//!   does not belong to the chosen kind is an error naming the selector that excludes it, the
//!   keys the kind takes (the closest of them when one is close, e.g. `control.speed` →
//!   `control.max_speed`) and the kinds the key is for — not silently ignored;
//! - `initial.mode` j and `initial.amplitude` a perturb the gaps of the uniform start in one
//!   Fourier mode ([`State::perturbed`]: 1 ≤ j ≤ N − 1, a finite); under a log barrier every
//!   initial gap must also exceed the contact distance d;
//! - `analysis.collision_gap` defaults to [`Model::default_collision_gap`] (ℓ for the linear
//!   and saturated closed loop, d for the log barrier, 0 otherwise);
//! - `ensemble.seed` is a TOML integer, so it is limited to 0 ..= 2^63 − 1 (TOML integers are
//!   signed 64-bit), although the engine takes any `u64`;
//! - at most [`MAX_RECORD_ROWS`] = 10^7 rows of record times × observables;
//! - `analysis.stationary_from` defaults to [`STATIONARY_FRACTION`] × horizon = 0.4 × horizon;
//! - `[initial]` may be omitted (kind `uniform`; speeds at the uniform-flow speed).
//!
//! The [`Scenario::resolved`] TOML is the table after the overrides, with the defaults of
//! `initial.kind` and `analysis.stationary_from` written in, so that it reproduces the run even
//! if a default changes. The defaults of the keys of the general model class
//! (`model.potential`, `control.function`, `control.width`, `time.scheme`,
//! `analysis.collision_gap`) are written in only when the model is not the paper's, i.e. when
//! [`Model::is_linear`] is false (a log barrier or a nonlinear function): the paper's model
//! keeps, byte for byte, the resolved TOML it had before these keys existed, which users
//! compare (`phcf.scenario`). A key that the file or a `--set` gives is always kept.
//!
//! The command line's overrides ([`Overrides`], [`load_with`]): `--unset table.key` removes a
//! key of the file, `--set table.key=value` sets one, and a change of kind drops the file's
//! keys that only the old kind takes with one warning line ([`Loaded::warnings`]); [`load`]
//! and [`parse`] apply the same rules to their `--set`s and discard the warnings.
//!
//! Every error is one line: `<file>: <key> = <value>: must be <allowed>`, or
//! `<file>: <what is wrong>` (missing, unknown or misplaced keys, syntax, encoding).
//!
//! The modules: `keys` (the key table), `kinds` (the kinds of a table and their keys),
//! `read` (bytes to a table, typed access), `overrides` (`--set`, `--unset`, a switch of
//! kind), `validate` (one module per table, with the rules between keys), `fixes` (the
//! `; add --set …` an error suggests), `suggest` (the closest key to a typo), `render` (values
//! in messages) and `error`.
//!
//! [`Model::new`]: phcf_core::Model::new
//! [`Control::open_loop`]: phcf_core::Control::open_loop
//! [`Control::closed_loop`]: phcf_core::Control::closed_loop
//! [`TimeGrid::new`]: phcf_core::TimeGrid::new
//! [`State::perturbed`]: phcf_core::State::perturbed
//! [`Model::default_collision_gap`]: phcf_core::Model::default_collision_gap
//! [`Model::is_linear`]: phcf_core::Model::is_linear

#![deny(missing_docs)]

mod error;
mod fixes;
mod keys;
mod kinds;
mod numeric_key;
mod overrides;
mod read;
mod render;
mod suggest;
#[cfg(test)]
mod tests;
mod validate;

pub use error::{ErrorKind, ScenarioError};
pub use keys::keys_markdown;
pub use numeric_key::is_numeric_key;
pub use overrides::{Loaded, Overrides, apply_override};
pub use read::{from_table, load, load_with, parse, parse_with};
pub use validate::{MAX_RECORD_ROWS, STATIONARY_FRACTION, Scenario};
