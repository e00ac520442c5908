//! `phcf convergence`: the weak error of the scenario's scheme (`time.scheme`: the paper's by
//! default, or `baoab`), and its order.
//!
//! For each step δt_i of `--dt`, the scenario's ensemble is run from its uniform start to the
//! fixed time T (`--time`, default the scenario's horizon), and two weak quantities are
//! estimated with their Monte-Carlo standard errors:
//!
//! - `speed_variance`: E[V(T)], the mean across replicas of V = (1/(N−1)) Σ (p_n − p̄)², with
//!   SE s/√R;
//! - `mean_speed_variance`: Var[p̄(T)], the unbiased sample variance s² of p̄(T) across
//!   replicas, with the distribution-free SE √((m₄ − s⁴(R−3)/(R−1))/R) from the fourth central
//!   moment m₄.
//!
//! Beside each estimate: the exact value of the scheme at that δt (phcf-theory's
//! `scheme_transient`, or `baoab_transient` for `time.scheme = "baoab"`, what the simulation estimates without bias), the continuous-time value
//! (`continuous_moments`, the limit δt → 0), and the weak error = estimate − continuous (its SE
//! is the estimate's). The bias = scheme − continuous is the error without Monte-Carlo noise.
//!
//! # The fitted weak order
//! The weak error behaves as |e(δt)| ≈ C δt^p; two fits of log|e| = log C + p log δt are
//! reported for each quantity:
//!
//! - **scheme (exact)**: ordinary least squares on the exact biases |scheme − continuous|,
//!   free of Monte-Carlo noise. This is the order of the scheme's bias over the given steps;
//!   its "± " is the residual standard error of the slope (the curvature of log|e| from the
//!   higher-order terms, deterministic), NaN with two steps.
//! - **Monte Carlo**: weighted least squares on the estimated |errors| with the weights
//!   w_i = (e_i/SE_i)², the inverse delta-method variances of log|e_i|; its "± " is the
//!   standard error 1/√(Σ w_i (x_i − x̄_w)²) of the slope, x = log δt. The delta method needs
//!   |e_i| ≫ SE_i: a step whose |error| is below 2 SE is left out of this fit (marked `*`), and
//!   the fit is NaN with fewer than two steps left. Then more replicas, a larger T or larger
//!   steps are needed. Beside it, the same weighted fit applied to the exact biases: that is
//!   what the Monte-Carlo order estimates (within its SE); it exceeds the OLS order when the
//!   O(δt²) term curves log|e|, because the weights favour the coarse steps.
//!
//! A quantity the scheme computes exactly (Var[p̄] without control: the drift telescopes and
//! Var[p̄(kδt)] = σ²kδt/N for every δt; under BAOAB p̄ is the exact OU process for every
//! control) has no bias; its exact fit is NaN.
//!
//! Step i (0-based, in the order given) uses the seed S + i, so the estimates of different
//! steps are independent, as the weighted fit assumes.
//!
//! The table is printed and written to `convergence.parquet` in `--out` (default
//! `runs/<name>-convergence`, so that a later `phcf run` into `runs/<name>` does not remove
//! it), replaced atomically. Columns: `quantity, dt, steps, replicas, seed, count, estimate,
//! std_error, scheme, continuous, error, bias, z` with z = (estimate − scheme)/SE (≈ N(0, 1)
//! when the simulation is right). The file carries the run metadata (`phcf.scenario` is the
//! resolved scenario before `--dt` and `--time`) plus `phcf.convergence.time`,
//! `phcf.convergence.dt` and, per quantity q, `phcf.convergence.<q>.order_scheme`,
//! `.order_scheme_se`, `.order_mc`, `.order_mc_se` and `.order_scheme_weighted`.

use crate::fail::{Fail, bad_input};
use phcf_core::{Integrator, OBSERVABLES, TimeGrid};
use phcf_ensemble::{Accumulator, BlockRows, Ensemble, Hooks, Predictions};
use phcf_output::{Column, Metadata, Table, write_table};
use phcf_scenario::Scenario;
use phcf_theory::{continuous_moments, transient_of};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// The name of the output file.
pub const CONVERGENCE_FILE: &str = "convergence.parquet";

/// A step whose |error| is below this many standard errors is left out of the Monte-Carlo fit.
pub const MIN_ERROR_SE: f64 = 2.0;

