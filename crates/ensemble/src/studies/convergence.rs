//! The weak error of an integrator (`time.scheme`: the paper's Euler–Maruyama scheme, or BAOAB)
//! against the continuous-time theory, and its fitted order: the study of `phcf convergence`.
//!
//! For each step δt_i, the ensemble is run from its start to the fixed time T ([`measure`]), and
//! two weak quantities are estimated with their Monte-Carlo standard errors:
//!
//! - `speed_variance`: E[V(T)], the mean across replicas of V = (1/(N−1)) Σ (p_n − p̄)², with
//!   SE s/√R;
//! - `mean_speed_variance`: Var[p̄(T)], the unbiased sample variance s² of p̄(T) across
//!   replicas, with the distribution-free SE √((m₄ − s⁴(R−3)/(R−1))/R) from the fourth central
//!   moment m₄ ([`sample_variance`]).
//!
//! Beside each estimate: the exact value of the integrator at that δt (phcf-theory's
//! `transient_of`: what the simulation estimates without bias), the continuous-time value
//! (`continuous_moments`, the limit δt → 0), and the weak error = estimate − continuous (its SE
//! is the estimate's). The bias = scheme − continuous is the error without Monte-Carlo noise.
//!
//! # The fitted weak order
//! The weak error behaves as |e(δt)| ≈ C δt^p; two fits of log|e| = log C + p log δt are
//! made for each quantity ([`fits`], both through [`super::fit`]):
//!
//! - **scheme (exact)** ([`scheme_order`]): ordinary least squares on the exact biases
//!   |scheme − continuous|, free of Monte-Carlo noise. This is the order of the scheme's bias
//!   over the given steps; its "± " is the residual standard error of the slope (the curvature
//!   of log|e| from the higher-order terms, deterministic), NaN with two steps.
//! - **Monte Carlo** ([`mc_order`]): weighted least squares on the estimated |errors| with the
//!   weights w_i = (e_i/SE_i)², the inverse delta-method variances of log|e_i|; its "± " is
//!   the standard error 1/√(Σ w_i (x_i − x̄_w)²) of the slope, x = log δt. The delta method
//!   needs |e_i| ≫ SE_i: a step whose |error| is below [`MIN_ERROR_SE`] SE is left out of this
//!   fit, and the fit is NaN with fewer than two steps left. Beside it, the same weighted fit
//!   applied to the exact biases: that is what the Monte-Carlo order estimates (within its
//!   SE); it exceeds the OLS order when the O(δt²) term curves log|e|, because the weights
//!   favour the coarse steps.
//!
//! A quantity the scheme computes exactly (Var[p̄] without control: the drift telescopes and
//! Var[p̄(kδt)] = σ²kδt/N for every δt; under BAOAB p̄ is the exact OU process for every
//! control) has no bias; its exact fit is NaN.
//!
//! Against the exact sampler ([`versus_exact`], [`exact_orders`]) the difference of each
//! step's estimate to the sampler's is fitted the same way as the Monte-Carlo order.

use super::fit::{ols, wls};
use crate::{Accumulator, BlockRows, Ensemble, EnsembleError, Hooks, Predictions};
use phcf_core::{Integrator, OBSERVABLES, TimeGrid};
use phcf_theory::{continuous, integrator};
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

/// A step whose |error| is below this many standard errors is left out of the Monte-Carlo fit.
pub const MIN_ERROR_SE: f64 = 2.0;

/// The two weak quantities, in table order.
pub const QUANTITIES: [&str; 2] = ["speed_variance", "mean_speed_variance"];

