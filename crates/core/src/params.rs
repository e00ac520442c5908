//! Validated parameters of the model (seed, section 2) and of the time grid.

use crate::error::{ErrorKind, ParamError, check};
use crate::functions::{Kink, Potential, SpeedFunction, check_contact};

/// The control port of Eq. (ModMicro): the term γ (u_n − p_n).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// Uncontrolled: γ = 0 (seed, section 3.1).
    None,
    /// Open loop: u_n ≡ x (seed, section 3.2).
    OpenLoop {
        /// γ, the relaxation rate (> 0).
        gamma: f64,
        /// x, the control speed (finite).
        speed: f64,
    },
    /// Closed loop: u_n = f(Δq_n) = (Δq_n − ℓ)/T (seed, section 3.3).
    ClosedLoop {
        /// γ, the relaxation rate (> 0).
        gamma: f64,
        /// T, the time gap (> 0).
        time_gap: f64,
        /// ℓ, the vehicle length (≥ 0).
        vehicle_length: f64,
    },
    /// Closed loop with a nonlinear optimal-velocity function: u_n = V(Δq_n) (DESIGN.md, "The
    /// general model class"; scenario `control.kind = "closed-loop"` with `control.function`).
    Feedback {
        /// γ, the relaxation rate (> 0).
        gamma: f64,
        /// V, the optimal-velocity function.
        function: SpeedFunction,
    },
}

impl Control {
    /// The open-loop control, validated: γ > 0, x finite.
    pub fn open_loop(gamma: f64, speed: f64) -> Result<Self, ParamError> {
        let gamma = check("control.gamma (γ)", gamma, "> 0 for open-loop control", |g| g > 0.0)?;
        let speed = check("control.speed (x)", speed, "a real number", |_| true)?;
        Ok(Control::OpenLoop { gamma, speed })
    }

    /// The closed-loop control, validated: γ > 0, T > 0, ℓ ≥ 0.
    pub fn closed_loop(gamma: f64, time_gap: f64, vehicle_length: f64) -> Result<Self, ParamError> {
        let gamma = check("control.gamma (γ)", gamma, "> 0 for closed-loop control", |g| g > 0.0)?;
        let time_gap = check("control.time_gap (T)", time_gap, "> 0", |t| t > 0.0)?;
        let vehicle_length =
            check("control.vehicle_length (ℓ)", vehicle_length, ">= 0", |l| l >= 0.0)?;
        Ok(Control::ClosedLoop { gamma, time_gap, vehicle_length })
    }

    /// The closed loop with a nonlinear function V, validated: γ > 0 (V by its constructor).
    pub fn feedback(gamma: f64, function: SpeedFunction) -> Result<Self, ParamError> {
        let gamma = check("control.gamma (γ)", gamma, "> 0 for closed-loop control", |g| g > 0.0)?;
        Ok(Control::Feedback { gamma, function })
    }

    /// γ, the relaxation rate (0 without control).
    pub fn gamma(&self) -> f64 {
        match *self {
            Control::None => 0.0,
            Control::OpenLoop { gamma, .. }
            | Control::ClosedLoop { gamma, .. }
            | Control::Feedback { gamma, .. } => gamma,
        }
    }

    /// The affine part (c0, c_gap) of the control term C = c0 + c_gap Δq_n − γ p_n (see
    /// [`Drift`]): `none` (0, 0), `open-loop` (γx, 0), `closed-loop` (−γℓ/T, γ/T), and (0, 0)
    /// for a nonlinear V (whose kernel adds γV(Δq_n)).
    pub(crate) fn affine(&self) -> (f64, f64) {
        match *self {
            Control::None => (0.0, 0.0),
            Control::OpenLoop { gamma, speed } => (gamma * speed, 0.0),
            Control::ClosedLoop { gamma, time_gap, vehicle_length } => {
                (-gamma * vehicle_length / time_gap, gamma / time_gap)
            }
            Control::Feedback { .. } => (0.0, 0.0),
        }
    }

