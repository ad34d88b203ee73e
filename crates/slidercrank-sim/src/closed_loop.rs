//! The closed-loop runner: a fixed-rate controller driving the plant through a zero-order hold.
//!
//! One run, sample by sample (`k = 0, 1, ..., N-1`, `t_k = k dt`):
//!
//! 1. the plant's true state `(q_k, qd_k)` is read;
//! 2. the measurement is `q_meas = Q(q_k + n_k)`: optional Gaussian noise `n_k` (seeded,
//!    per coordinate) and encoder quantization `Q` (resolution in rad for the angles and in m for
//!    the slider; 0 switches it off);
//! 3. the composition of observer and controller (`slidercrank_control::observed`, the one
//!    the firmware runs) is given `q_meas`: the observer estimates the velocities from it and
//!    the force it commanded over the previous interval (or, for ablations, the controller is
//!    given the true velocities `qd_k`);
//! 4. the controller is called with `Measurement { q: q_meas, qd: qd_hat }`, the reference sample
//!    at `t_k` and `dt`; its force is clipped to the runner's force limit (the actuator);
//! 5. the plant integrates `[t_k, t_k + dt]` with that force held (Dormand–Prince, see
//!    [`crate::plant`]).
//!
//! The controller and the observer are built on the *nominal* model; the plant uses the *true*
//! parameters of [`ClosedLoopConfig::plant_params`], so model mismatch is a matter of passing two
//! different [`Params`]. Everything recorded per sample goes into one array of [`Sample`]s,
//! allocated once per run from the number of steps (none per step).
//!
//! ```
//! use nalgebra::Vector4;
//! use slidercrank_control::control::{ControlOutput, Controller, Measurement};
//! use slidercrank_control::reference::ReferenceSample;
//! use slidercrank_sim::closed_loop::{run_closed_loop, ClosedLoopConfig, Unobserved, VelocitySource};
//!
//! /// A slider PD law with a spring-like feed-forward, enough to follow slowly.
//! struct Pd;
//! impl Controller<f64> for Pd {
//!     fn update(&mut self, m: &Measurement<f64>, r: &ReferenceSample<f64>, _dt: f64)
//!         -> ControlOutput<f64> {
//!         let e = r.a - m.q[3];
//!         let f = 400.0 * e + 40.0 * (r.da - m.qd[3]);
//!         ControlOutput { force: f, u_smc: f, e4: e, ..Default::default() }
//!     }
//!     fn reset(&mut self) {}
//! }
//!
//! let mut cfg = ClosedLoopConfig::paper();
//! cfg.t_final = 1.0;
//! cfg.velocity = VelocitySource::True;
//! // A bare controller given the true velocities; `ObservedController` puts the observer in front.
//! let run = run_closed_loop(&mut Unobserved(Pd), &cfg).unwrap();
//! assert_eq!(run.len(), 1000);
//! assert!(run.status.is_completed());
//! ```

use std::fmt;

use nalgebra::Vector4;
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::reference::{Reference, ReferenceError, ReferenceSample};
use slidercrank_control::srwnn::SplitMix64;

use crate::integrate::Stats;
use crate::plant::{Plant, PlantConfig, PlantError};

pub mod controller;
pub mod network;
pub mod presets;
pub mod reference;
pub mod schema;
pub mod sensor_faults;

pub use controller::{actuate, Copyable, LoopController, LoopStep, NetworkOf, Unobserved};
pub use reference::{Held, ReferenceSpec, MULTISINE_MAX};
pub use sensor_faults::{Channel, FaultKind, SensorFault};

pub use crate::plant::MAX_SAMPLES;

/// Where the controller's velocities come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VelocitySource {
    /// The observer's estimate (the paper's set-up; the default).
    #[default]
    Observer,
    /// The plant's true velocities (ablation: the controller without the observer's lag). The
    /// observer, if one is given, still runs and is recorded.
    True,
}