/// One row of the study: one quantity at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// `speed_variance` (E[V(T)]) or `mean_speed_variance` (Var[p̄(T)]).
    pub quantity: &'static str,
    /// δt.
    pub dt: f64,
    /// T/δt.
    pub steps: u64,
    /// The replicas run.
    pub replicas: u64,
    /// The seed of this step.
    pub seed: u64,
    /// The replicas with a finite value at T.
    pub count: u64,
    /// The Monte-Carlo estimate.
    pub estimate: f64,
    /// Its standard error.
    pub std_error: f64,
    /// The exact value of the scheme at δt.
    pub scheme: f64,
    /// The continuous-time value.
    pub continuous: f64,
}

impl Row {
    /// The weak error, estimate − continuous.
    pub fn error(&self) -> f64 {
        self.estimate - self.continuous
    }
    /// The exact bias of the scheme, scheme − continuous.
    pub fn bias(&self) -> f64 {
        self.scheme - self.continuous
    }
    /// (estimate − scheme)/SE.
    pub fn z(&self) -> f64 {
        (self.estimate - self.scheme) / self.std_error
    }
    /// True when |error| < [`MIN_ERROR_SE`] SE: noise-dominated, left out of the Monte-Carlo
    /// fit.
    pub fn is_noise(&self) -> bool {
        self.error().abs() < MIN_ERROR_SE * self.std_error
    }
}

/// A fitted order: the slope p of log|e| on log δt and its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Order {
    /// p.
    pub order: f64,
    /// Its standard error (NaN when not defined).
    pub std_error: f64,
    /// The steps used.
    pub points: usize,
}

impl Order {
    const NONE: Order = Order { order: f64::NAN, std_error: f64::NAN, points: 0 };
}

/// The order of the exact biases: OLS of log|bias| on log δt; the SE is the residual standard
/// error of the slope (n − 2 degrees of freedom; NaN with two points). NaN when a bias is 0
/// (the scheme exact for the quantity).
pub fn scheme_order(rows: &[&Row]) -> Order {
    let scale = rows.iter().map(|r| r.continuous.abs()).fold(0.0, f64::max);
    if rows.len() < 2 || rows.iter().any(|r| r.bias().abs() <= 1e-12 * scale) {
        return Order::NONE;
    }
    let x: Vec<f64> = rows.iter().map(|r| r.dt.ln()).collect();
    let y: Vec<f64> = rows.iter().map(|r| r.bias().abs().ln()).collect();
    let f = ols(&x, &y);
    Order { order: f.slope, std_error: f.std_error, points: x.len() }
}

/// The Monte-Carlo order: WLS of log|error| on log δt with weights (error/SE)², over the steps
/// whose |error| ≥ [`MIN_ERROR_SE`] SE; and the same weighted fit to the exact biases of those
/// steps, the value the Monte-Carlo order estimates (by the delta method it is ≈ normal about
/// it with the returned SE; it differs from the exact OLS order when log|bias| is curved, since
/// the weights favour the coarse steps).
pub fn mc_order(rows: &[&Row]) -> (Order, f64) {
    let used: Vec<&&Row> = rows.iter().filter(|r| !r.is_noise()).collect();
    let x: Vec<f64> = used.iter().map(|r| r.dt.ln()).collect();
    let y: Vec<f64> = used.iter().map(|r| r.error().abs().ln()).collect();
    let w: Vec<f64> = used.iter().map(|r| (r.error() / r.std_error).powi(2)).collect();
    let f = wls(&x, &y, &w);
    let exact: Vec<f64> = used.iter().map(|r| r.bias().abs().ln()).collect();
    let p_exact = wls(&x, &exact, &w).slope;
    (Order { order: f.slope, std_error: f.std_error, points: used.len() }, p_exact)
}

/// The fits of one quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// The quantity.
    pub quantity: &'static str,
    /// From the exact scheme values (OLS).
    pub scheme: Order,
    /// From the Monte-Carlo estimates (WLS).
    pub mc: Order,
    /// The WLS of the Monte-Carlo fit applied to the exact biases: what `mc` estimates.
    pub scheme_weighted: f64,
}

