//! Offline training of the SRWNN (eqs. 25–28) over sequences, and training data from the plant
//! under a model-based teacher controller.
//!
//! The one-sample step (forward, gradient, update) is
//! [`Srwnn::train_step`](slidercrank_control::srwnn::Srwnn::train_step) in the `no_std` crate;
//! this module loops over a data set: epochs, shuffling of whole sequences (the recurrence makes
//! the order *inside* a sequence matter, so samples are never shuffled), the network's memory
//! reset at the start of every sequence, and a loss history (mean of `e^2/2` per epoch, as seen
//! online before each update).
//!
//! ```
//! use slidercrank_control::srwnn::{GradientMode, LearningRates, Srwnn};
//! use slidercrank_sim::train::{train, Sequence, TrainConfig};
//!
//! let teacher = Srwnn::<f64, 2, 2>::random(1);
//! let x: Vec<[f64; 2]> = (0..200).map(|i| [(i as f64 * 0.05).sin(), (i as f64 * 0.03).cos()]).collect();
//! let mut t = teacher;
//! let y: Vec<f64> = x.iter().map(|xi| t.forward(xi).unwrap()).collect();
//! let data = vec![Sequence::new(x, y).unwrap()];
//! let mut net = Srwnn::<f64, 2, 2>::random(2);
//! let cfg = TrainConfig { epochs: 20, lr: LearningRates::uniform(0.05), ..TrainConfig::default() };
//! let report = train(&mut net, &data, &cfg, |_, _| true).unwrap();
//! assert!(report.loss.last().unwrap() < &report.loss[0]);
//! ```

use core::fmt;

use nalgebra::Vector4;
use slidercrank_control::control::Measurement;
use slidercrank_control::hybrid::InputSpec;
use slidercrank_control::model::{ModelError, SliderCrank};
use slidercrank_control::observer::{Observer, ObserverConfig};
use slidercrank_control::reference::{Reference, ReferenceError, ReferenceSample};
use slidercrank_control::srwnn::{
    Adam, GradientMode, LearningRates, Momentum, Optimizer, SplitMix64, Srwnn, SrwnnError,
};

use crate::closed_loop::{Gaussian, ReferenceSpec};
use crate::plant::{Plant, PlantConfig, PlantError};

/// Errors of the training loops and of the data generation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrainError {
    /// No sequences, or a sequence without samples.
    Empty,
    /// A sequence whose inputs and targets differ in length.
    LengthMismatch {
        /// Index of the sequence.
        sequence: usize,
        /// Number of input samples.
        inputs: usize,
        /// Number of targets.
        targets: usize,
    },
    /// A non-finite input or target in the data.
    NonFiniteData {
        /// Index of the sequence.
        sequence: usize,
        /// Index of the sample.
        sample: usize,
    },
    /// A configuration value is invalid (its name).
    InvalidConfig(&'static str),
    /// The network refused a step (weights as before that step).
    Network {
        /// Epoch (0-based).
        epoch: usize,
        /// Index of the sequence.
        sequence: usize,
        /// Index of the sample.
        sample: usize,
        /// What the network said.
        error: SrwnnError,
    },
    /// The plant failed during data generation.
    Plant(PlantError),
    /// The model failed during data generation.
    Model(ModelError),
    /// A reference of [`TeacherDataConfig::references`] does not fit the nominal mechanism.
    Reference {
        /// Its index in [`TeacherDataConfig::references`].
        index: usize,
        /// Why.
        error: ReferenceError,
    },
}

impl fmt::Display for TrainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrainError::Empty => write!(f, "no training data (or an empty sequence)"),
            TrainError::LengthMismatch {
                sequence,
                inputs,
                targets,
            } => write!(
                f,
                "sequence {sequence}: {inputs} input samples but {targets} targets"
            ),
            TrainError::NonFiniteData { sequence, sample } => write!(
                f,
                "sequence {sequence}, sample {sample}: input or target is not finite"
            ),
            TrainError::InvalidConfig(n) => write!(f, "invalid configuration value: {n}"),
            TrainError::Network {
                epoch,
                sequence,
                sample,
                error,
            } => write!(
                f,
                "epoch {epoch}, sequence {sequence}, sample {sample}: {error}"
            ),
            TrainError::Plant(e) => write!(f, "plant: {e}"),
            TrainError::Model(e) => write!(f, "model: {e}"),
            TrainError::Reference { index, error } => write!(f, "reference {index}: {error}"),
        }
    }
}