    /// The scenario name of the control kind: `none`, `open-loop` or `closed-loop`.
    pub fn kind(&self) -> &'static str {
        match self {
            Control::None => "none",
            Control::OpenLoop { .. } => "open-loop",
            Control::ClosedLoop { .. } | Control::Feedback { .. } => "closed-loop",
        }
    }

    /// The scenario name of the closed loop's function (`linear`, `bando`, `saturated`), or
    /// `None` for the other kinds.
    pub fn function_name(&self) -> Option<&'static str> {
        match self {
            Control::None | Control::OpenLoop { .. } => None,
            Control::ClosedLoop { .. } => Some("linear"),
            Control::Feedback { function, .. } => Some(function.name()),
        }
    }
}

/// The model of Eq. (ModMicro) on a ring, validated: U(x) = (αx)²/2 by default (the paper's),
/// or another [`Potential`]; the control of [`Control`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    vehicles: usize,
    length: f64,
    alpha: f64,
    beta: f64,
    sigma: f64,
    control: Control,
    potential: Potential,
}

/// The coefficients of the drift, affine in (Δq, p) for every control:
/// a_n = c0 + c_gap Δq_n − γ p_n + β (p_{n+1} − 2 p_n + p_{n−1}) + α² (Δq_n − Δq_{n−1}).
///
/// `none`: c0 = c_gap = γ = 0; `open-loop`: c0 = γx, c_gap = 0;
/// `closed-loop`: c0 = −γℓ/T, c_gap = γ/T. For a model that is not linear
/// ([`Model::is_linear`]) these are only the affine part (`feedback`: c0 = c_gap = 0): the
/// kernel adds γV(Δq_n) and the barrier's −κ/(Δq_n − d) + κ/(Δq_{n−1} − d).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drift {
    /// The constant term c0.
    pub c0: f64,
    /// The coefficient of the own gap from the control, c_gap.
    pub c_gap: f64,
    /// γ.
    pub gamma: f64,
    /// β.
    pub beta: f64,
    /// α².
    pub alpha2: f64,
}

impl Model {
    /// Validates N ≥ 2, L > 0, α ≥ 0, β ≥ 0, σ ≥ 0 (all finite); `control` is validated by its
    /// own constructors.
    pub fn new(
        vehicles: usize,
        length: f64,
        alpha: f64,
        beta: f64,
        sigma: f64,
        control: Control,
    ) -> Result<Self, ParamError> {
        if vehicles < 2 {
            return Err(ParamError::new(
                ErrorKind::OutOfRange,
                "road.vehicles (N)",
                vehicles,
                "an integer >= 2",
            ));
        }
        let length = check("road.length (L)", length, "> 0", |l| l > 0.0)?;
        let alpha = check("model.alpha (α)", alpha, ">= 0", |a| a >= 0.0)?;
        let beta = check("model.beta (β)", beta, ">= 0", |b| b >= 0.0)?;
        let sigma = check("model.sigma (σ)", sigma, ">= 0", |s| s >= 0.0)?;
        Ok(Model { vehicles, length, alpha, beta, sigma, control, potential: Potential::Quadratic })
    }

    /// The same model with the potential U, validated against L/N (0 ≤ d < L/N).
    pub fn with_potential(mut self, potential: Potential) -> Result<Self, ParamError> {
        check_contact(&potential, self.mean_gap())?;
        self.potential = potential;
        Ok(self)
    }

    /// The potential U.
    pub fn potential(&self) -> Potential {
        self.potential
    }

    /// Whether the model is the paper's linear one: the quadratic potential and a control that
    /// is none, open-loop or the linear closed loop (an Ornstein–Uhlenbeck process).
    pub fn is_linear(&self) -> bool {
        self.potential == Potential::Quadratic && !matches!(self.control, Control::Feedback { .. })
    }

    /// The linearisation at the uniform flow (gaps h* = L/N, speeds [`Model::uniform_speed`]):
    /// the linear model with α² → U''(h*) and, for a nonlinear closed loop, 1/T → V'(h*) and
    /// ℓ = h* − V(h*)/V'(h*) (so that the uniform-flow speed is V(h*)), or the open loop
    /// u ≡ V(h*) where V'(h*) = 0. A linear model is its own linearisation. Where V has no
    /// derivative at h* (a kink of the saturated function) there is none.
    ///
    /// The linear model may have ℓ < 0: it is an affine law, not a physical vehicle length.
    pub fn linearised(&self) -> Result<Model, Kink> {
        if self.is_linear() {
            return Ok(*self);
        }
        let h = self.mean_gap();
        let alpha = self.potential.second_derivative(self.alpha * self.alpha, h).sqrt();
        let control = match self.control {
            Control::Feedback { gamma, function } => {
                let slope = function.derivative(h)?;
                let speed = function.value(h);
                if slope > 0.0 {
                    let time_gap = 1.0 / slope;
                    Control::ClosedLoop { gamma, time_gap, vehicle_length: h - speed * time_gap }
                } else {
                    Control::OpenLoop { gamma, speed }
                }
            }
            other => other,
        };
        Ok(Model { alpha, control, potential: Potential::Quadratic, ..*self })
    }