/// The fits of every quantity of `rows`.
pub fn fits(rows: &[Row]) -> Vec<Fit> {
    QUANTITIES
        .iter()
        .map(|&q| {
            let mine: Vec<&Row> = rows.iter().filter(|r| r.quantity == q).collect();
            let (mc, scheme_weighted) = mc_order(&mine);
            Fit { quantity: q, scheme: scheme_order(&mine), mc, scheme_weighted }
        })
        .collect()
}

/// Sorts the rows in table order: by quantity ([`QUANTITIES`]), then from the coarsest step.
pub fn sort_rows(rows: &mut [Row]) {
    rows.sort_by(|a, b| {
        let qa = QUANTITIES.iter().position(|q| *q == a.quantity);
        let qb = QUANTITIES.iter().position(|q| *q == b.quantity);
        qa.cmp(&qb).then(b.dt.total_cmp(&a.dt))
    });
}

/// s² and its distribution-free standard error √((m₄ − s⁴(n−3)/(n−1))/n) of finite `xs`
/// (NaN with fewer than four).
pub fn sample_variance(xs: &[f64]) -> (f64, f64) {
    let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let n = xs.len() as f64;
    if xs.len() < 4 {
        return (f64::NAN, f64::NAN);
    }
    let m = xs.iter().sum::<f64>() / n;
    let m2 = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    let m4 = xs.iter().map(|x| (x - m).powi(4)).sum::<f64>() / n;
    let s2 = m2 * n / (n - 1.0);
    let var = (m4 - s2 * s2 * (n - 3.0) / (n - 1.0)) / n;
    (s2, var.max(0.0).sqrt())
}

/// The grid of one step: from 0 to T, recording only at 0 and T.
pub fn step_grid(dt: f64, t: f64) -> Result<TimeGrid, EnsembleError> {
    TimeGrid::new(dt, t, t).map_err(|_| {
        EnsembleError::Invalid(format!(
            "--dt {dt}: --time {t} must be a whole number (1 to 2^32 - 1) of steps of it"
        ))
    })
}

/// Checks that the study of `base` at the steps `dts` to the time `t` can be made: a linear
/// model (the weak error is measured against the exact theory, which only the linear model has;
/// a linearisation is not the δt → 0 limit of a nonlinear model), at least 4 replicas for the
/// standard errors, T > 0, at least two distinct steps each dividing T, an integrator with a δt
/// error, and one seed per step (and the exact sampler's) after `base.seed()`. The messages name
/// the scenario key or the flag (`--dt`, `--time`).
pub fn check(base: &Ensemble, t: f64, dts: &[f64]) -> Result<(), EnsembleError> {
    let bad = |m: String| Err(EnsembleError::Invalid(m));
    let model = &base.model();
    if !model.is_linear() {
        return bad(format!(
            "model.potential = {}, control.function = {}: phcf convergence needs the linear model \
             (quadratic potential, linear or no function)",
            model.potential().name(),
            model.control().function_name().unwrap_or("none")
        ));
    }
    if base.replicas() < 4 {
        return bad(format!(
            "ensemble.replicas = {}: must be >= 4 for standard errors",
            base.replicas()
        ));
    }
    if !(t.is_finite() && t > 0.0) {
        return bad(format!("--time {t}: must be finite and > 0"));
    }
    if dts.len() < 2 {
        return bad("--dt: give at least two steps for a fit, e.g. 0.1,0.05".into());
    }
    for (i, &dt) in dts.iter().enumerate() {
        if !(dt.is_finite() && dt > 0.0) {
            return bad(format!("--dt {dt}: must be finite and > 0"));
        }
        if dts[..i].contains(&dt) {
            return bad(format!("--dt {dt}: given twice"));
        }
        step_grid(dt, t)?;
    }
    if base.integrator() == Integrator::Exact {
        return bad("time.scheme = \"exact\": has no δt error to measure; phcf convergence takes \
             \"euler-maruyama\" or \"baoab\" (and --reference exact for the exact sampler)"
            .into());
    }
    if base.seed().checked_add(dts.len() as u64 + 1).is_none() {
        return bad(format!("ensemble.seed = {}: too large for one seed per step", base.seed()));
    }
    Ok(())
}