impl std::error::Error for TrainError {}

impl From<PlantError> for TrainError {
    fn from(e: PlantError) -> Self {
        TrainError::Plant(e)
    }
}

impl From<ModelError> for TrainError {
    fn from(e: ModelError) -> Self {
        TrainError::Model(e)
    }
}

/// One training sequence: inputs `x(n)` and targets `y_d(n)`, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence<const NI: usize> {
    /// Network inputs, one row per sample.
    pub x: Vec<[f64; NI]>,
    /// Desired outputs.
    pub y: Vec<f64>,
}

impl<const NI: usize> Sequence<NI> {
    /// A checked sequence: same length, not empty, all finite.
    pub fn new(x: Vec<[f64; NI]>, y: Vec<f64>) -> Result<Self, TrainError> {
        let s = Self { x, y };
        s.validate(0)?;
        Ok(s)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// `true` without samples.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    fn validate(&self, index: usize) -> Result<(), TrainError> {
        if self.x.len() != self.y.len() {
            return Err(TrainError::LengthMismatch {
                sequence: index,
                inputs: self.x.len(),
                targets: self.y.len(),
            });
        }
        if self.y.is_empty() {
            return Err(TrainError::Empty);
        }
        for (n, (x, y)) in self.x.iter().zip(&self.y).enumerate() {
            if !y.is_finite() || x.iter().any(|v| !v.is_finite()) {
                return Err(TrainError::NonFiniteData {
                    sequence: index,
                    sample: n,
                });
            }
        }
        Ok(())
    }
}

fn validate_data<const NI: usize>(data: &[Sequence<NI>]) -> Result<usize, TrainError> {
    if data.is_empty() {
        return Err(TrainError::Empty);
    }
    let mut n = 0;
    for (i, s) in data.iter().enumerate() {
        s.validate(i)?;
        n += s.len();
    }
    Ok(n)
}

/// Which optimizer the loop uses (all with the per-group rates of [`TrainConfig::lr`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum OptimizerKind {
    /// Plain gradient descent, eq. (26) (the paper's).
    #[default]
    Sgd,
    /// Heavy-ball momentum with factor `beta` in `[0, 1)`.
    Momentum {
        /// Momentum factor.
        beta: f64,
    },
    /// Adam with the usual decay rates.
    Adam {
        /// First-moment decay.
        beta1: f64,
        /// Second-moment decay.
        beta2: f64,
        /// Denominator offset.
        eps: f64,
    },
}

/// Settings of [`train`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainConfig {
    /// Passes over the data set.
    pub epochs: usize,
    /// Learning rates per group, eq. (27).
    pub lr: LearningRates<f64>,
    /// Gradient mode.
    pub mode: GradientMode,
    /// Optimizer.
    pub optimizer: OptimizerKind,
    /// Shuffle the order of whole sequences every epoch.
    pub shuffle: bool,
    /// Seed of the shuffling.
    pub seed: u64,
}

impl Default for TrainConfig {
    /// 100 epochs, all learning rates 0.01, exact gradients, plain gradient descent,
    /// shuffling on, seed 0.
    fn default() -> Self {
        Self {
            epochs: 100,
            lr: LearningRates::uniform(0.01),
            mode: GradientMode::Exact,
            optimizer: OptimizerKind::Sgd,
            shuffle: true,
            seed: 0,
        }
    }
}

/// What [`train`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// Mean `e^2/2` over all samples of each epoch, online (each error before its update).
    pub loss: Vec<f64>,
    /// `true` if the callback asked to stop before the last epoch.
    pub stopped_early: bool,
    /// Samples processed.
    pub samples: usize,
}