/// Settings of one closed-loop run (SI units).
///
/// Disturbances act on the true plant only (the controller and the observer are never told):
/// viscous and Coulomb friction on the crank through [`ClosedLoopConfig::plant_config`]
/// (`friction_viscous`, `friction_coulomb`, `coulomb_band`), a load torque on the crank and a
/// disturbance force on the slider through [`ClosedLoopConfig::load_torque`] and
/// [`ClosedLoopConfig::disturbance_force`], each held over a controller sample.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedLoopConfig {
    /// Controller sample time, s (> 0).
    pub dt: f64,
    /// Duration, s (> 0); the run has `round(t_final / dt)` samples.
    pub t_final: f64,
    /// True parameters of the plant (the controller's nominal model is set separately).
    pub plant_params: Params<f64>,
    /// Integrator and friction settings of the plant (its `load_torque` must stay 0: the run's
    /// [`ClosedLoopConfig::load_torque`] is the one place for it).
    pub plant_config: PlantConfig<f64>,
    /// The slider reference (validated against the plant's and the nominal stroke).
    pub reference: ReferenceSpec,
    /// Load torque on the crank, N m, held over each sample (counter-clockwise positive).
    pub load_torque: Held,
    /// Disturbance force on the slider, N, held over each sample (adds to F1).
    pub disturbance_force: Held,
    /// The model whose kinematics turn the slider reference into the crank reference
    /// (`theta1_d`, `omega1_d`, `alpha1_d`) handed to the controller: the controller's nominal
    /// model, which is all a real controller knows. `None`: the plant's own parameters. The
    /// recorded `theta1_d` (and the crank-angle metric) always uses the plant's geometry, the
    /// crank angle at which the true mechanism puts the slider at `a_d`.
    pub reference_params: Option<Params<f64>>,
    /// Initial crank angle of the plant, rad; `None`: on the reference at `t = 0`.
    pub theta0: Option<f64>,
    /// Initial crank speed of the plant, rad/s; `None`: the reference's at `t = 0`.
    pub omega0: Option<f64>,
    /// Initial velocity estimate of the observer, rad/s and m/s (the spec: zero).
    pub observer_qd0: [f64; 4],
    /// Standard deviation of the Gaussian measurement noise on each coordinate (rad, rad, rad, m).
    pub noise_std: [f64; 4],
    /// Encoder resolution of the angles, rad (0: none).
    pub quant_rad: f64,
    /// Encoder resolution of the slider, m (0: none).
    pub quant_m: f64,
    /// Seed of the measurement noise.
    pub seed: u64,
    /// Actuator force limit |F1| <= limit, N (`None`: unlimited). In a
    /// [`presets::Scenario`] the same value is the controller's limit: `None` keeps the
    /// preset's own (40 N for the tuned presets), `Some(f64::INFINITY)` removes it.
    pub force_limit: Option<f64>,
    /// Where the controller's velocities come from.
    pub velocity: VelocitySource,
    /// The run stops as diverged when |e4| exceeds this, m (> 0; the stroke is 0.6 m).
    pub divergence_bound: f64,
    /// The run also stops as diverged when the crank speed exceeds this, rad/s (> 0; the
    /// reference needs at most about 4 rad/s), before the integrator grinds on a runaway.
    pub divergence_speed: f64,
    /// Faults injected into the measurement the controller sees ([`SensorFault`]).
    pub sensor_faults: Vec<SensorFault>,
    /// Computation delay in samples: the force computed from sample `k` is applied over
    /// `[t_{k+d}, t_{k+d+1})` (0 up to [`MAX_DELAY`]; before that the actuator holds 0 N).
    pub delay: u64,
}

/// The longest computation delay a run models, samples.
pub const MAX_DELAY: u64 = 100;