/// The `phcf.convergence.*` metadata of the study's file: the reference (`closed-form` or
/// `exact`), T, the steps, per quantity q the fitted orders (`phcf.convergence.<q>.order_scheme`,
/// `.order_scheme_se`, `.order_mc`, `.order_mc_se`, `.order_scheme_weighted`) and, against the
/// exact sampler's rows `exact`, its estimate, SE and seed and the order of the differences
/// (`.exact_estimate`, `.exact_std_error`, `.exact_seed`, `.order_vs_exact`,
/// `.order_vs_exact_se`).
pub fn metadata(
    rows: &[Row],
    fits: &[Fit],
    exact: Option<&[Row; 2]>,
    reference: &str,
    t: f64,
    dts: &[f64],
) -> BTreeMap<String, String> {
    let mut extra = BTreeMap::new();
    extra.insert("phcf.convergence.reference".to_string(), reference.to_string());
    if let Some(x) = exact {
        for (r, order) in x.iter().zip(exact_orders(rows, x)) {
            let key = |k: &str| format!("phcf.convergence.{}.{k}", r.quantity);
            extra.insert(key("exact_estimate"), r.estimate.to_string());
            extra.insert(key("exact_std_error"), r.std_error.to_string());
            extra.insert(key("exact_seed"), r.seed.to_string());
            extra.insert(key("order_vs_exact"), order.order.to_string());
            extra.insert(key("order_vs_exact_se"), order.std_error.to_string());
        }
    }
    extra.insert("phcf.convergence.time".to_string(), t.to_string());
    let dts: Vec<String> = dts.iter().map(|d| d.to_string()).collect();
    extra.insert("phcf.convergence.dt".to_string(), dts.join(","));
    for f in fits {
        let key = |k: &str| format!("phcf.convergence.{}.{k}", f.quantity);
        extra.insert(key("order_scheme"), f.scheme.order.to_string());
        extra.insert(key("order_scheme_se"), f.scheme.std_error.to_string());
        extra.insert(key("order_mc"), f.mc.order.to_string());
        extra.insert(key("order_mc_se"), f.mc.std_error.to_string());
        extra.insert(key("order_scheme_weighted"), f.scheme_weighted.to_string());
    }
    extra
}

fn index(name: &str) -> usize {
    OBSERVABLES.iter().position(|o| *o == name).expect("a known observable")
}

/// Runs the ensemble `base` (its model, start, collision gap and replicas) on `grid` (from 0 to
/// T, recording at 0 and T) with `seed` and `integrator`, on `threads` threads, and returns its
/// two rows. Under `Integrator::Exact` the ensemble takes one exact step from 0 to T (δt only
/// names the grid) and the rows' `scheme` column holds the continuous-time value it samples.
pub fn measure(
    base: &Ensemble,
    grid: TimeGrid,
    seed: u64,
    threads: usize,
    integrator: Integrator,
) -> Result<[Row; 2], EnsembleError> {
    let t = grid.horizon();
    let ens = base
        .clone()
        .with_grid(grid)
        .with_seed(seed)
        .with_stationary_from(t)
        .with_trajectories(0)
        .with_per_replica(true)
        .with_integrator(integrator);
    let pred = Predictions::new(&ens);
    let mut acc = Accumulator::new(&ens, &pred, 0..ens.blocks());
    let k = index("mean_speed");
    let mut pbar = Vec::with_capacity(ens.replicas() as usize);
    let mut sink = |rows: &BlockRows| -> Result<(), String> {
        pbar.extend(rows.replicas.iter().filter(|r| r.t > 0.0).map(|r| r.values[k]));
        Ok(())
    };
    let hooks = Hooks { progress: &|_| {}, cancel: &AtomicBool::new(false), rows: &mut sink };
    crate::run(&ens, &pred, threads, &mut acc, hooks)?;
    let p0 = ens.initial_speed().unwrap_or(ens.model().uniform_speed());
    let cont = continuous::moments(ens.model(), t, p0);
    let exact = integrator::transient(integrator, ens.model(), &grid, p0);
    let v = acc.at(1, index("speed_variance"));
    let (s2, s2_se) = sample_variance(&pbar);
    let row = |quantity, count, estimate, std_error, scheme, continuous| Row {
        quantity,
        dt: grid.dt(),
        steps: grid.steps(),
        replicas: ens.replicas(),
        seed,
        count,
        estimate,
        std_error,
        scheme,
        continuous,
    };
    Ok([
        row(
            QUANTITIES[0],
            v.count,
            v.mean(),
            v.std_error(),
            exact.speed_variance[1],
            cont.speed_variance(),
        ),
        row(
            QUANTITIES[1],
            pbar.iter().filter(|x| x.is_finite()).count() as u64,
            s2,
            s2_se,
            exact.mean_speed_variance[1],
            cont.mean_speed_variance,
        ),
    ])
}