/// Trains `net` over `data` for `cfg.epochs` epochs. The memory is reset at the start of every
/// sequence; the network is left reset after training. `on_epoch(epoch, loss)` runs after each
/// epoch and returns whether to continue.
///
/// On a refused step the error says where, and `net` holds the weights from before that step.
pub fn train<const NI: usize, const NW: usize>(
    net: &mut Srwnn<f64, NI, NW>,
    data: &[Sequence<NI>],
    cfg: &TrainConfig,
    on_epoch: impl FnMut(usize, f64) -> bool,
) -> Result<TrainReport, TrainError> {
    cfg.lr
        .validate_rates()
        .map_err(|_| TrainError::InvalidConfig("lr"))?;
    let mode = cfg.mode;
    match cfg.optimizer {
        OptimizerKind::Sgd => {
            let lr = cfg.lr;
            run_epochs(net, data, cfg, on_epoch, |n, x, y| {
                n.train_step(x, y, &lr, mode)
            })
        }
        OptimizerKind::Momentum { beta } => {
            let mut opt =
                Momentum::new(cfg.lr, beta).map_err(|_| TrainError::InvalidConfig("beta"))?;
            run_epochs(net, data, cfg, on_epoch, |n, x, y| {
                n.train_step_with(x, y, &mut opt, mode)
            })
        }
        OptimizerKind::Adam { beta1, beta2, eps } => {
            let mut opt = Adam::with_params(cfg.lr, beta1, beta2, eps).map_err(|e| match e {
                SrwnnError::InvalidConfig(n) => TrainError::InvalidConfig(n),
                _ => TrainError::InvalidConfig("adam"),
            })?;
            opt.reset();
            run_epochs(net, data, cfg, on_epoch, |n, x, y| {
                n.train_step_with(x, y, &mut opt, mode)
            })
        }
    }
}

fn run_epochs<const NI: usize, const NW: usize>(
    net: &mut Srwnn<f64, NI, NW>,
    data: &[Sequence<NI>],
    cfg: &TrainConfig,
    mut on_epoch: impl FnMut(usize, f64) -> bool,
    mut step: impl FnMut(&mut Srwnn<f64, NI, NW>, &[f64; NI], f64) -> Result<f64, SrwnnError>,
) -> Result<TrainReport, TrainError> {
    let total = validate_data(data)?;
    let mut order: Vec<usize> = (0..data.len()).collect();
    let mut rng = SplitMix64::new(cfg.seed);
    // Capacity capped: `epochs` comes from the user and the history grows as needed anyway.
    let mut loss = Vec::with_capacity(cfg.epochs.min(1 << 16));
    let mut stopped_early = false;
    let mut samples = 0;
    for epoch in 0..cfg.epochs {
        if cfg.shuffle {
            rng.shuffle(&mut order);
        }
        let mut acc = 0.0;
        for &si in &order {
            let seq = &data[si];
            net.reset();
            for (n, (x, y)) in seq.x.iter().zip(&seq.y).enumerate() {
                let e = step(net, x, *y).map_err(|error| TrainError::Network {
                    epoch,
                    sequence: si,
                    sample: n,
                    error,
                })?;
                acc += 0.5 * e * e;
            }
        }
        samples += total;
        let l = acc / total as f64;
        loss.push(l);
        if !on_epoch(epoch, l) && epoch + 1 < cfg.epochs {
            stopped_early = true;
            break;
        }
    }
    net.reset();
    Ok(TrainReport {
        loss,
        stopped_early,
        samples,
    })
}

/// Mean `e^2/2` of `net` over `data`, each sequence from a reset memory (`net` unchanged).
pub fn evaluate<const NI: usize, const NW: usize>(
    net: &Srwnn<f64, NI, NW>,
    data: &[Sequence<NI>],
) -> Result<f64, TrainError> {
    let total = validate_data(data)?;
    let mut acc = 0.0;
    for (si, seq) in data.iter().enumerate() {
        let mut t = *net;
        t.reset();
        for (n, (x, y)) in seq.x.iter().zip(&seq.y).enumerate() {
            let out = t.forward(x).map_err(|error| TrainError::Network {
                epoch: 0,
                sequence: si,
                sample: n,
                error,
            })?;
            let e = y - out;
            acc += 0.5 * e * e;
        }
    }
    Ok(acc / total as f64)
}

/// The network's outputs along one input sequence, from a reset memory (`net` unchanged).
pub fn predict<const NI: usize, const NW: usize>(
    net: &Srwnn<f64, NI, NW>,
    x: &[[f64; NI]],
) -> Result<Vec<f64>, SrwnnError> {
    let mut t = *net;
    t.reset();
    x.iter().map(|xi| t.forward(xi)).collect()
}