impl ClosedLoopConfig {
    /// The paper's scenario (spec): 10 s at 1 kHz on the nominal plant, no noise, no limit,
    /// observer velocities starting from zero.
    pub fn paper() -> Self {
        ClosedLoopConfig {
            dt: 1e-3,
            t_final: 10.0,
            plant_params: Params::paper(),
            plant_config: PlantConfig::default(),
            reference: ReferenceSpec::default(),
            load_torque: Held::default(),
            disturbance_force: Held::default(),
            reference_params: None,
            theta0: None,
            omega0: None,
            observer_qd0: [0.0; 4],
            noise_std: [0.0; 4],
            quant_rad: 0.0,
            quant_m: 0.0,
            seed: 0,
            force_limit: None,
            velocity: VelocitySource::Observer,
            divergence_bound: 0.5,
            divergence_speed: 1000.0,
            sensor_faults: Vec::new(),
            delay: 0,
        }
    }

    /// Number of controller samples of the run.
    pub fn steps(&self) -> usize {
        (self.t_final / self.dt).round().max(0.0) as usize
    }

    /// Checks every setting against its table entry ([`schema::RUN`]), then what ties them
    /// together (the number of samples, the reference on both mechanisms, the tables' lengths,
    /// the faults); the error names the first one out of range.
    pub fn validate(&self) -> Result<(), ClosedLoopError> {
        for s in schema::RUN {
            if let Some(v) = (s.get)(self) {
                s.check(&v)
                    .map_err(|why| ClosedLoopError::Setting(s.info.name, why))?;
            }
        }
        for (v, n) in [
            (self.divergence_bound, "divergence_bound"),
            (self.divergence_speed, "divergence_speed"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ClosedLoopError::OutOfRange(n));
            }
        }
        if self.steps() == 0 {
            return Err(ClosedLoopError::OutOfRange("t_final"));
        }
        if self.steps() > MAX_SAMPLES {
            return Err(ClosedLoopError::TooManySamples(self.steps()));
        }
        self.plant_params.validate().map_err(PlantError::Model)?;
        let plant = SliderCrank::new(self.plant_params).map_err(PlantError::Model)?;
        self.reference
            .validate(&plant)
            .map_err(ClosedLoopError::Reference)?;
        if let Some(p) = &self.reference_params {
            let nominal = SliderCrank::new(*p)
                .map_err(|e| ClosedLoopError::Config("reference_params", e.into()))?;
            self.reference
                .validate(&nominal)
                .map_err(ClosedLoopError::Reference)?;
        }
        self.plant_config.validate()?;
        if self.plant_config.load_torque != 0.0 {
            return Err(ClosedLoopError::Unsupported("plant_config.load_torque"));
        }
        self.load_torque.validate("load_torque", self.steps())?;
        self.disturbance_force
            .validate("disturbance_force", self.steps())?;
        for f in &self.sensor_faults {
            f.validate()?;
        }
        if self.delay > MAX_DELAY {
            return Err(ClosedLoopError::OutOfRange("delay"));
        }
        Ok(())
    }
}