/// What [`study`] reports as it goes, for a caller's progress lines and warnings.
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// The step δt is about to be measured.
    Step(f64),
    /// The step δt was measured: its two rows.
    Measured(f64, &'a [Row; 2]),
    /// The exact sampler is about to be measured.
    Exact,
}

/// The rows of a whole study, their fits, and the exact sampler's rows (with `--reference
/// exact`).
#[derive(Debug, Clone)]
pub struct Study {
    /// Every step's rows in table order ([`sort_rows`]).
    pub rows: Vec<Row>,
    /// The fits of each quantity ([`fits`]).
    pub fits: Vec<Fit>,
    /// The exact sampler's rows at T.
    pub exact: Option<[Row; 2]>,
}

/// The study of `base` (checked by [`check`]) to the time `t`: step i of `dts` (0-based, in
/// the order given) is measured under the ensemble's integrator with the seed `base.seed() + i`,
/// so the steps' estimates are independent as the weighted fit assumes; with `exact`, the
/// exact sampler too, at the finest step with the seed after the last step's. `progress` is
/// told of each step before and after it is measured, and of the exact sampler before.
pub fn study(
    base: &Ensemble,
    t: f64,
    dts: &[f64],
    threads: usize,
    exact: bool,
    progress: &mut dyn FnMut(Progress),
) -> Result<Study, EnsembleError> {
    let mut rows = Vec::new();
    for (i, &dt) in dts.iter().enumerate() {
        progress(Progress::Step(dt));
        let seed = base.seed() + i as u64;
        let pair = measure(base, step_grid(dt, t)?, seed, threads, base.integrator())?;
        progress(Progress::Measured(dt, &pair));
        rows.extend(pair);
    }
    sort_rows(&mut rows);
    let fits = fits(&rows);
    let exact = if exact {
        progress(Progress::Exact);
        let finest = dts.iter().copied().fold(f64::INFINITY, f64::min);
        let seed = base.seed() + dts.len() as u64;
        Some(measure(base, step_grid(finest, t)?, seed, threads, Integrator::Exact)?)
    } else {
        None
    };
    Ok(Study { rows, fits, exact })
}

/// The difference of a step's estimate to the exact sampler's, estimate − exact, and its
/// standard error √(SE² + SE_exact²) (independent seeds).
pub fn versus_exact(row: &Row, exact: &Row) -> (f64, f64) {
    (row.estimate - exact.estimate, row.std_error.hypot(exact.std_error))
}