// ---------------------------------------------------------------------------------------------
// Training data from the plant under a teacher controller
// ---------------------------------------------------------------------------------------------

/// The teacher: computed torque in crank coordinates on the nominal reduced model,
///
/// ```text
/// tau = J(theta) (alpha_d + kp (theta_d - theta) + kv (omega_d - omega))
///       + 1/2 J'(theta) omega^2 + V'(theta)
/// F   = tau a'(theta) / (a'(theta)^2 + delta^2),    clamped to +-force_limit
/// ```
///
/// i.e. the exact inverse dynamics of `J thetadd + 1/2 J' thetad^2 + V' = F a'` along the
/// reference plus a PD law on the crank-angle error (which is the slider error mapped through
/// the closed chain, well defined at the dead centres where the slider error is not), with the
/// division by `a'` regularized near the dead centres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Teacher {
    /// Proportional gain on the crank-angle error, 1/s^2.
    pub kp: f64,
    /// Derivative gain on the crank-speed error, 1/s.
    pub kv: f64,
    /// Regularization of `1/a'`, m/rad (> 0).
    pub delta: f64,
    /// Force limit, N (> 0, may be infinite).
    pub force_limit: f64,
}

impl Default for Teacher {
    /// `kp = 400`, `kv = 40` (critically damped, 20 rad/s), `delta = 0.02 m/rad`, limit 200 N.
    fn default() -> Self {
        Self {
            kp: 400.0,
            kv: 40.0,
            delta: 0.02,
            force_limit: 200.0,
        }
    }
}

impl Teacher {
    /// Checks the gains.
    pub fn validate(&self) -> Result<(), TrainError> {
        if !self.kp.is_finite() || self.kp < 0.0 {
            return Err(TrainError::InvalidConfig("teacher.kp"));
        }
        if !self.kv.is_finite() || self.kv < 0.0 {
            return Err(TrainError::InvalidConfig("teacher.kv"));
        }
        if !self.delta.is_finite() || self.delta <= 0.0 {
            return Err(TrainError::InvalidConfig("teacher.delta"));
        }
        if self.force_limit.is_nan() || self.force_limit <= 0.0 {
            return Err(TrainError::InvalidConfig("teacher.force_limit"));
        }
        Ok(())
    }

    /// The teacher's force for the measured crank state and a reference sample.
    pub fn force(
        &self,
        model: &SliderCrank<f64>,
        r: &ReferenceSample<f64>,
        theta: f64,
        omega: f64,
    ) -> f64 {
        let red = model.reduced(theta);
        let acc = r.alpha1 + self.kp * (r.theta1 - theta) + self.kv * (r.omega1 - omega);
        let tau = red.j * acc + 0.5 * red.dj * omega * omega + red.dv;
        let f = tau * red.da / (red.da * red.da + self.delta * self.delta);
        f.clamp(-self.force_limit, self.force_limit)
    }
}

/// Settings of [`generate_teacher_runs`].
#[derive(Debug, Clone, PartialEq)]
pub struct TeacherDataConfig {
    /// The teacher's (nominal) model.
    pub nominal: SliderCrank<f64>,
    /// The slider references: one for every run, or one per run (`runs` of them). Each must
    /// fit the nominal mechanism ([`Reference::validate`]); the teacher tracks the crank
    /// reference of its samples (`theta1`, `omega1`, `alpha1`), each run starts on its
    /// reference (plus the random offsets).
    pub references: Vec<ReferenceSpec>,
    /// The teacher.
    pub teacher: Teacher,
    /// Sample time, s (zero-order hold).
    pub dt: f64,
    /// Duration of each run, s.
    pub t_final: f64,
    /// Number of runs (sequences).
    pub runs: usize,
    /// Range of the factor on the true plant's masses and inertias (model mismatch), drawn
    /// uniformly per run; `(1, 1)` for a perfect model.
    pub inertia_scale: (f64, f64),
    /// Largest initial crank-angle offset from the reference, rad (uniform in +-).
    pub theta0_offset: f64,
    /// Largest initial crank-speed offset, rad/s (uniform in +-).
    pub omega0_offset: f64,
    /// Seed of the random run conditions (and of the measurement noise).
    pub seed: u64,
    /// Plant settings (friction, load, tolerances).
    pub plant: PlantConfig<f64>,
    /// Standard deviation of the Gaussian noise on the measured positions (rad, rad, rad, m),
    /// as in the closed-loop runner. The teacher acts on the true state (its force is the
    /// target); the noise is in what a controller would measure (`q_meas`, and through the
    /// observer `qd_hat`), from which the network inputs are computed.
    pub noise_std: [f64; 4],
    /// The velocity observer whose estimates `qd_hat` are recorded (fed the measured positions
    /// and the force held over the last interval, started at the true initial state), as the
    /// hybrid controller gets its velocities in the loop; `None`: `qd_hat` is the true
    /// velocity. Its model should be the nominal one.
    pub observer: Option<ObserverConfig<f64>>,
}