impl Default for ClosedLoopConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// Why a run could not start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClosedLoopError {
    /// The named setting is NaN or infinite.
    NonFinite(&'static str),
    /// The named setting is out of range.
    OutOfRange(&'static str),
    /// The plant rejected its parameters or settings.
    Plant(PlantError),
    /// A controller or observer configuration was rejected (argument named).
    Config(&'static str, slidercrank_control::control::ConfigError),
    /// The preset layer does not know this combination.
    Unsupported(&'static str),
    /// The reference was rejected (parameter or reference named).
    Reference(ReferenceError),
    /// A controller or observer setting is out of its range (setting as the user spells it,
    /// and why).
    Setting(&'static str, &'static str),
    /// A per-sample table has the wrong length.
    Length {
        /// The table.
        name: &'static str,
        /// One value per sample of the run.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// The run would have more samples than [`MAX_SAMPLES`].
    TooManySamples(usize),
    /// The record of the run could not be reserved (bytes asked for).
    OutOfMemory(usize),
    /// The hybrid's network has another number of inputs than the preset's input spec.
    NetworkInputs {
        /// Inputs of the network given.
        n_inputs: usize,
        /// Its product nodes.
        n_wavelons: usize,
        /// The hybrid's preset.
        preset: &'static str,
        /// The name of the preset's input spec ([`network::hybrid_input_spec`]).
        spec: &'static str,
        /// The inputs the spec computes.
        needs: usize,
    },
    /// The hybrid's network has a number of product nodes outside [`network::HYBRID_NODES`].
    NetworkNodes {
        /// Inputs of the network given.
        n_inputs: usize,
        /// Its product nodes.
        n_wavelons: usize,
    },
    /// The hybrid's network has a weight vector of the wrong length for its sizes.
    NetworkLength {
        /// Inputs of the network given.
        n_inputs: usize,
        /// Its product nodes.
        n_wavelons: usize,
        /// The length of its weight vector.
        got: usize,
    },
}

impl ClosedLoopError {
    /// The name of the offending argument or setting, where there is one.
    pub fn argument(&self) -> Option<&'static str> {
        match *self {
            ClosedLoopError::NonFinite(n)
            | ClosedLoopError::OutOfRange(n)
            | ClosedLoopError::Unsupported(n) => Some(n),
            ClosedLoopError::Plant(p) => p.argument(),
            ClosedLoopError::Config(n, _) => Some(n),
            ClosedLoopError::Reference(_) => Some("reference"),
            ClosedLoopError::Setting(n, _) => Some(n),
            ClosedLoopError::Length { name, .. } => Some(name),
            ClosedLoopError::TooManySamples(_) => Some("t_final"),
            ClosedLoopError::OutOfMemory(_) => None,
            ClosedLoopError::NetworkInputs { .. }
            | ClosedLoopError::NetworkNodes { .. }
            | ClosedLoopError::NetworkLength { .. } => Some("network"),
        }
    }
}

impl fmt::Display for ClosedLoopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClosedLoopError::NonFinite(n) => write!(f, "{n} must be finite (got NaN or infinity)"),
            ClosedLoopError::OutOfRange(n) => write!(f, "{n} is out of range"),
            ClosedLoopError::Plant(p) => write!(f, "{p}"),
            ClosedLoopError::Config(n, e) => write!(f, "{n}: {e}"),
            ClosedLoopError::Unsupported(n) => write!(f, "{n} is not supported"),
            ClosedLoopError::Reference(e) => write!(f, "{e}"),
            ClosedLoopError::Setting(n, why) => write!(f, "{n} {why}"),
            ClosedLoopError::Length {
                name,
                expected,
                got,
            } => write!(
                f,
                "{name} must be a number or hold one value per controller sample ({expected}), \
                 got {got} values"
            ),
            ClosedLoopError::TooManySamples(n) => write!(
                f,
                "t_final / dt gives {n} samples, more than the limit of {MAX_SAMPLES}"
            ),
            ClosedLoopError::OutOfMemory(b) => write!(
                f,
                "the record of the run needs {:.2} GB, more than this machine can give",
                *b as f64 / 1e9
            ),
            ClosedLoopError::NetworkInputs {
                n_inputs,
                n_wavelons,
                preset,
                spec,
                needs,
            } => write!(
                f,
                "network has {n_inputs} inputs and {n_wavelons} nodes, the hybrid's input spec \
                 '{spec}' (preset '{preset}') needs {needs} inputs"
            ),
            ClosedLoopError::NetworkNodes {
                n_inputs,
                n_wavelons,
            } => {
                write!(
                    f,
                    "network has {n_inputs} inputs and {n_wavelons} nodes; the hybrid supports "
                )?;
                let n = network::HYBRID_NODES;
                for (i, k) in n.iter().enumerate() {
                    let sep = match i {
                        0 => "",
                        _ if i + 1 == n.len() => " or ",
                        _ => ", ",
                    };
                    write!(f, "{sep}{k}")?;
                }
                write!(f, " nodes")
            }
            ClosedLoopError::NetworkLength {
                n_inputs,
                n_wavelons,
                got,
            } => write!(
                f,
                "network has {got} weights, {n_inputs} inputs and {n_wavelons} nodes need {}",
                network::weight_count(*n_inputs, *n_wavelons)
            ),
        }
    }
}