/// Per quantity of `exact`, the weighted log-log fit of |estimate − exact| on δt (as
/// [`mc_order`]: weights (d/SE)², steps with |d| < [`MIN_ERROR_SE`] SE left out).
pub fn exact_orders(rows: &[Row], exact: &[Row; 2]) -> Vec<Order> {
    exact
        .iter()
        .map(|x| {
            let used: Vec<(f64, f64, f64)> = rows
                .iter()
                .filter(|r| r.quantity == x.quantity)
                .map(|r| {
                    let (d, se) = versus_exact(r, x);
                    (r.dt, d, se)
                })
                .filter(|(_, d, se)| d.abs() >= MIN_ERROR_SE * se)
                .collect();
            let lx: Vec<f64> = used.iter().map(|u| u.0.ln()).collect();
            let ly: Vec<f64> = used.iter().map(|u| u.1.abs().ln()).collect();
            let w: Vec<f64> = used.iter().map(|u| (u.1 / u.2).powi(2)).collect();
            let f = wls(&lx, &ly, &w);
            Order { order: f.slope, std_error: f.std_error, points: used.len() }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(dt: f64, estimate: f64, se: f64, scheme: f64) -> Row {
        Row {
            quantity: QUANTITIES[0],
            dt,
            steps: 1,
            replicas: 10,
            seed: 0,
            count: 10,
            estimate,
            std_error: se,
            scheme,
            continuous: 1.0,
        }
    }

    #[test]
    fn orders_of_first_order_errors() {
        // e = 2δt + 3δt²: the local log-log slope is 1 + 3δt/(2 + 3δt).
        let rows: Vec<Row> = [0.1, 0.05, 0.025, 0.0125]
            .iter()
            .map(|&d| row(d, 1.0 + 2.0 * d + 3.0 * d * d, 1e-4, 1.0 + 2.0 * d + 3.0 * d * d))
            .collect();
        let refs: Vec<&Row> = rows.iter().collect();
        let s = scheme_order(&refs);
        assert!(s.order > 1.0 && s.order < 1.1, "{s:?}");
        let (m, mw) = mc_order(&refs);
        assert!((m.order - mw).abs() < 1e-12, "estimates equal to the scheme: {m:?} {mw}");
        assert_eq!(m.points, 4);
        assert!(m.order > 1.0 && m.order < 1.1 && m.std_error > 0.0, "{m:?}");
        // A step within 2 SE of the continuous value is left out.
        let noisy =
            [row(0.1, 1.2, 0.01, 1.2), row(0.05, 1.1, 0.01, 1.1), row(0.025, 1.01, 0.01, 1.05)];
        let (m, _) = mc_order(&noisy.iter().collect::<Vec<_>>());
        assert_eq!(m.points, 2);
        // No bias at all: no exact order.
        let exact = [row(0.1, 1.0, 0.01, 1.0), row(0.05, 1.0, 0.01, 1.0)];
        assert!(scheme_order(&exact.iter().collect::<Vec<_>>()).order.is_nan());
    }

    #[test]
    fn sample_variance_standard_error_by_hand() {
        // 0, 0, 0, 4 repeated 250 times: mean 1, central values −1 (3×) and 3, so
        // m₂ = (3 + 9)/4 = 3, m₄ = (3 + 81)/4 = 21, s² = 3n/(n − 1) and
        // Var(s²) = (21 − s⁴(n − 3)/(n − 1))/n.
        let xs: Vec<f64> = (0..1000).map(|i| if i % 4 == 3 { 4.0 } else { 0.0 }).collect();
        let (s2, se) = sample_variance(&xs);
        let n = 1000.0f64;
        assert!((s2 - 3.0 * n / (n - 1.0)).abs() < 1e-12);
        let want = ((21.0 - s2 * s2 * (n - 3.0) / (n - 1.0)) / n).sqrt();
        assert!((se - want).abs() < 1e-12 && (se - (12.0f64 / n).sqrt()).abs() < 1e-3);
        assert!(sample_variance(&[1.0, 2.0]).0.is_nan());
    }
}