impl Default for TeacherDataConfig {
    /// Paper model and reference, default teacher, 1 kHz, 8 runs of 5 s, true inertia
    /// 0.7–1.3 times nominal, initial offsets up to 0.1 rad and 0.5 rad/s, seed 0, no noise,
    /// no observer (true velocities).
    fn default() -> Self {
        Self {
            nominal: SliderCrank::paper(),
            references: vec![ReferenceSpec::default()],
            teacher: Teacher::default(),
            dt: 1e-3,
            t_final: 5.0,
            runs: 8,
            inertia_scale: (0.7, 1.3),
            theta0_offset: 0.1,
            omega0_offset: 0.5,
            seed: 0,
            plant: PlantConfig::default(),
            noise_std: [0.0; 4],
            observer: None,
        }
    }
}

/// One recorded sample of a teacher run (all at the same instant, before the force is held).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TeacherSample {
    /// Time, s.
    pub t: f64,
    /// Slider reference a_d, m.
    pub a_d: f64,
    /// da_d/dt, m/s.
    pub da_d: f64,
    /// d^2 a_d/dt^2, m/s^2.
    pub dda_d: f64,
    /// Slider position a, m.
    pub a: f64,
    /// Slider speed, m/s.
    pub da: f64,
    /// e4 = a_d - a, m.
    pub e4: f64,
    /// de4 = da_d - da, m/s.
    pub de4: f64,
    /// Crank angle, rad.
    pub theta: f64,
    /// Crank speed, rad/s.
    pub omega: f64,
    /// The teacher's force, N (the training target).
    pub force: f64,
    /// The whole reference sample (slider and crank reference) at `t`.
    pub reference: ReferenceSample<f64>,
    /// Measured positions (true positions plus the configured noise).
    pub q_meas: Vector4<f64>,
    /// Velocities a controller would use: the observer's estimate, or the true velocities
    /// without an observer.
    pub qd_hat: Vector4<f64>,
}

impl TeacherSample {
    /// What a controller sees at this sample: measured positions, estimated velocities.
    pub fn measurement(&self) -> Measurement<f64> {
        Measurement {
            q: self.q_meas,
            qd: self.qd_hat,
        }
    }
}

/// The network inputs of a teacher sample exactly as the hybrid controller computes them in the
/// loop: [`InputSpec::evaluate`] on [`TeacherSample::measurement`] and the reference sample,
/// with `e4 = a_d - q_meas[3]`, `de4 = da_d - qd_hat[3]` and `s4 = de4 + lambda e4` (the
/// controller's sliding variable, `lambda` of its sliding-mode part, 1/s).
pub fn hybrid_inputs<const NI: usize>(
    spec: &InputSpec<f64, NI>,
    lambda: f64,
    s: &TeacherSample,
) -> [f64; NI] {
    let m = s.measurement();
    let (e4, de4) = slidercrank_control::smc::slider_errors(&m, &s.reference);
    spec.evaluate(&m, &s.reference, e4, de4, de4 + lambda * e4)
}

/// A recorded teacher run.
#[derive(Debug, Clone, PartialEq)]
pub struct TeacherRun {
    /// The samples, in time order.
    pub samples: Vec<TeacherSample>,
    /// The true plant's inertia factor in this run.
    pub inertia_scale: f64,
}