impl std::error::Error for ClosedLoopError {}

impl From<PlantError> for ClosedLoopError {
    fn from(e: PlantError) -> Self {
        ClosedLoopError::Plant(e)
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunStatus {
    /// All samples were simulated.
    Completed,
    /// |e4| or the crank speed exceeded its divergence bound (or the state became non-finite)
    /// at time `t`; the record stops there.
    Diverged {
        /// Time of the sample that crossed the bound, s.
        t: f64,
        /// Which bound, and by how much.
        why: Divergence,
    },
    /// The run was cancelled (by the caller's callback) before the sample at `t`.
    Cancelled {
        /// Time of the first sample not run, s.
        t: f64,
    },
    /// The plant's integrator failed at time `t` (for example on a huge force); the record
    /// stops there.
    PlantFailed {
        /// Start of the interval that failed, s.
        t: f64,
        /// The plant's error.
        error: PlantError,
    },
}

/// Which divergence bound a run crossed (what [`RunStatus::Diverged`] reports).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Divergence {
    /// `|e4|` (m) above `bound` = [`ClosedLoopConfig::divergence_bound`], or not finite.
    TrackingError {
        /// The slider's tracking error at that sample, m.
        e4: f64,
        /// The bound, m.
        bound: f64,
    },
    /// The crank speed `|omega1|` (rad/s) above `bound` = [`ClosedLoopConfig::divergence_speed`],
    /// or not finite (for example a reference too fast for the mechanism: the plant starts at
    /// the reference's speed).
    CrankSpeed {
        /// The crank speed at that sample, rad/s.
        omega1: f64,
        /// The bound, rad/s.
        bound: f64,
    },
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Divergence::TrackingError { e4, bound } => write!(
                f,
                "the slider's tracking error |e4| = {:.3e} m exceeds divergence_bound = {bound} m",
                e4.abs()
            ),
            Divergence::CrankSpeed { omega1, bound } => write!(
                f,
                "the crank speed |omega1| = {:.3e} rad/s exceeds divergence_speed = {bound} rad/s \
                 (is the reference too fast for the mechanism?)",
                omega1.abs()
            ),
        }
    }
}

impl RunStatus {
    /// Whether all samples were simulated.
    pub fn is_completed(&self) -> bool {
        matches!(self, RunStatus::Completed)
    }
}

impl fmt::Display for RunStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunStatus::Completed => write!(f, "completed"),
            RunStatus::Diverged { t, why } => write!(f, "diverged at t = {t:.3} s: {why}"),
            RunStatus::Cancelled { t } => write!(f, "cancelled at t = {t:.3} s"),
            RunStatus::PlantFailed { t, error } => {
                write!(f, "plant integration failed at t = {t:.3} s: {error}")
            }
        }
    }
}

/// Fault code of a recorded sample: 0 none, 1 non-finite input, 2 non-finite output,
/// 3 measurement rejected by the observer's gates (the controller ran on the prediction); the
/// same codes as the processor-in-the-loop protocol's.
pub use slidercrank_control::pil::fault_code;