    /// N, the number of vehicles.
    pub fn vehicles(&self) -> usize {
        self.vehicles
    }
    /// L, the length of the ring.
    pub fn length(&self) -> f64 {
        self.length
    }
    /// α, the strength of the potential U(x) = (αx)²/2.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// β, the speed-alignment rate.
    pub fn beta(&self) -> f64 {
        self.beta
    }
    /// σ, the noise volatility.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }
    /// The control port.
    pub fn control(&self) -> Control {
        self.control
    }
    /// γ (0 without control).
    pub fn gamma(&self) -> f64 {
        self.control.gamma()
    }
    /// L/N, the gap of the uniform flow.
    pub fn mean_gap(&self) -> f64 {
        self.length / self.vehicles as f64
    }

    /// The speed of the uniform flow: x (open loop), (L/N − ℓ)/T (closed loop), V(L/N)
    /// (nonlinear closed loop), 0 (none).
    pub fn uniform_speed(&self) -> f64 {
        match self.control {
            Control::None => 0.0,
            Control::OpenLoop { speed, .. } => speed,
            Control::ClosedLoop { time_gap, vehicle_length, .. } => {
                (self.mean_gap() - vehicle_length) / time_gap
            }
            Control::Feedback { function, .. } => function.value(self.mean_gap()),
        }
    }

    /// The default of `analysis.collision_gap`: the gap below which two vehicles have
    /// collided. ℓ for the closed loop with the linear or the saturated function (the
    /// vehicle length), d for the log barrier (the contact distance), 0 otherwise.
    pub fn default_collision_gap(&self) -> f64 {
        match (self.potential, self.control) {
            (Potential::LogBarrier { contact, .. }, _) => contact,
            (_, Control::ClosedLoop { vehicle_length, .. })
            | (
                _,
                Control::Feedback {
                    function: SpeedFunction::Saturated { vehicle_length, .. }, ..
                },
            ) => vehicle_length,
            _ => 0.0,
        }
    }

    /// The drift coefficients of the hot loop.
    pub fn drift(&self) -> Drift {
        let (c0, c_gap) = self.control.affine();
        Drift { c0, c_gap, gamma: self.gamma(), beta: self.beta, alpha2: self.alpha * self.alpha }
    }
}

/// The integrator of a run (scenario key `time.scheme`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// `euler-maruyama`: the paper's scheme, explicit Euler–Maruyama for the speeds, then the
    /// positions with the new speeds (seed, section 4). The default.
    #[default]
    EulerMaruyama,
    /// `exact`: the exact Gaussian transition of the linear model over each record interval
    /// (one step per record, the law of the continuous-time model; [`crate::ExactStep`]).
    /// Only for a linear model ([`Model::is_linear`]).
    Exact,
    /// `baoab`: the weak-order-2 splitting B A O A B of [`crate::Baoab`] (half kicks by the
    /// forces, half drifts of the gaps, the exact Ornstein–Uhlenbeck step of the friction).
    Baoab,
}

impl Integrator {
    /// Every integrator, in the order of the scenario's allowed values.
    pub const ALL: [Integrator; 3] =
        [Integrator::EulerMaruyama, Integrator::Exact, Integrator::Baoab];

    /// The scenario name of the integrator.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::EulerMaruyama => "euler-maruyama",
            Integrator::Exact => "exact",
            Integrator::Baoab => "baoab",
        }
    }

    /// Checks that the integrator can run `model`: `exact` needs a linear model (the
    /// quadratic potential and a linear control); the error names the key `time.scheme`.
    pub fn check(&self, model: &Model) -> Result<(), ParamError> {
        if *self == Integrator::Exact && !model.is_linear() {
            return Err(ParamError::new(
                ErrorKind::OutOfRange,
                "time.scheme",
                "\"exact\"",
                "\"euler-maruyama\" or \"baoab\" for this model (\"exact\" needs the quadratic \
                 potential and a linear control)",
            ));
        }
        Ok(())
    }
}