impl TeacherRun {
    /// RMS of the slider error e4 over the run, m.
    pub fn rms_e4(&self) -> f64 {
        let n = self.samples.len().max(1) as f64;
        (self.samples.iter().map(|s| s.e4 * s.e4).sum::<f64>() / n).sqrt()
    }
}

/// Largest data set [`generate_teacher_runs`] accepts, `runs * t_final / dt` samples.
pub const MAX_TEACHER_SAMPLES: f64 = 1e7;

/// Runs the plant under the teacher `cfg.runs` times (random model mismatch and initial
/// offsets, seeded) and records every sample. More than [`MAX_TEACHER_SAMPLES`] samples in
/// total is refused (`InvalidConfig("t_final")`), a number of references other than 1 or
/// `runs` too (`InvalidConfig("references")`), and a reference that does not fit the nominal
/// mechanism is a [`TrainError::Reference`] naming its index. The random run conditions depend
/// on the seed only, not on the references.
pub fn generate_teacher_runs(cfg: &TeacherDataConfig) -> Result<Vec<TeacherRun>, TrainError> {
    cfg.teacher.validate()?;
    if !(cfg.dt.is_finite() && cfg.dt > 0.0) {
        return Err(TrainError::InvalidConfig("dt"));
    }
    if !(cfg.t_final.is_finite() && cfg.t_final >= cfg.dt) {
        return Err(TrainError::InvalidConfig("t_final"));
    }
    if cfg.runs == 0 {
        return Err(TrainError::InvalidConfig("runs"));
    }
    let (lo, hi) = cfg.inertia_scale;
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
        return Err(TrainError::InvalidConfig("inertia_scale"));
    }
    if !(cfg.theta0_offset.is_finite() && cfg.theta0_offset >= 0.0) {
        return Err(TrainError::InvalidConfig("theta0_offset"));
    }
    if !(cfg.omega0_offset.is_finite() && cfg.omega0_offset >= 0.0) {
        return Err(TrainError::InvalidConfig("omega0_offset"));
    }
    for &sd in &cfg.noise_std {
        if !(sd.is_finite() && sd >= 0.0) {
            return Err(TrainError::InvalidConfig("noise_std"));
        }
    }
    if let Some(o) = &cfg.observer {
        o.validate()
            .map_err(|_| TrainError::InvalidConfig("observer"))?;
    }
    if cfg.references.len() != 1 && cfg.references.len() != cfg.runs {
        return Err(TrainError::InvalidConfig("references"));
    }
    for (index, r) in cfg.references.iter().enumerate() {
        r.validate(&cfg.nominal)
            .map_err(|error| TrainError::Reference { index, error })?;
    }
    let steps_f = (cfg.t_final / cfg.dt).round();
    // Each sample is about 250 bytes: refuse data sets above 1e7 samples (about 2.5 GB).
    if steps_f * cfg.runs as f64 > MAX_TEACHER_SAMPLES {
        return Err(TrainError::InvalidConfig("t_final"));
    }
    let steps = steps_f as usize;
    let mut rng = SplitMix64::new(cfg.seed);
    let mut runs = Vec::with_capacity(cfg.runs.min(1024));
    let noisy = cfg.noise_std.iter().any(|&sd| sd > 0.0);
    for run in 0..cfg.runs {
        // The noise has a stream of its own per run, so that switching it on leaves the run
        // conditions (drawn from `rng`) as they were.
        let mut noise =
            Gaussian::new(cfg.seed ^ (run as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let mut observer = match &cfg.observer {
            Some(o) => Some(Observer::new(*o).map_err(|_| TrainError::InvalidConfig("observer"))?),
            None => None,
        };
        let mut last_force = 0.0;
        let scale = rng.uniform(lo, hi);
        let dth = rng.uniform(-cfg.theta0_offset, cfg.theta0_offset);
        let dom = rng.uniform(-cfg.omega0_offset, cfg.omega0_offset);
        let true_model = SliderCrank::new(cfg.nominal.params().scaled_inertia(scale))?;
        let mut plant = Plant::new(true_model, cfg.plant)?;
        let reference = &cfg.references[if cfg.references.len() == 1 { 0 } else { run }];
        let (th0, om0) = reference.initial_state(&cfg.nominal);
        plant.set_state(th0 + dth, om0 + dom)?;
        let mut samples = Vec::with_capacity(steps);
        for n in 0..steps {
            let t = n as f64 * cfg.dt;
            let r = reference.sample(&cfg.nominal, t);
            let (theta, omega) = (plant.theta(), plant.omega());
            let (q, qd) = (plant.q(), plant.qd());
            let force = cfg.teacher.force(&cfg.nominal, &r, theta, omega);
            let mut q_meas = q;
            if noisy {
                for i in 0..4 {
                    if cfg.noise_std[i] > 0.0 {
                        q_meas[i] += cfg.noise_std[i] * noise.sample();
                    }
                }
            }
            let qd_hat = match observer.as_mut() {
                Some(obs) if n == 0 => {
                    obs.reset(&q_meas, &qd)
                        .map_err(|_| TrainError::InvalidConfig("observer"))?;
                    // The first update after a reset returns the reset state without
                    // propagating (as in the closed-loop runner's adapter): take it now.
                    let _ = obs.update(&q_meas, 0.0, cfg.dt);
                    qd
                }
                Some(obs) => obs.update(&q_meas, last_force, cfg.dt).qd_hat,
                None => qd,
            };
            last_force = force;
            samples.push(TeacherSample {
                t,
                a_d: r.a,
                da_d: r.da,
                dda_d: r.dda,
                a: q[3],
                da: qd[3],
                e4: r.a - q[3],
                de4: r.da - qd[3],
                theta,
                omega,
                force,
                reference: r,
                q_meas,
                qd_hat,
            });
            plant.step(force, cfg.dt)?;
        }
        runs.push(TeacherRun {
            samples,
            inertia_scale: scale,
        });
    }
    Ok(runs)
}

/// The paper's network inputs `(e4, de4)`.
pub fn paper_inputs(s: &TeacherSample) -> [f64; 2] {
    [s.e4, s.de4]
}

/// Extended inputs `(e4, de4, a_d, da_d, dda_d)`: the errors plus the reference, from which
/// the inverse dynamics can actually be computed.
pub fn extended_inputs(s: &TeacherSample) -> [f64; 5] {
    [s.e4, s.de4, s.a_d, s.da_d, s.dda_d]
}

/// Per-channel scale factors: the network sees `x_k / input[k]` and is trained on
/// `y / output` (so weights stay of order one whatever the units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling<const NI: usize> {
    /// Divisors of the inputs.
    pub input: [f64; NI],
    /// Divisor of the output.
    pub output: f64,
}