/// One recorded controller sample of a closed-loop run (SI units). The force is held over
/// `[t, t + dt)`; the state is the one at `t`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Sample {
    /// Sample time `t_k = k dt`, s.
    pub t: f64,
    /// True positions q = (theta1, theta2, theta3, a).
    pub q: [f64; 4],
    /// True velocities.
    pub qd: [f64; 4],
    /// Measured positions (after noise and quantization).
    pub q_meas: [f64; 4],
    /// Observer's position estimate (the measurement when no observer runs).
    pub q_hat: [f64; 4],
    /// Observer's velocity estimate (the true velocities when no observer runs).
    pub qd_hat: [f64; 4],
    /// Slider reference a_d, m.
    pub a_d: f64,
    /// Slider reference velocity, m/s.
    pub da_d: f64,
    /// Crank-angle reference theta1_d(a_d) on the plant's geometry, rad (kinematically
    /// consistent, not wrapped).
    pub theta1_d: f64,
    /// True slider tracking error e4 = a_d - a, m.
    pub e4: f64,
    /// The controller's sliding variable s4, m/s.
    pub s4: f64,
    /// The controller's SMC / feedback part, N.
    pub u_smc: f64,
    /// The controller's network / feed-forward part, N.
    pub u_nn: f64,
    /// The force applied to the plant, N (after both the controller's and the runner's limit).
    pub force: f64,
    /// The norm of the adapted weights.
    pub weight_norm: f64,
    /// Load torque on the crank held over the sample, N m.
    pub load_torque: f64,
    /// Disturbance force on the slider held over the sample, N.
    pub disturbance_force: f64,
    /// Whether a force limit clipped the sample.
    pub saturated: bool,
    /// Fault code ([`fault_code`]).
    pub fault: u8,
    /// Whether an injected sensor fault ([`ClosedLoopConfig::sensor_faults`]) corrupted the
    /// measurement of this sample.
    pub sensor_fault: bool,
}

/// The record of a closed-loop run: one [`Sample`] per controller sample `t_k = k dt`, in
/// time order, in one array allocated once for the whole run (its capacity is the number of
/// steps; nothing is allocated per step).
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedLoopRun {
    /// Sample time, s.
    pub dt: f64,
    /// The samples (fewer than the steps if the run stopped early, see `status`).
    pub samples: Vec<Sample>,
    /// How the run ended.
    pub status: RunStatus,
    /// Integrator statistics of the run.
    pub stats: Stats,
    /// The controller's SRWNN at the end of the run (its adapted weights and configuration,
    /// not its memory), for a controller that has one (the hybrid).
    pub final_network: Option<network::SrwnnWeights>,
}

impl ClosedLoopRun {
    /// An empty record with room for `n` samples, or a memory error (no abort).
    fn with_capacity(n: usize, dt: f64) -> Result<Self, ClosedLoopError> {
        crate::plant::check_memory(n.saturating_mul(size_of::<Sample>()))
            .map_err(ClosedLoopError::OutOfMemory)?;
        let mut samples = Vec::new();
        samples
            .try_reserve_exact(n)
            .map_err(|_| ClosedLoopError::OutOfMemory(n.saturating_mul(size_of::<Sample>())))?;
        Ok(ClosedLoopRun {
            dt,
            samples,
            status: RunStatus::Completed,
            stats: Stats::default(),
            final_network: None,
        })
    }

    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// One signal over the run, for example `run.signal(|s| s.e4)`.
    pub fn signal<'a, R>(&'a self, f: impl Fn(&Sample) -> R + 'a) -> impl Iterator<Item = R> + 'a {
        self.samples.iter().map(f)
    }
}