/// How the theory computes a scheme's exact transient moments between record times
/// (`analysis.transient`).
///
/// The mean and covariance of the linear model's scheme follow P_j⁺ = M_j P_j M_j* + Q_j for
/// each Fourier mode j (seed, section 3). Step by step that is O(N/2) per step, as many
/// operations per step as one replica's simulation on a long ring; from record to record with
/// the S-step maps M_j^S and Q_j^(S) = Σ_{i<S} M_j^i Q_j M_j^{i*} (S steps a record) it is
/// O(N/2) per record after O(N/2 · S) once. The two are the same moments up to the rounding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum TransientMethod {
    /// `stepwise`: the recursion step after step. The default, value-stable.
    #[default]
    Stepwise,
    /// `per-record`: one jump of S steps per record with M^S and Q^(S) (their own rounding:
    /// relative differences of order S·10⁻¹⁶ from `stepwise`).
    PerRecord,
}

impl TransientMethod {
    /// Every method, in the order of the scenario's allowed values.
    pub const ALL: [TransientMethod; 2] = [TransientMethod::Stepwise, TransientMethod::PerRecord];

    /// The scenario name of the method.
    pub fn name(&self) -> &'static str {
        match self {
            TransientMethod::Stepwise => "stepwise",
            TransientMethod::PerRecord => "per-record",
        }
    }
}

/// The law of the increments ξ of the schemes (scenario key `time.noise`): the Brownian
/// increment of a step is σ√δt ξ (Euler–Maruyama) or S ξ (BAOAB's O step).
///
/// For weak quantities (moments, laws in the limit δt → 0) ξ need not be Gaussian: Kloeden &
/// Platen's simplified weak schemes (Numerical Solution of SDEs, §14.1) take discrete ξ with
/// the Gaussian's first moments. All three have E ξ = E ξ³ = 0 and E ξ² = 1, so the mean and
/// covariance of a linear model's scheme are those of the Gaussian run exactly. The bits and
/// the exact probabilities are in `crate::rng::discrete` ([`crate::families`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Noise {
    /// `gaussian`: standard normals (the ziggurat on the scheme's streams). The default.
    #[default]
    Gaussian,
    /// `two-point`: ξ = ±1 with probability ½ each (one bit): weak order 1 with
    /// Euler–Maruyama (E ξ⁴ = 1, not 3, so BAOAB's second order is lost).
    TwoPoint,
    /// `three-point`: ξ = ±c with probability m/2³² each and 0 otherwise, m = ⌊2³²/6⌋,
    /// c = √(2³¹/m) ≈ √3 (one 32-bit word): E ξ² = 1, E ξ⁴ = 2³¹/m = 3 (1 + 9.3·10⁻¹⁰), the
    /// odd moments 0: weak order 2 with BAOAB.
    ThreePoint,
}

impl Noise {
    /// Every noise, in the order of the scenario's allowed values.
    pub const ALL: [Noise; 3] = [Noise::Gaussian, Noise::TwoPoint, Noise::ThreePoint];

    /// The scenario name of the noise.
    pub fn name(&self) -> &'static str {
        match self {
            Noise::Gaussian => "gaussian",
            Noise::TwoPoint => "two-point",
            Noise::ThreePoint => "three-point",
        }
    }

    /// True for Gaussian increments: the tail and first-passage quantities (collision
    /// probabilities, the minimum gap, rare-event estimates) and the exact sampler need them;
    /// the discrete increments are bounded (|ξ| ≤ √3), so those quantities are biased in a
    /// way the weak order does not cover.
    pub fn is_gaussian(&self) -> bool {
        *self == Noise::Gaussian
    }

    /// Checks that the noise fits the integrator: the exact sampler is exact only with
    /// Gaussian draws; the error names the key `time.noise`.
    pub fn check(&self, integrator: Integrator) -> Result<(), ParamError> {
        if integrator == Integrator::Exact && !self.is_gaussian() {
            return Err(ParamError::new(
                ErrorKind::OutOfRange,
                "time.noise",
                format!("\"{}\"", self.name()),
                "\"gaussian\" with time.scheme = \"exact\" (the exact transition is exact only \
                 with Gaussian draws)",
            ));
        }
        Ok(())
    }
}