impl<const NI: usize> Scaling<NI> {
    /// No scaling.
    pub fn identity() -> Self {
        Self {
            input: [1.0; NI],
            output: 1.0,
        }
    }

    /// The RMS of each channel over `data` (channels with RMS 0 get 1).
    pub fn from_rms(data: &[Sequence<NI>]) -> Self {
        let mut sx = [0.0; NI];
        let mut sy = 0.0;
        let mut n = 0usize;
        for s in data {
            for (x, y) in s.x.iter().zip(&s.y) {
                for k in 0..NI {
                    sx[k] += x[k] * x[k];
                }
                sy += y * y;
                n += 1;
            }
        }
        let fix = |v: f64| {
            let r = (v / n.max(1) as f64).sqrt();
            if r > 0.0 && r.is_finite() {
                r
            } else {
                1.0
            }
        };
        Self {
            input: sx.map(fix),
            output: fix(sy),
        }
    }

    /// The scaled copy of `data`.
    pub fn apply(&self, data: &[Sequence<NI>]) -> Vec<Sequence<NI>> {
        data.iter()
            .map(|s| Sequence {
                x: s.x
                    .iter()
                    .map(|x| core::array::from_fn(|k| x[k] / self.input[k]))
                    .collect(),
                y: s.y.iter().map(|y| y / self.output).collect(),
            })
            .collect()
    }
}

/// Turns teacher runs into training sequences with the chosen inputs and the teacher's force
/// as the target (unscaled).
pub fn to_sequences<const NI: usize>(
    runs: &[TeacherRun],
    inputs: impl Fn(&TeacherSample) -> [f64; NI],
) -> Vec<Sequence<NI>> {
    runs.iter()
        .map(|r| Sequence {
            x: r.samples.iter().map(&inputs).collect(),
            y: r.samples.iter().map(|s| s.force).collect(),
        })
        .collect()
}