/// Standard normal deviates by the Box–Muller transform on [`SplitMix64`] (both deviates of a
/// pair are used).
#[derive(Clone, Debug)]
pub struct Gaussian {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Gaussian {
            rng: SplitMix64::new(seed),
            spare: None,
        }
    }

    /// The next standard normal deviate.
    pub fn sample(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 in (0, 1]: ln never sees 0.
        let u1 = 1.0 - self.rng.next_f64();
        let u2 = self.rng.next_f64();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// Rounds `x` to the nearest multiple of `res` (no quantization for `res == 0`).
#[inline]
pub fn quantize(x: f64, res: f64) -> f64 {
    if res > 0.0 {
        (x / res).round() * res
    } else {
        x
    }
}

#[inline]
fn arr(v: &Vector4<f64>) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

/// The plant of a run at `t = 0`: the true mechanism `model` (of `cfg.plant_params`) with
/// `cfg.plant_config`, started at `cfg.theta0` / `cfg.omega0`, by default on the reference at
/// `t = 0` (what [`run_closed_loop`] starts from; a loop stepped from outside the runner, such
/// as the Python `Plant`, starts here too).
pub fn initial_plant(
    model: SliderCrank<f64>,
    cfg: &ClosedLoopConfig,
) -> Result<Plant<f64>, PlantError> {
    let mut plant = Plant::new(model, cfg.plant_config)?;
    let (th_ref, om_ref) = cfg.reference.initial_state(plant.model());
    plant.set_state(cfg.theta0.unwrap_or(th_ref), cfg.omega0.unwrap_or(om_ref))?;
    Ok(plant)
}

/// One sample of a run's plant, as [`run_closed_loop`] takes it: the load torque `load` and
/// the disturbance force `dist` held, the plant integrated with `force` held from its time to
/// the next sample time `(k + 1) dt` itself (not `t + dt`, so that its clock stays `k dt`).
/// On error the plant keeps its state and time.
pub fn step_plant(
    plant: &mut Plant<f64>,
    k: usize,
    dt: f64,
    force: f64,
    load: f64,
    dist: f64,
) -> Result<(), PlantError> {
    plant.set_load_torque(load)?;
    plant.set_held_disturbance(dist)?;
    plant.step_to(force, (k + 1) as f64 * dt)
}

/// Runs one closed loop from `t = 0`: `ctl` (the observer + controller composition, or a bare
/// controller) is started at the first measurement with the velocity estimate
/// `cfg.observer_qd0`.
///
/// With [`VelocitySource::Observer`] the composition must have an observer (else
/// [`ClosedLoopError::Unsupported`]`("observer")`). The run never panics on a bad controller:
/// a non-finite force is replaced by the last applied one and flagged as a fault; a run whose
/// tracking error exceeds `cfg.divergence_bound` or whose plant fails stops early, and
/// [`ClosedLoopRun::status`] says so.
pub fn run_closed_loop(
    ctl: &mut dyn LoopController,
    cfg: &ClosedLoopConfig,
) -> Result<ClosedLoopRun, ClosedLoopError> {
    run_closed_loop_until(ctl, cfg, &|| false)
}

/// How many samples pass between two calls of the `cancelled` callback of
/// [`run_closed_loop_until`] (about 0.1 s of computing).
pub const CANCEL_CHECK_SAMPLES: usize = 4096;

/// [`run_closed_loop`] that calls `cancelled` every [`CANCEL_CHECK_SAMPLES`] samples and
/// stops with [`RunStatus::Cancelled`] when it returns `true` (Ctrl-C from Python).
pub fn run_closed_loop_until(
    ctl: &mut dyn LoopController,
    cfg: &ClosedLoopConfig,
    cancelled: &dyn Fn() -> bool,
) -> Result<ClosedLoopRun, ClosedLoopError> {
    cfg.validate()?;
    if cfg.velocity == VelocitySource::Observer && !ctl.has_observer() {
        return Err(ClosedLoopError::Unsupported("observer"));
    }
    let model = SliderCrank::new(cfg.plant_params).map_err(PlantError::Model)?;
    // The controller's crank reference comes from its own (nominal) geometry; only when that
    // differs from the plant's is a second sample taken for the recorded theta1_d.
    let reference_model = match cfg.reference_params {
        Some(p) if p != cfg.plant_params => Some(
            SliderCrank::new(p)
                .map_err(|e| ClosedLoopError::Config("reference_params", e.into()))?,
        ),
        _ => None,
    };
    let mut plant = initial_plant(model, cfg)?;
    let n = cfg.steps();
    let dt = cfg.dt;
    let mut run = ClosedLoopRun::with_capacity(n, dt)?;
    let mut noise = Gaussian::new(cfg.seed);
    let noisy = cfg.noise_std.iter().any(|&s| s > 0.0);
    let limit = cfg.force_limit.unwrap_or(f64::INFINITY);
    let qd0 = Vector4::from(cfg.observer_qd0);
    let mut faults = sensor_faults::Injector::new(&cfg.sensor_faults);
    let mut last_force = 0.0;
    // The forces computed but not applied yet (a delay line, allocated once).
    let mut pending = std::collections::VecDeque::with_capacity(cfg.delay as usize + 1);

    for k in 0..n {
        if k % CANCEL_CHECK_SAMPLES == CANCEL_CHECK_SAMPLES - 1 && cancelled() {
            run.status = RunStatus::Cancelled { t: k as f64 * dt };
            break;
        }
        let t = k as f64 * dt;
        let (q, qd) = plant.state();
        // Measurement: noise, then the encoder's quantization, then any sensor fault.
        let mut q_meas = q;
        if noisy {
            for i in 0..4 {
                if cfg.noise_std[i] > 0.0 {
                    q_meas[i] += cfg.noise_std[i] * noise.sample();
                }
            }
        }
        for i in 0..3 {
            q_meas[i] = quantize(q_meas[i], cfg.quant_rad);
        }
        q_meas[3] = quantize(q_meas[3], cfg.quant_m);
        let mut m = arr(&q_meas);
        let sensor_fault = faults.apply(t, &mut m);
        let q_meas = Vector4::from(m);
        if k == 0 {
            // The first measurement starts the observer; a corrupt one starts it from the
            // true state's finite reading instead (a real start-up waits for a sane sample).
            let q0 = if q_meas.iter().all(|v| v.is_finite()) {
                q_meas
            } else {
                q
            };
            ctl.start(&q0, &qd0);
        }
        let r_true: ReferenceSample<f64> = cfg.reference.sample(plant.model(), t);
        let r = match &reference_model {
            Some(m) => cfg.reference.sample(m, t),
            None => r_true,
        };
        let qd_true = match cfg.velocity {
            VelocitySource::Observer => None,
            VelocitySource::True => Some(&qd),
        };
        let step = ctl.step(&q_meas, qd_true, &r, dt);
        let out = step.out;
        let (mut force, saturated, fault) = controller::actuate(&out, last_force, limit);
        if cfg.delay > 0 {
            pending.push_back(force);
            force = if pending.len() > cfg.delay as usize {
                pending.pop_front().unwrap_or(0.0)
            } else {
                0.0
            };
        }
        let e4 = r_true.a - q[3];
        let (load, dist) = (cfg.load_torque.at(k), cfg.disturbance_force.at(k));
        run.samples.push(Sample {
            t,
            q: arr(&q),
            qd: arr(&qd),
            q_meas: m,
            q_hat: arr(&step.q_hat),
            qd_hat: arr(&step.qd_hat),
            a_d: r.a,
            da_d: r.da,
            theta1_d: r_true.theta1,
            e4,
            s4: out.s4,
            u_smc: out.u_smc,
            u_nn: out.u_nn,
            force,
            weight_norm: out.weight_norm,
            load_torque: load,
            disturbance_force: dist,
            saturated,
            fault: fault_code(fault),
            sensor_fault,
        });
        // NaN fails both comparisons: a non-finite state diverges too.
        let tracking = e4.abs() <= cfg.divergence_bound;
        let speed = qd[0].abs() <= cfg.divergence_speed;
        let why = if !tracking {
            Some(Divergence::TrackingError {
                e4,
                bound: cfg.divergence_bound,
            })
        } else if !speed {
            Some(Divergence::CrankSpeed {
                omega1: qd[0],
                bound: cfg.divergence_speed,
            })
        } else {
            None
        };
        if let Some(why) = why {
            run.status = RunStatus::Diverged { t, why };
            break;
        }
        // Step to the next sample time itself (not t + dt), so the plant's clock stays k dt.
        // The disturbances were validated finite, so setting them cannot fail.
        if let Err(error) = step_plant(&mut plant, k, dt, force, load, dist) {
            run.status = RunStatus::PlantFailed { t, error };
            break;
        }
        last_force = force;
    }
    run.stats = plant.stats();
    run.final_network = ctl.network();
    Ok(run)
}

#[cfg(test)]
mod tests;