/// The time grid: step δt, a horizon of `steps` steps, a record every `record_every` steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeGrid {
    dt: f64,
    steps: u64,
    record_every: u64,
}

/// The relative tolerance for "a whole number of steps".
const WHOLE: f64 = 1e-9;

fn whole_steps(x: f64, dt: f64) -> Option<u64> {
    let n = x / dt;
    let k = n.round();
    ((n - k).abs() <= WHOLE * k.max(1.0) && k >= 1.0 && k < u32::MAX as f64).then_some(k as u64)
}

impl TimeGrid {
    /// Validates δt > 0, a horizon that is a whole number of steps (≥ 1 step, < 2³² steps) and a
    /// record interval that is a whole number of steps (≥ 1) dividing the horizon.
    pub fn new(dt: f64, horizon: f64, record_every: f64) -> Result<Self, ParamError> {
        let dt = check("time.dt (δt)", dt, "> 0", |d| d > 0.0)?;
        let horizon = check("time.horizon", horizon, ">= time.dt", |h| h >= dt * (1.0 - WHOLE))?;
        let steps = whole_steps(horizon, dt).ok_or_else(|| {
            ParamError::new(
                ErrorKind::NotWholeSteps,
                "time.horizon",
                horizon,
                format!("a whole number (1 to 2^32 - 1) of steps of time.dt = {dt}"),
            )
        })?;
        let record =
            check("time.record_every", record_every, ">= time.dt", |r| r >= dt * (1.0 - WHOLE))?;
        let record_every = whole_steps(record, dt).ok_or_else(|| {
            ParamError::new(
                ErrorKind::NotWholeSteps,
                "time.record_every",
                record,
                format!("a whole number of steps of time.dt = {dt}"),
            )
        })?;
        if steps % record_every != 0 {
            return Err(ParamError::new(
                ErrorKind::NotWholeSteps,
                "time.record_every",
                record,
                format!("a divisor of time.horizon = {horizon} (in steps of {dt})"),
            ));
        }
        Ok(TimeGrid { dt, steps, record_every })
    }