/// The arguments of `phcf convergence`.
#[derive(clap::Args)]
pub struct ConvergenceArgs {
    #[command(flatten)]
    pub scenario: crate::scenario_args::ScenarioArgs,
    /// The steps δt, comma-separated (at least two, distinct, each dividing --time).
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.05,0.025,0.0125")]
    pub dt: Vec<f64>,
    /// Override `ensemble.replicas` (at least 2).
    #[arg(long)]
    pub replicas: Option<u64>,
    /// Override `ensemble.seed` (step i uses seed + i).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The time T of the estimates (default: the scenario's horizon).
    #[arg(long)]
    pub time: Option<f64>,
    /// The output folder (default `runs/<name>-convergence`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// The reference of the weak error: `closed-form` (phcf-theory's continuous-time moments,
    /// always shown) or `exact` (also an ensemble of the exact sampler, `time.scheme =
    /// "exact"`, at T, and each step's difference to it beside the closed-form error).
    #[arg(long, default_value = "closed-form", value_parser = ["closed-form", "exact"])]
    pub reference: String,
}

/// The two weak quantities, in table order.
pub const QUANTITIES: [&str; 2] = ["speed_variance", "mean_speed_variance"];

/// One row of the table: one quantity at one step.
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

/// The weighted least-squares slope of y on x with weights w, and its standard error
/// 1/√(Σ w (x − x̄_w)²) when the weights are inverse variances. NaN with fewer than two points.
pub fn weighted_slope(x: &[f64], y: &[f64], w: &[f64]) -> (f64, f64) {
    if x.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let sw: f64 = w.iter().sum();
    let xm = x.iter().zip(w).map(|(x, w)| x * w).sum::<f64>() / sw;
    let ym = y.iter().zip(w).map(|(y, w)| y * w).sum::<f64>() / sw;
    let sxx: f64 = x.iter().zip(w).map(|(x, w)| w * (x - xm) * (x - xm)).sum();
    let sxy: f64 = x.iter().zip(y).zip(w).map(|((x, y), w)| w * (x - xm) * (y - ym)).sum();
    (sxy / sxx, 1.0 / sxx.sqrt())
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
    let w = vec![1.0; x.len()];
    let (p, _) = weighted_slope(&x, &y, &w);
    let n = x.len() as f64;
    let xm = x.iter().sum::<f64>() / n;
    let ym = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|x| (x - xm) * (x - xm)).sum();
    let rss: f64 = x.iter().zip(&y).map(|(x, y)| (y - ym - p * (x - xm)).powi(2)).sum();
    let se = if x.len() > 2 { (rss / (n - 2.0) / sxx).sqrt() } else { f64::NAN };
    Order { order: p, std_error: se, points: x.len() }
}