    /// δt.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The number of steps to the horizon.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// The number of steps between records.
    pub fn record_every(&self) -> u64 {
        self.record_every
    }
    /// The number of record times, t = 0 included: steps / record_every + 1.
    pub fn records(&self) -> usize {
        (self.steps / self.record_every) as usize + 1
    }
    /// The time of step k, computed as k δt (never accumulated).
    pub fn time(&self, step: u64) -> f64 {
        step as f64 * self.dt
    }
    /// The time of record i: i · record_every · δt.
    pub fn record_time(&self, record: usize) -> f64 {
        self.time(record as u64 * self.record_every)
    }
    /// The horizon, steps · δt.
    pub fn horizon(&self) -> f64 {
        self.time(self.steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(n: usize, l: f64, a: f64, b: f64, s: f64) -> Result<Model, ParamError> {
        Model::new(n, l, a, b, s, Control::None)
    }

    #[test]
    fn rejects_each_bad_model_parameter() {
        let e = model(1, 10.0, 1.0, 1.0, 1.0).unwrap_err();
        assert_eq!((e.key(), e.kind()), ("road.vehicles", ErrorKind::OutOfRange));
        assert_eq!(e.to_string(), "road.vehicles (N) = 1: must be an integer >= 2");
        let e = model(2, 0.0, 1.0, 1.0, 1.0).unwrap_err();
        assert_eq!((e.key(), e.allowed()), ("road.length", "> 0"));
        let e = model(2, f64::INFINITY, 1.0, 1.0, 1.0).unwrap_err();
        assert_eq!((e.key(), e.kind()), ("road.length", ErrorKind::NotFinite));
        assert_eq!(model(2, 1.0, -1.0, 1.0, 1.0).unwrap_err().key(), "model.alpha");
        assert_eq!(model(2, 1.0, f64::NAN, 1.0, 1.0).unwrap_err().kind(), ErrorKind::NotFinite);
        assert_eq!(model(2, 1.0, 1.0, -0.5, 1.0).unwrap_err().key(), "model.beta");
        assert_eq!(model(2, 1.0, 1.0, 1.0, -1.0).unwrap_err().key(), "model.sigma");
        assert!(model(2, 1.0, 0.0, 0.0, 0.0).is_ok(), "α = β = σ = 0 are allowed");
    }

    #[test]
    fn rejects_each_bad_control_parameter() {
        let e = Control::open_loop(0.0, 2.0).unwrap_err();
        assert_eq!(e.to_string(), "control.gamma (γ) = 0: must be > 0 for open-loop control");
        assert_eq!(Control::open_loop(1.0, f64::NAN).unwrap_err().key(), "control.speed");
        assert_eq!(Control::closed_loop(-1.0, 1.0, 5.0).unwrap_err().key(), "control.gamma");
        assert_eq!(Control::closed_loop(1.0, 0.0, 5.0).unwrap_err().key(), "control.time_gap");
        assert_eq!(
            Control::closed_loop(1.0, 1.0, -0.1).unwrap_err().key(),
            "control.vehicle_length"
        );
        assert!(Control::closed_loop(1.0, 1.0, 0.0).is_ok());
    }

    #[test]
    fn rejects_each_bad_time_parameter() {
        assert_eq!(TimeGrid::new(0.0, 1.0, 0.1).unwrap_err().key(), "time.dt");
        assert_eq!(TimeGrid::new(f64::NAN, 1.0, 0.1).unwrap_err().kind(), ErrorKind::NotFinite);
        assert_eq!(TimeGrid::new(0.1, 0.05, 0.1).unwrap_err().key(), "time.horizon");
        let e = TimeGrid::new(0.1, 1.05, 0.1).unwrap_err();
        assert_eq!((e.key(), e.kind()), ("time.horizon", ErrorKind::NotWholeSteps));
        let e = TimeGrid::new(0.1, 1.0, 0.15).unwrap_err();
        assert_eq!((e.key(), e.kind()), ("time.record_every", ErrorKind::NotWholeSteps));
        let e = TimeGrid::new(0.1, 1.0, 0.3).unwrap_err();
        assert_eq!((e.key(), e.kind()), ("time.record_every", ErrorKind::NotWholeSteps));
        assert_eq!(TimeGrid::new(0.1, 1.0, 0.05).unwrap_err().key(), "time.record_every");
    }

    #[test]
    fn time_grid_of_the_paper() {
        let g = TimeGrid::new(0.001, 250.0, 0.1).unwrap();
        assert_eq!((g.steps(), g.record_every(), g.records()), (250_000, 100, 2501));
        assert_eq!(g.record_time(2500), 250.0);
        assert_eq!(g.record_time(3), 300.0 * 0.001);
    }

    #[test]
    fn exact_is_refused_for_a_model_that_is_not_linear() {
        let m = crate::fixtures::fig3();
        assert!(Integrator::Exact.check(&m).is_ok());
        assert!(Integrator::EulerMaruyama.check(&m).is_ok());
        let barrier = Potential::LogBarrier { barrier: 0.5, contact: 1.0 };
        let nonlinear = m.with_potential(barrier).unwrap();
        let e = Integrator::Exact.check(&nonlinear).unwrap_err();
        assert_eq!(e.key(), "time.scheme");
        assert!(e.to_string().starts_with("time.scheme = \"exact\": must be \"euler-maruyama\""));
        assert!(Integrator::EulerMaruyama.check(&nonlinear).is_ok());
        assert_eq!(Integrator::ALL.map(|i| i.name()), ["euler-maruyama", "exact", "baoab"]);
    }

    #[test]
    fn uniform_speed_and_drift_of_each_control() {
        let m = crate::fixtures::fig3();
        assert!((m.uniform_speed() - 2.05).abs() < 1e-15);
        let d = m.drift();
        // At the uniform flow the control term vanishes: c0 + c_gap L/N − γ (L/N − ℓ)/T = 0.
        assert!((d.c0 + d.c_gap * m.mean_gap() - d.gamma * m.uniform_speed()).abs() < 1e-14);
        assert_eq!(crate::fixtures::fig2().uniform_speed(), 2.05);
    }
}