/// The Monte-Carlo order: WLS of log|error| on log δt with weights (error/SE)², over the steps
/// whose |error| ≥ [`MIN_ERROR_SE`] SE; and the same weighted fit to the exact biases of those
/// steps, the value the Monte-Carlo order estimates (by the delta method it is ≈ normal about
/// it with the returned SE; it differs from the exact OLS order when log|bias| is curved, since
/// the weights favour the coarse steps).
pub fn mc_order(rows: &[&Row]) -> (Order, f64) {
    let used: Vec<&&Row> =
        rows.iter().filter(|r| r.error().abs() >= MIN_ERROR_SE * r.std_error).collect();
    let x: Vec<f64> = used.iter().map(|r| r.dt.ln()).collect();
    let y: Vec<f64> = used.iter().map(|r| r.error().abs().ln()).collect();
    let w: Vec<f64> = used.iter().map(|r| (r.error() / r.std_error).powi(2)).collect();
    let (p, se) = weighted_slope(&x, &y, &w);
    let exact: Vec<f64> = used.iter().map(|r| r.bias().abs().ln()).collect();
    let (p_exact, _) = weighted_slope(&x, &exact, &w);
    (Order { order: p, std_error: se, points: used.len() }, p_exact)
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

/// s² and its distribution-free standard error √((m₄ − s⁴(n−3)/(n−1))/n) of finite `xs`.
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

fn index(name: &str) -> usize {
    OBSERVABLES.iter().position(|o| *o == name).expect("a known observable")
}

/// The grid of one step: from 0 to T, recording only at 0 and T.
fn grid(dt: f64, t: f64) -> Result<TimeGrid, Fail> {
    TimeGrid::new(dt, t, t).map_err(|_| {
        bad_input(format!(
            "--dt {dt}: --time {t} must be a whole number (1 to 2^32 - 1) of steps of it"
        ))
    })
}

/// Runs the ensemble of `s` at step `dt` to time `t` and returns its two rows.
/// Under `Integrator::Exact` the ensemble takes one exact step from 0 to T (δt only names the
/// grid) and the rows' `scheme` column holds the continuous-time value it samples.
fn measure(
    s: &Scenario,
    (dt, t): (f64, f64),
    seed: u64,
    threads: usize,
    integrator: Integrator,
) -> Result<[Row; 2], Fail> {
    let grid = grid(dt, t)?;
    let ens = Ensemble {
        model: s.model,
        grid,
        initial_speed: s.initial_speed,
        perturbation: s.perturbation,
        collision_gap: s.collision_gap,
        seed,
        replicas: s.replicas,
        stationary_from: t,
        trajectories: 0,
        per_replica: true,
        scheme: integrator,
    };
    let pred = Predictions::new(&ens);
    let mut acc = Accumulator::new(&ens, &pred, 0..ens.blocks());
    let k = index("mean_speed");
    let mut pbar = Vec::with_capacity(s.replicas as usize);
    let mut sink = |rows: &BlockRows| -> Result<(), String> {
        pbar.extend(rows.replicas.iter().filter(|r| r.t > 0.0).map(|r| r.values[k]));
        Ok(())
    };
    let hooks = Hooks { progress: &|_| {}, cancel: &AtomicBool::new(false), rows: &mut sink };
    phcf_ensemble::run(&ens, &pred, threads, &mut acc, hooks)
        .map_err(|e| Fail::Run(e.to_string()))?;
    let p0 = s.initial_speed.unwrap_or(s.model.uniform_speed());
    let cont = continuous_moments(&s.model, t, p0);
    let exact = transient_of(integrator, &s.model, &grid, p0);
    let v = acc.at(1, index("speed_variance"));
    let (s2, s2_se) = sample_variance(&pbar);
    let row = |quantity, count, estimate, std_error, scheme, continuous| Row {
        quantity,
        dt,
        steps: grid.steps(),
        replicas: s.replicas,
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

/// The table of `convergence.parquet`.
pub fn table(rows: &[Row]) -> Table {
    let f = |g: &dyn Fn(&Row) -> f64| Column::F64(rows.iter().map(g).collect());
    let u = |g: &dyn Fn(&Row) -> u64| Column::U64(rows.iter().map(g).collect());
    Table::new()
        .with("quantity", Column::Utf8(rows.iter().map(|r| r.quantity.to_string()).collect()))
        .with("dt", f(&|r| r.dt))
        .with("steps", u(&|r| r.steps))
        .with("replicas", u(&|r| r.replicas))
        .with("seed", u(&|r| r.seed))
        .with("count", u(&|r| r.count))
        .with("estimate", f(&|r| r.estimate))
        .with("std_error", f(&|r| r.std_error))
        .with("scheme", f(&|r| r.scheme))
        .with("continuous", f(&|r| r.continuous))
        .with("error", f(&|r| r.error()))
        .with("bias", f(&|r| r.bias()))
        .with("z", f(&|r| r.z()))
}

fn print(s: &Scenario, t: f64, rows: &[Row], fits: &[Fit], path: &std::path::Path) {
    println!(
        "{}: weak error at T = {t}, {} replicas per step, seeds {}..",
        s.name, s.replicas, s.seed
    );
    println!(
        "{:<20} {:>8} {:>28} {:>14} {:>14} {:>24} {:>7}",
        "quantity", "dt", "estimate ± SE", "scheme", "continuous", "error ± SE", "z"
    );
    for r in rows {
        let mark = if r.error().abs() < MIN_ERROR_SE * r.std_error { "*" } else { " " };
        println!(
            "{:<20} {:>8} {:>14.6e} ± {:<11.3e} {:>14.6e} {:>14.6e} {:>11.3e} ± {:<9.2e}{mark} {:>6.2}",
            r.quantity,
            r.dt,
            r.estimate,
            r.std_error,
            r.scheme,
            r.continuous,
            r.error(),
            r.std_error,
            r.z()
        );
    }
    println!("\nweak order p of |error| ≈ C δt^p (log-log least squares):");
    for f in fits {
        let scheme = if f.scheme.points == 0 {
            "exact for this quantity (no bias)".to_string()
        } else {
            format!("p = {:.4} ± {:.4}", f.scheme.order, f.scheme.std_error)
        };
        let mc = if f.mc.points < 2 {
            format!("none ({} steps with |error| ≥ {MIN_ERROR_SE} SE)", f.mc.points)
        } else {
            format!(
                "p = {:.4} ± {:.4} ({} steps; the same weighted fit to the exact biases: {:.4})",
                f.mc.order, f.mc.std_error, f.mc.points, f.scheme_weighted
            )
        };
        println!("  {:<20} scheme (exact values, no Monte-Carlo noise): {scheme}", f.quantity);
        println!("  {:<20} Monte Carlo (estimates, SE of the slope):     {mc}", "");
    }
    if rows.iter().any(|r| r.error().abs() < MIN_ERROR_SE * r.std_error) {
        println!(
            "  * |error| < {MIN_ERROR_SE} SE: noise-dominated, left out of the Monte-Carlo fit"
        );
    }
    println!("\nwrote {}", path.display());
}

/// Measures the weak error at every step, prints the table and the fitted orders, and writes
/// `convergence.parquet`.
pub fn convergence(args: ConvergenceArgs) -> Result<(), Fail> {
    let mut sets = Vec::new();
    sets.extend(args.replicas.map(|r| format!("ensemble.replicas={r}")));
    sets.extend(args.seed.map(|s| format!("ensemble.seed={s}")));
    let s = args.scenario.load(&sets)?;
    let threads = match args.threads {
        Some(0) => return Err(bad_input("--threads 0: must be >= 1")),
        Some(t) => t,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if !s.model.is_linear() {
        // The weak error is measured against the exact theory, which only the linear model has
        // (a linearisation is not the δt → 0 limit of a nonlinear model).
        return Err(bad_input(format!(
            "model.potential = {}, control.function = {}: phcf convergence needs the linear model \
             (quadratic potential, linear or no function)",
            s.model.potential().name(),
            s.model.control().function_name().unwrap_or("none")
        )));
    }
    if s.replicas < 4 {
        return Err(bad_input(format!(
            "ensemble.replicas = {}: must be >= 4 for standard errors",
            s.replicas
        )));
    }
    let t = args.time.unwrap_or(s.grid.horizon());
    if !(t.is_finite() && t > 0.0) {
        return Err(bad_input(format!("--time {t}: must be finite and > 0")));
    }
    if args.dt.len() < 2 {
        return Err(bad_input("--dt: give at least two steps for a fit, e.g. 0.1,0.05"));
    }
    for (i, &dt) in args.dt.iter().enumerate() {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad_input(format!("--dt {dt}: must be finite and > 0")));
        }
        if args.dt[..i].contains(&dt) {
            return Err(bad_input(format!("--dt {dt}: given twice")));
        }
        grid(dt, t)?;
    }
    if s.scheme == Integrator::Exact {
        return Err(bad_input(
            "time.scheme = \"exact\": has no δt error to measure; phcf convergence takes \
             \"euler-maruyama\" or \"baoab\" (and --reference exact for the exact sampler)",
        ));
    }
    let seed_end = s.seed.checked_add(args.dt.len() as u64 + 1);
    if seed_end.is_none() {
        return Err(bad_input(format!(
            "ensemble.seed = {}: too large for one seed per step",
            s.seed
        )));
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-convergence", s.name)));
    if dir.is_file() {
        return Err(bad_input(format!("--out {}: is a file, not a folder", dir.display())));
    }
    let mut rows = Vec::new();
    let tty = std::io::stderr().is_terminal();
    for (i, &dt) in args.dt.iter().enumerate() {
        if tty {
            eprintln!("δt = {dt}: {} replicas × {} steps …", s.replicas, (t / dt).round());
        }
        let pair = measure(&s, (dt, t), s.seed + i as u64, threads, s.scheme)?;
        if pair[0].count < s.replicas {
            eprintln!(
                "warning: δt = {dt}: {} of {} replicas diverged before T = {t}; the estimates \
                 use the others",
                s.replicas - pair[0].count,
                s.replicas
            );
        }
        rows.extend(pair);
    }
    rows.sort_by(|a, b| {
        let qa = QUANTITIES.iter().position(|q| *q == a.quantity);
        let qb = QUANTITIES.iter().position(|q| *q == b.quantity);
        qa.cmp(&qb).then(b.dt.total_cmp(&a.dt))
    });
    let fits = fits(&rows);
    let reference = if args.reference == "exact" {
        if tty {
            eprintln!("exact sampler: {} replicas, one exact step to T = {t} …", s.replicas);
        }
        let finest = args.dt.iter().copied().fold(f64::INFINITY, f64::min);
        let seed = s.seed + args.dt.len() as u64;
        Some(measure(&s, (finest, t), seed, threads, Integrator::Exact)?)
    } else {
        None
    };
    let mut extra = BTreeMap::new();
    extra.insert("phcf.convergence.reference".to_string(), args.reference.clone());
    if let Some(x) = &reference {
        for (r, order) in x.iter().zip(exact_orders(&rows, x)) {
            let key = |k: &str| format!("phcf.convergence.{}.{k}", r.quantity);
            extra.insert(key("exact_estimate"), r.estimate.to_string());
            extra.insert(key("exact_std_error"), r.std_error.to_string());
            extra.insert(key("exact_seed"), r.seed.to_string());
            extra.insert(key("order_vs_exact"), order.order.to_string());
            extra.insert(key("order_vs_exact_se"), order.std_error.to_string());
        }
    }
    extra.insert("phcf.convergence.time".to_string(), t.to_string());
    let dts: Vec<String> = args.dt.iter().map(|d| d.to_string()).collect();
    extra.insert("phcf.convergence.dt".to_string(), dts.join(","));
    for f in &fits {
        let key = |k: &str| format!("phcf.convergence.{}.{k}", f.quantity);
        extra.insert(key("order_scheme"), f.scheme.order.to_string());
        extra.insert(key("order_scheme_se"), f.scheme.std_error.to_string());
        extra.insert(key("order_mc"), f.mc.order.to_string());
        extra.insert(key("order_mc_se"), f.mc.std_error.to_string());
        extra.insert(key("order_scheme_weighted"), f.scheme_weighted.to_string());
    }
    let meta = Metadata {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scenario: s.resolved.clone(),
        seed: s.seed,
        replicas: s.replicas,
        shard: "0/1".to_string(),
        extra,
    };
    std::fs::create_dir_all(&dir)
        .map_err(|e| bad_input(format!("--out {}: cannot create it: {e}", dir.display())))?;
    let path = dir.join(CONVERGENCE_FILE);
    write_table(&path, &table(&rows), &meta).map_err(|e| Fail::Io(e.to_string()))?;
    print(&s, t, &rows, &fits, &path);
    if let Some(x) = &reference {
        print_exact(&rows, x);
    }
    Ok(())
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
            let (order, std_error) = weighted_slope(&lx, &ly, &w);
            Order { order, std_error, points: used.len() }
        })
        .collect()
}

fn print_exact(rows: &[Row], exact: &[Row; 2]) {
    println!(
        "
reference: the exact sampler (time.scheme = \"exact\", seed {}):",
        exact[0].seed
    );
    println!(
        "{:<20} {:>8} {:>28} {:>24} {:>24}",
        "quantity", "dt", "exact sampler ± SE", "estimate − exact ± SE", "closed-form error"
    );
    for x in exact {
        for r in rows.iter().filter(|r| r.quantity == x.quantity) {
            let (d, se) = versus_exact(r, x);
            let mark = if d.abs() < MIN_ERROR_SE * se { "*" } else { " " };
            println!(
                "{:<20} {:>8} {:>14.6e} ± {:<11.3e} {:>11.3e} ± {:<9.2e}{mark} {:>11.3e} ± {:<9.2e}",
                r.quantity,
                r.dt,
                x.estimate,
                x.std_error,
                d,
                se,
                r.error(),
                r.std_error
            );
        }
        println!(
            "{:<20} {:>8} closed form (continuous time) {:.6e}: exact sampler z = {:.2}",
            "",
            "",
            x.continuous,
            (x.estimate - x.continuous) / x.std_error
        );
    }
    for (x, o) in exact.iter().zip(exact_orders(rows, exact)) {
        let order = if o.points < 2 {
            format!("none ({} steps with |difference| ≥ {MIN_ERROR_SE} SE)", o.points)
        } else {
            format!("p = {:.4} ± {:.4} ({} steps)", o.order, o.std_error, o.points)
        };
        println!("  {:<20} order of |estimate − exact sampler|: {order}", x.quantity);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_slope_of_an_exact_power_law_and_its_standard_error() {
        let x: Vec<f64> = [0.1f64, 0.05, 0.025].iter().map(|d| d.ln()).collect();
        let y: Vec<f64> = x.iter().map(|x| 3.0 + 1.5 * x).collect();
        let (p, se) = weighted_slope(&x, &y, &[1.0, 4.0, 1.0]);
        assert!((p - 1.5).abs() < 1e-12);
        // x̄_w = x₁ (the points are symmetric about it in log space); Σw(x − x̄)² = 2 ln²2.
        let want = 1.0 / (2.0 * 2f64.ln().powi(2)).sqrt();
        assert!((se - want).abs() < 1e-12, "{se} vs {want}");
        assert!(weighted_slope(&x[..1], &y[..1], &[1.0]).0.is_nan());
    }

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
