//! The slider-crank plant: the exact reduced one-degree-of-freedom dynamics in the crank angle,
//! driven by a slider force held constant over each sample (zero-order hold) and integrated
//! with the adaptive Dormand–Prince 5(4) method of [`crate::integrate`].
//!
//! Equation (see `docs/integrators.md` and `docs/model.md`):
//!
//! ```text
//! J(theta) theta'' + 1/2 J'(theta) theta'^2 + V'(theta)
//!     = (F1 + d_h + d(t)) a'(theta) - b theta' - tau_c tanh(theta' / w_c) + tau_load
//! ```
//!
//! with `F1` the held input force on the slider, `d_h` a held disturbance force on the slider
//! ([`Plant::set_held_disturbance`]), `d(t)` an optional additive disturbance force of time,
//! `b` viscous friction on the crank, `tau_c` Coulomb friction on the crank smoothed over the
//! speed band `w_c`, and `tau_load` a load torque on the crank (held over a sample; it may
//! change between samples, [`Plant::set_load_torque`]). The
//! plant keeps the work of `F1` and of everything else that is not conservative, so that the
//! energy balance `E(t) - E(t0) = w_F + w_o` can be checked: with the force held over a sample,
//! `w_F' = F1 a'(theta) theta' = d/dt (F1 a(theta))`, so a sample adds exactly
//! `F1 (a(t + dt) - a(t))` (likewise `tau_load dtheta` for the load), and only the work of
//! friction and disturbance, `w_o' = (d(t) a'(theta) - b theta') theta'`, is integrated as an
//! extra ODE state when they are present. The balance then holds up to the integration error
//! of the motion itself.
//!
//! The positions and velocities in the paper's four coordinates come from the closed-chain
//! kinematics: `q = q(theta)`, `qd = dq/dtheta * theta'`, so the constraints hold to round-off
//! at every reported sample (no drift).
//!
//! ```
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_sim::plant::{Plant, PlantConfig};
//!
//! let mut plant = Plant::new(SliderCrank::<f64>::paper(), PlantConfig::default()).unwrap();
//! let e0 = plant.energy();
//! for _ in 0..100 {
//!     plant.step(2.0, 1e-3).unwrap(); // 2 N held for 1 ms, 100 times
//! }
//! assert!((plant.time() - 0.1).abs() < 1e-12);
//! // Energy balance: the force did the work that changed the energy.
//! assert!((plant.energy() - e0 - plant.work()).abs() < 1e-9);
//! ```

use core::fmt;

use nalgebra::Vector4;
use slidercrank_control::model::{ModelError, SliderCrank};
use slidercrank_control::reference::SineReference;
use slidercrank_control::Real;

use crate::integrate::{DormandPrince, DormandPrinceConfig, IntegrateError, OdeSystem, Stats};

/// An additive disturbance force on the slider as a function of time, N.
pub type Disturbance<T> = Box<dyn Fn(T) -> T + Send + Sync>;

#[inline(always)]
fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Most samples of one run, open loop and closed loop alike (one number, defined once): a
/// request beyond it is an error before any work. A closed-loop run records about 300 bytes
/// per sample, so the cap is about 15 GB of record; a machine with less memory gets a memory
/// error from the reservation instead of an abort.
pub const MAX_SAMPLES: usize = 50_000_000;

/// Memory this process may still take, bytes: the smaller of the kernel's `MemAvailable` and
/// the room left under the memory limits of the process's own cgroup (v2 or v1, read from
/// `/proc/self/cgroup`, see [`cgroup_room`]), or `None` where neither can be read (then only
/// the fallible reservation guards an allocation).
///
/// With overcommit a reservation beyond the machine's memory succeeds and the process is
/// killed later, while the record fills in; runs therefore compare their size with this first.
pub fn available_memory() -> Option<u64> {
    let mut best: Option<u64> = None;
    let mut take = |v: u64| best = Some(best.map_or(v, |b| b.min(v)));
    if let Ok(info) = std::fs::read_to_string("/proc/meminfo") {
        if let Some(kb) = info
            .lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<u64>().ok())
        {
            take(kb.saturating_mul(1024));
        }
    }
    if let Ok(own) = std::fs::read_to_string("/proc/self/cgroup") {
        if let Some(room) = cgroup_room(&own, std::path::Path::new("/sys/fs/cgroup")) {
            take(room);
        }
    }
    best
}

/// The room, bytes, under the memory limits of the cgroup that `proc_self_cgroup` (the text
/// of `/proc/self/cgroup`) names and of each of its ancestors, with the hierarchy mounted at
/// `mount`: the smallest `limit - usage` over them (a limit applies to the whole subtree, so
/// an ancestor's may be the tighter one). cgroup v2 (`0::/path`: `memory.max`,
/// `memory.current`; `max` is no limit) and v1 (`N:...memory...:/path` under
/// `mount/memory`: `memory.limit_in_bytes`, `memory.usage_in_bytes`). `None` if no limit can
/// be read. (Reading only the root of the hierarchy gives the machine's, not the process's.)
pub fn cgroup_room(proc_self_cgroup: &str, mount: &std::path::Path) -> Option<u64> {
    let num = |p: std::path::PathBuf| -> Option<u64> {
        std::fs::read_to_string(p).ok()?.trim().parse::<u64>().ok()
    };
    let mut best: Option<u64> = None;
    for line in proc_self_cgroup.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(id), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        let (base, limit_file, usage_file) = if id == "0" && controllers.is_empty() {
            (mount.to_path_buf(), "memory.max", "memory.current")
        } else if controllers.split(',').any(|c| c == "memory") {
            (
                mount.join("memory"),
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
            )
        } else {
            continue;
        };
        // The cgroup and its ancestors, up to the root of the hierarchy.
        let mut dir = std::path::PathBuf::from(path.trim().trim_start_matches('/'));
        loop {
            let d = base.join(&dir);
            if let (Some(l), Some(u)) = (num(d.join(limit_file)), num(d.join(usage_file))) {
                let room = l.saturating_sub(u);
                best = Some(best.map_or(room, |b| b.min(room)));
            }
            if !dir.pop() {
                break;
            }
        }
    }
    best
}

/// `Err(bytes)` when `bytes` exceed [`available_memory`].
pub fn check_memory(bytes: usize) -> Result<(), usize> {
    match available_memory() {
        Some(avail) if bytes as u64 > avail => Err(bytes),
        _ => Ok(()),
    }
}

/// Why a plant could not be built or stepped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantError {
    /// The mechanism model rejected its parameters or an argument.
    Model(ModelError),
    /// The named argument or setting is NaN or infinite.
    NonFinite(&'static str),
    /// The named argument or setting is out of range (e.g. `dt <= 0`, `rtol <= 0`).
    OutOfRange(&'static str),
    /// The integrator failed (the plant keeps the state from before the failed step).
    Integrate(IntegrateError),
    /// The run asks for more than [`MAX_SAMPLES`] samples (the number asked for).
    TooManySamples(usize),
    /// The record of a run could not be reserved (bytes asked for).
    OutOfMemory(usize),
}

impl PlantError {
    /// The name of the offending argument or setting, where there is one.
    pub fn argument(&self) -> Option<&'static str> {
        match *self {
            PlantError::Model(e) => e.argument(),
            PlantError::NonFinite(n) | PlantError::OutOfRange(n) => Some(n),
            PlantError::Integrate(IntegrateError::InvalidConfig(n)) => Some(n),
            PlantError::Integrate(_) | PlantError::OutOfMemory(_) => None,
            PlantError::TooManySamples(_) => Some("force"),
        }
    }
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Model(e) => write!(f, "{e}"),
            PlantError::NonFinite(n) => write!(f, "{n} must be finite (got NaN or infinity)"),
            PlantError::OutOfRange(n) => write!(f, "{n} is out of range"),
            PlantError::Integrate(e) => write!(f, "plant integration failed: {e}"),
            PlantError::TooManySamples(n) => {
                write!(
                    f,
                    "force holds {n} samples, more than the limit of {MAX_SAMPLES}"
                )
            }
            PlantError::OutOfMemory(b) => write!(
                f,
                "the record of the run needs {:.2} GB, more than this machine can give",
                *b as f64 / 1e9
            ),
        }
    }
}

impl std::error::Error for PlantError {}

impl From<ModelError> for PlantError {
    fn from(e: ModelError) -> Self {
        PlantError::Model(e)
    }
}

impl From<IntegrateError> for PlantError {
    fn from(e: IntegrateError) -> Self {
        PlantError::Integrate(e)
    }
}

/// Default speed band of the smoothed Coulomb friction, rad/s: `tau_c tanh(omega / 0.05)`
/// reaches 76 % of `tau_c` at 0.05 rad/s and 99.9 % at 0.2 rad/s (the paper's crank turns at
/// 1.7-4 rad/s), while the slope `tau_c / 0.05` stays mild enough that the integrator needs no
/// tiny steps at speed reversals.
pub const DEFAULT_COULOMB_BAND: f64 = 0.05;

/// Settings of the plant (SI units). `Default`: no friction, no load, `rtol = 1e-9`,
/// `atol = 1e-12`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig<T> {
    /// Viscous friction on the crank, N m s/rad (>= 0): torque `-b theta'`.
    pub friction_viscous: T,
    /// Constant load torque on the crank, N m (counter-clockwise positive; a load that brakes
    /// the clockwise rotation of the paper's scenario is positive).
    pub load_torque: T,
    /// Coulomb friction on the crank, N m (>= 0): torque `-tau_c tanh(theta' / coulomb_band)`.
    pub friction_coulomb: T,
    /// Speed band of the smoothed Coulomb friction, rad/s (> 0; default
    /// [`DEFAULT_COULOMB_BAND`]).
    pub coulomb_band: T,
    /// Relative tolerance of the integrator (> 0).
    pub rtol: T,
    /// Absolute tolerance of the integrator (>= 0).
    pub atol: T,
    /// Largest integration step, s (> 0, may be infinite).
    pub h_max: T,
    /// Integration steps allowed within one [`Plant::step`].
    pub max_steps: usize,
}

impl<T: Real> Default for PlantConfig<T> {
    fn default() -> Self {
        Self {
            friction_viscous: T::zero(),
            load_torque: T::zero(),
            friction_coulomb: T::zero(),
            coulomb_band: c(DEFAULT_COULOMB_BAND),
            rtol: c(1e-9),
            atol: c(1e-12),
            h_max: c(f64::INFINITY),
            max_steps: 100_000,
        }
    }
}

impl<T: Real> PlantConfig<T> {
    /// The default settings with the given integrator tolerances.
    pub fn with_tolerances(rtol: T, atol: T) -> Self {
        Self {
            rtol,
            atol,
            ..Self::default()
        }
    }

    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), PlantError> {
        if !self.friction_viscous.is_finite() {
            return Err(PlantError::NonFinite("friction_viscous"));
        }
        if self.friction_viscous < T::zero() {
            return Err(PlantError::OutOfRange("friction_viscous"));
        }
        if !self.load_torque.is_finite() {
            return Err(PlantError::NonFinite("load_torque"));
        }
        if !self.friction_coulomb.is_finite() {
            return Err(PlantError::NonFinite("coulomb"));
        }
        if self.friction_coulomb < T::zero() {
            return Err(PlantError::OutOfRange("coulomb"));
        }
        if !self.coulomb_band.is_finite() {
            return Err(PlantError::NonFinite("coulomb_band"));
        }
        if self.coulomb_band <= T::zero() {
            return Err(PlantError::OutOfRange("coulomb_band"));
        }
        self.integrator_config().validate().map_err(|e| match e {
            IntegrateError::InvalidConfig(n) => PlantError::OutOfRange(n),
            other => PlantError::Integrate(other),
        })
    }

    fn integrator_config(&self) -> DormandPrinceConfig<T> {
        let mut cfg = DormandPrinceConfig::with_tolerances(self.rtol, self.atol);
        cfg.h_max = self.h_max;
        cfg.max_steps = self.max_steps;
        cfg
    }
}

/// The reduced right-hand side with the held force; keeps a' and 1/J of the last evaluation
/// so that the derivative for the next sample's force can be formed without a new evaluation.
///
/// It serves two state layouts: `[theta, omega, sin theta, cos theta, sec eps]` (eps the rod
/// angle) when every non-conservative term has a closed-form work (no friction, no
/// disturbance), and the same plus the work of friction, load and disturbance as a sixth
/// state otherwise. With the sine, cosine and the rod's secant as states, a stage evaluates
/// polynomials and one division (1/J): no trigonometry and no square root.
struct ReducedRhs<'a, T: Real> {
    model: &'a SliderCrank<T>,
    force: T,
    friction: T,
    coulomb: T,
    inv_band: T,
    load: T,
    held: T,
    disturbance: Option<&'a (dyn Fn(T) -> T + Send + Sync)>,
    last_theta: T,
    last_da: T,
    last_inv_j: T,
}

impl<'a, T: Real> ReducedRhs<'a, T> {
    /// The right-hand side of a plant with `force` held (for the integrator and for
    /// [`Plant::acceleration`]).
    fn new(
        model: &'a SliderCrank<T>,
        config: &PlantConfig<T>,
        disturbance: Option<&'a (dyn Fn(T) -> T + Send + Sync)>,
        force: T,
        held: T,
    ) -> Self {
        ReducedRhs {
            model,
            force,
            friction: config.friction_viscous,
            coulomb: config.friction_coulomb,
            inv_band: T::one() / config.coulomb_band,
            load: config.load_torque,
            held,
            disturbance,
            last_theta: c(f64::NAN),
            last_da: T::zero(),
            last_inv_j: T::one(),
        }
    }

    /// The derivatives of theta, omega, sin theta, cos theta, sec eps, and the power of the
    /// non-conservative terms other than F1.
    #[inline(always)]
    fn eval(&mut self, t: T, y: &[T]) -> ([T; 5], T) {
        let (theta, omega, s, cth, sec) = (y[0], y[1], y[2], y[3], y[4]);
        let r = self.model.reduced_sin_cos_sec(s, cth, sec);
        let d = match self.disturbance {
            Some(f) => f(t),
            None => T::zero(),
        };
        let mut other = (d + self.held) * r.da - self.friction * omega + self.load;
        if self.coulomb != T::zero() {
            other -= self.coulomb * (omega * self.inv_band).tanh();
        }
        // 1/J is ready before J' (multiplying keeps the division off the critical path).
        let inv_j = T::one() / r.j;
        let acc = (self.force * r.da + other - c::<T>(0.5) * r.dj * omega * omega - r.dv) * inv_j;
        self.last_theta = theta;
        self.last_da = r.da;
        self.last_inv_j = inv_j;
        let dsec = self.model.rod_secant_rate(s, cth, sec, omega);
        ([omega, acc, cth * omega, -s * omega, dsec], other * omega)
    }
}

impl<T: Real> OdeSystem<T, 5> for ReducedRhs<'_, T> {
    // Inlined into the stages: a call per stage costs more than the polynomial itself.
    #[inline(always)]
    fn rhs(&mut self, t: T, y: &[T; 5], dy: &mut [T; 5]) {
        (*dy, _) = self.eval(t, y);
    }

    // theta, omega (and the work state): sin, cos and sec are projected after every sample.
    #[inline(always)]
    fn in_error_norm(&self, i: usize) -> bool {
        i < 2
    }
}

impl<T: Real> OdeSystem<T, 6> for ReducedRhs<'_, T> {
    // Inlined into the stages: a call per stage costs more than the polynomial itself.
    #[inline(always)]
    fn rhs(&mut self, t: T, y: &[T; 6], dy: &mut [T; 6]) {
        let (d, p) = self.eval(t, y);
        *dy = [d[0], d[1], d[2], d[3], d[4], p];
    }

    // theta, omega (and the work state): sin, cos and sec are projected after every sample.
    #[inline(always)]
    fn in_error_norm(&self, i: usize) -> bool {
        i < 2 || i == 5
    }
}

/// The derivative at the end of the last step with the data needed to switch the held force.
#[derive(Debug, Clone, Copy)]
struct Fsal<T> {
    /// theta', omega', (sin theta)', (cos theta)', (sec eps)', power of the other
    /// non-conservative terms.
    dy: [T; 6],
    force: T,
    held: T,
    load: T,
    /// Whether the step integrated the work of the other terms (`dy[5]` is valid).
    quadrature: bool,
    da: T,
    inv_j: T,
}

/// The slider-crank plant with a zero-order-hold force input.
///
/// The state is the crank angle `theta` (= theta1, not wrapped) and speed `omega`, with
/// `sin theta`, `cos theta` and the secant of the rod angle carried as ODE states so that no
/// stage evaluates a trigonometric function or a square root (they are reset to their values
/// at the integrated `theta` after every sample; in between they agree with it to the
/// integration tolerance, being the exact solutions of their own equations). [`Plant::step`] holds a
/// force for `dt` and integrates the reduced equation with Dormand–Prince; the step-size
/// proposal carries over between samples, and the derivative at the end of a sample is reused
/// for the next one (the right-hand side is affine in the held force), so a sample costs six
/// right-hand-side evaluations per integration step.
///
/// The work of F1 needs no quadrature: with the force held, `F1 a'(theta) theta' = d/dt (F1 a)`,
/// so a sample adds exactly `F1 (a(t + dt) - a(t))`. So does a load torque (`tau dtheta`);
/// only friction and a disturbance make the plant integrate their work as an extra state.
pub struct Plant<T: Real> {
    model: SliderCrank<T>,
    config: PlantConfig<T>,
    solver: DormandPrince<T>,
    disturbance: Option<Disturbance<T>>,
    /// Held disturbance force on the slider, N.
    held: T,
    t: T,
    /// theta, omega, sin theta, cos theta, sec eps.
    y: [T; 5],
    /// Slider displacement a(theta) at the current state, m.
    a: T,
    work: T,
    work_other: T,
    fsal: Option<Fsal<T>>,
    /// Right-hand-side evaluations made by the plant itself (first derivative of a sample
    /// without a reusable one), added to the integrator's count in [`Plant::stats`].
    own_evals: u64,
    /// Samples since sine and cosine were last taken from `sin_cos` itself.
    since_anchor: u32,
}

/// Samples between exact `sin_cos` evaluations of the projection (see [`Plant::step_to`]):
/// the rounding of the rotations in between stays below 256 ulp.
const ANCHOR_EVERY: u32 = 256;

/// `(sin d, cos d)` for `|d| <= 0.1` from their Taylor series to `d^11` and `d^12` (truncation
/// below `2e-23`, under the rounding of the result), in Horner form in `d^2`.
#[inline(always)]
fn sin_cos_small<T: Real>(d: T) -> (T, T) {
    let d2 = d * d;
    let s = d
        * (T::one()
            - d2 * c::<T>(1.0 / 6.0)
                * (T::one()
                    - d2 * c::<T>(1.0 / 20.0)
                        * (T::one()
                            - d2 * c::<T>(1.0 / 42.0)
                                * (T::one()
                                    - d2 * c::<T>(1.0 / 72.0)
                                        * (T::one() - d2 * c::<T>(1.0 / 110.0))))));
    let co = T::one()
        - d2 * c::<T>(0.5)
            * (T::one()
                - d2 * c::<T>(1.0 / 12.0)
                    * (T::one()
                        - d2 * c::<T>(1.0 / 30.0)
                            * (T::one()
                                - d2 * c::<T>(1.0 / 56.0)
                                    * (T::one()
                                        - d2 * c::<T>(1.0 / 90.0)
                                            * (T::one() - d2 * c::<T>(1.0 / 132.0))))));
    (s, co)
}

impl<T: Real> fmt::Debug for Plant<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Plant")
            .field("model", &self.model)
            .field("config", &self.config)
            .field("t", &self.t)
            .field("state", &self.y)
            .field("disturbance", &self.disturbance.is_some())
            .finish()
    }
}

impl<T: Real> Plant<T> {
    /// A plant at `t = 0` in the reference-consistent initial state of the spec (a(0) = 0.3 m
    /// on the upper branch, da/dt(0) of the paper's reference), with zero work.
    pub fn new(model: SliderCrank<T>, config: PlantConfig<T>) -> Result<Self, PlantError> {
        config.validate()?;
        let solver = DormandPrince::new(config.integrator_config())?;
        let (theta0, omega0) = default_initial_state(&model);
        let mut plant = Self {
            model,
            config,
            solver,
            disturbance: None,
            held: T::zero(),
            t: T::zero(),
            y: [T::zero(); 5],
            a: T::zero(),
            work: T::zero(),
            work_other: T::zero(),
            fsal: None,
            own_evals: 0,
            since_anchor: 0,
        };
        plant.set_state(theta0, omega0)?;
        Ok(plant)
    }

    /// Adds (or replaces) the additive disturbance force `d(t)` on the slider, N.
    pub fn with_disturbance(mut self, d: impl Fn(T) -> T + Send + Sync + 'static) -> Self {
        self.set_disturbance(Some(Box::new(d)));
        self
    }

    /// Sets or removes the disturbance force.
    pub fn set_disturbance(&mut self, d: Option<Disturbance<T>>) {
        self.disturbance = d;
        self.fsal = None;
    }

    /// Sets the disturbance force on the slider held from now on, N (adds to the input force;
    /// its work counts in [`Plant::work_other`]).
    pub fn set_held_disturbance(&mut self, d: T) -> Result<(), PlantError> {
        if !d.is_finite() {
            return Err(PlantError::NonFinite("disturbance_force"));
        }
        self.held = d;
        Ok(())
    }

    /// Sets the load torque on the crank held from now on, N m (as
    /// [`PlantConfig::load_torque`]).
    pub fn set_load_torque(&mut self, tau: T) -> Result<(), PlantError> {
        if !tau.is_finite() {
            return Err(PlantError::NonFinite("load_torque"));
        }
        self.config.load_torque = tau;
        Ok(())
    }

    /// Sets the crank angle (rad) and speed (rad/s), sets both work integrals to zero and
    /// restarts the step-size control. The time is kept.
    pub fn set_state(&mut self, theta1: T, omega: T) -> Result<(), PlantError> {
        if !theta1.is_finite() {
            return Err(PlantError::NonFinite("theta1"));
        }
        if !omega.is_finite() {
            return Err(PlantError::NonFinite("omega"));
        }
        let (s, cth) = theta1.sin_cos();
        self.y = [theta1, omega, s, cth, self.model.rod_secant(s)];
        self.since_anchor = 0;
        self.a = self.model.reduced_sin_cos_sec(s, cth, self.y[4]).a;
        self.work = T::zero();
        self.work_other = T::zero();
        self.fsal = None;
        self.solver.reset();
        Ok(())
    }

    /// Sets the time, s (the disturbance is a function of it).
    pub fn set_time(&mut self, t: T) -> Result<(), PlantError> {
        if !t.is_finite() {
            return Err(PlantError::NonFinite("t"));
        }
        self.t = t;
        self.fsal = None;
        Ok(())
    }

    /// Holds `force` (N, on the slider) for `dt` seconds and integrates the plant over
    /// `[t, t + dt]`. On error the plant keeps the state and time from before the call.
    pub fn step(&mut self, force: T, dt: T) -> Result<(), PlantError> {
        if !dt.is_finite() {
            return Err(PlantError::NonFinite("dt"));
        }
        if dt <= T::zero() {
            return Err(PlantError::OutOfRange("dt"));
        }
        self.step_to(force, self.t + dt)
    }

    /// Holds `force` (N, on the slider) from the current time to `t1` (s, later than now).
    /// A runner that samples at `t_k = k dt` calls this with `t1 = (k + 1) dt`, so that the
    /// time does not accumulate the rounding of `t + dt` over many samples. On error the plant
    /// keeps the state and time from before the call.
    pub fn step_to(&mut self, force: T, t1: T) -> Result<(), PlantError> {
        if !force.is_finite() {
            return Err(PlantError::NonFinite("force"));
        }
        if !t1.is_finite() {
            return Err(PlantError::NonFinite("t1"));
        }
        let t0 = self.t;
        if t1 <= t0 {
            return Err(PlantError::OutOfRange("t1"));
        }
        let mut sys = ReducedRhs::new(
            &self.model,
            &self.config,
            self.disturbance.as_deref(),
            force,
            self.held,
        );
        let y0 = self.y;
        let quadrature = self.disturbance.is_some()
            || self.config.friction_viscous != T::zero()
            || self.config.friction_coulomb != T::zero()
            || self.held != T::zero();
        let mut dy = match self.fsal.filter(|f| f.quadrature == quadrature) {
            // The right-hand side is affine in the held force: switch it without evaluating.
            Some(f) => {
                let mut dy = f.dy;
                // Held force, disturbance and load enter affinely too.
                let dforce = force - f.force + self.held - f.held;
                let dload = self.config.load_torque - f.load;
                dy[1] += (dforce * f.da + dload) * f.inv_j;
                dy[5] += ((self.held - f.held) * f.da + dload) * y0[1];
                // sin, cos and sec were re-projected onto theta after the last sample.
                dy[2] = y0[3] * y0[1];
                dy[3] = -y0[2] * y0[1];
                dy[4] = self.model.rod_secant_rate(y0[2], y0[3], y0[4], y0[1]);
                dy
            }
            None => {
                self.own_evals += 1;
                let (d, p) = sys.eval(t0, &y0);
                [d[0], d[1], d[2], d[3], d[4], p]
            }
        };
        // Friction and disturbance: their work rides along as an extra state.
        let (mut y, work_other) = if quadrature {
            let mut y6 = [y0[0], y0[1], y0[2], y0[3], y0[4], self.work_other];
            self.solver
                .integrate_with_derivative(&mut sys, t0, t1, &mut y6, &mut dy)?;
            ([y6[0], y6[1], y6[2], y6[3], y6[4]], y6[5])
        } else {
            let mut y5 = y0;
            let mut d5 = [dy[0], dy[1], dy[2], dy[3], dy[4]];
            self.solver
                .integrate_with_derivative(&mut sys, t0, t1, &mut y5, &mut d5)?;
            dy[..5].copy_from_slice(&d5);
            let load_work = self.config.load_torque * (y5[0] - y0[0]);
            (y5, self.work_other + load_work)
        };
        // Project sin, cos and sec back onto the integrated angle (they agree with it to the
        // integration tolerance; this keeps them consistent with it from sample to sample).
        // The sine and cosine come from those of the last sample turned by the increment
        // (short Taylor series, exact to round-off for |dtheta| <= 0.1), with an exact
        // `sin_cos` every ANCHOR_EVERY samples so that the rounding cannot accumulate.
        let d = y[0] - y0[0];
        let (s, cth) = if self.since_anchor < ANCHOR_EVERY && d.abs() <= c(0.1) {
            self.since_anchor += 1;
            let (sd, cd) = sin_cos_small(d);
            (y0[2] * cd + y0[3] * sd, y0[3] * cd - y0[2] * sd)
        } else {
            self.since_anchor = 0;
            y[0].sin_cos()
        };
        y[2] = s;
        y[3] = cth;
        y[4] = self.model.rod_secant(s);
        let a1 = self.model.reduced_sin_cos_sec(s, cth, y[4]).a;
        self.work += force * (a1 - self.a);
        self.work_other = work_other;
        self.a = a1;
        self.y = y;
        self.t = t1;
        // The last evaluation of a successful call is the FSAL stage at the final state.
        self.fsal = if sys.last_theta == y[0] {
            Some(Fsal {
                dy,
                force,
                held: self.held,
                load: self.config.load_torque,
                quadrature,
                da: sys.last_da,
                inv_j: sys.last_inv_j,
            })
        } else {
            None
        };
        Ok(())
    }

    /// The mechanism model.
    pub fn model(&self) -> &SliderCrank<T> {
        &self.model
    }

    /// The settings.
    pub fn config(&self) -> &PlantConfig<T> {
        &self.config
    }

    /// Time, s.
    pub fn time(&self) -> T {
        self.t
    }

    /// Crank angle theta1, rad (continuous, not wrapped).
    pub fn theta(&self) -> T {
        self.y[0]
    }

    /// Crank speed, rad/s.
    pub fn omega(&self) -> T {
        self.y[1]
    }

    /// Positions, velocities and energy from one trigonometric evaluation.
    fn sample(&self) -> (Vector4<T>, Vector4<T>, T) {
        let (theta, omega) = (self.y[0], self.y[1]);
        let (s, cth, sec) = (self.y[2], self.y[3], self.y[4]);
        let k = self.model.kinematics_sin_cos_sec(theta, s, cth, sec);
        let r = self.model.reduced_sin_cos_sec(s, cth, sec);
        let e = c::<T>(0.5) * r.j * omega * omega + r.v;
        (k.q, k.dq * omega, e)
    }

    /// Positions in the paper's coordinates q = (theta1, theta2, theta3, a).
    pub fn q(&self) -> Vector4<T> {
        self.sample().0
    }

    /// Velocities in the paper's coordinates, `qd = dq/dtheta1 * omega`.
    pub fn qd(&self) -> Vector4<T> {
        self.sample().1
    }

    /// Positions and velocities together.
    pub fn state(&self) -> (Vector4<T>, Vector4<T>) {
        let (q, qd, _) = self.sample();
        (q, qd)
    }

    /// Total mechanical energy `1/2 J omega^2 + V`, J.
    pub fn energy(&self) -> T {
        self.sample().2
    }

    /// Work done by the input force F1 since the last [`set_state`](Self::set_state), J.
    pub fn work(&self) -> T {
        self.work
    }

    /// Work done by the disturbance, the load torque and friction since the last
    /// [`set_state`](Self::set_state), J (negative when they dissipate).
    pub fn work_other(&self) -> T {
        self.work_other
    }

    /// Crank acceleration (rad/s^2) the plant's equation gives now for a held `force`
    /// (including friction, load and the disturbance at the current time).
    pub fn acceleration(&self, force: T) -> T {
        // The same right-hand side the integration stages evaluate.
        let mut sys = ReducedRhs::new(
            &self.model,
            &self.config,
            self.disturbance.as_deref(),
            force,
            self.held,
        );
        sys.eval(self.t, &self.y).0[1]
    }

    /// Accelerations in the paper's coordinates for a held `force`:
    /// `qdd = dq/dtheta1 theta'' + d2q/dtheta1^2 theta'^2`.
    pub fn qdd(&self, force: T) -> Vector4<T> {
        let k = self.model.kinematics(self.y[0]);
        let w = self.y[1];
        k.dq * self.acceleration(force) + k.ddq * (w * w)
    }

    /// Integrator statistics (cumulative), including the plant's own evaluations.
    pub fn stats(&self) -> Stats {
        let mut s = self.solver.stats();
        s.rhs_evals += self.own_evals;
        s
    }
}

/// The reference-consistent initial state `(theta1, omega)` of the spec for a model: the
/// paper's reference `a_d(t) = 0.3 sin(2.5133 t) + 0.3` at t = 0 on the upper branch.
pub fn default_initial_state<T: Real>(model: &SliderCrank<T>) -> (T, T) {
    SineReference::paper().initial_state(model)
}

/// One recorded sample of an open-loop run (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OpenLoopSample<T> {
    /// Sample time, s.
    pub t: T,
    /// Positions q = (theta1, theta2, theta3, a); `q[0]` is the crank angle (not wrapped).
    pub q: [T; 4],
    /// Velocities qd; `qd[0]` is the crank speed.
    pub qd: [T; 4],
    /// Total energy, J.
    pub energy: T,
    /// Work of F1 since the start, J.
    pub work: T,
    /// Work of the disturbance, load and friction since the start, J.
    pub work_other: T,
}

/// The record of an open-loop run: `N + 1` samples at `t_k = t0 + k dt` in one array, and
/// the `N` forces, `force[k]` held on `[t_k, t_{k+1})`.
///
/// One array of samples rather than one array per signal, so that a loop of runs reuses the
/// freed memory instead of faulting it in again page by page (why: `docs/integrators.md`,
/// "Benchmarks").
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoopRun<T> {
    /// The samples (N + 1).
    pub samples: Vec<OpenLoopSample<T>>,
    /// The held forces, N (N).
    pub force: Vec<T>,
    /// Integrator statistics of the run.
    pub stats: Stats,
}

// By hand: the derive would ask for `T: Default`, which empty arrays do not need.
impl<T> Default for OpenLoopRun<T> {
    /// A run with no samples and no capacity (to be filled by [`run_open_loop_into`]).
    fn default() -> Self {
        Self {
            samples: Vec::new(),
            force: Vec::new(),
            stats: Stats::default(),
        }
    }
}

impl<T: Real> OpenLoopRun<T> {
    /// Number of samples (the forces are one fewer).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// One signal over the run, for example `run.signal(|s| s.energy)`.
    pub fn signal<'a, R>(
        &'a self,
        f: impl Fn(&OpenLoopSample<T>) -> R + 'a,
    ) -> impl Iterator<Item = R> + 'a {
        self.samples.iter().map(f)
    }

    /// Empties the record (keeping its capacity) and zeroes the statistics.
    pub fn clear(&mut self) {
        self.samples.clear();
        self.force.clear();
        self.stats = Stats::default();
    }

    /// Room for a run of `n` held forces (`n + 1` samples) without reallocating, or a memory
    /// error (never an abort).
    fn reserve(&mut self, n: usize) -> Result<(), PlantError> {
        if n > MAX_SAMPLES {
            return Err(PlantError::TooManySamples(n));
        }
        let bytes = (n + 1) * (size_of::<OpenLoopSample<T>>() + size_of::<T>());
        check_memory(bytes).map_err(PlantError::OutOfMemory)?;
        self.samples
            .try_reserve(n + 1)
            .and_then(|()| self.force.try_reserve(n))
            .map_err(|_| PlantError::OutOfMemory(bytes))
    }

    fn record(&mut self, plant: &Plant<T>) {
        let (q, qd, e) = plant.sample();
        self.samples.push(OpenLoopSample {
            t: plant.time(),
            q: [q[0], q[1], q[2], q[3]],
            qd: [qd[0], qd[1], qd[2], qd[3]],
            energy: e,
            work: plant.work(),
            work_other: plant.work_other(),
        });
    }
}

/// Runs a plant open loop from its current state: `force[k]` held for `dt` each.
/// Checks every force and `dt` before integrating anything. Two allocations, the samples and
/// the forces (see [`run_open_loop_into`] to reuse those of an earlier run).
pub fn run_open_loop<T: Real>(
    plant: &mut Plant<T>,
    force: &[T],
    dt: T,
) -> Result<OpenLoopRun<T>, PlantError> {
    // run_open_loop_into reserves the arrays once the arguments have passed.
    let mut run = OpenLoopRun::default();
    run_open_loop_into(plant, force, dt, &mut run)?;
    Ok(run)
}

/// [`run_open_loop`] into the arrays of `out`, which are cleared first and keep their
/// capacity: a loop of many runs (a parameter sweep in one thread) allocates nothing after
/// the first.
///
/// On an error `out` holds the samples up to the failing one (or nothing if the arguments were
/// rejected before integrating).
///
/// ```
/// use slidercrank_control::model::SliderCrank;
/// use slidercrank_sim::plant::{run_open_loop_into, OpenLoopRun, Plant, PlantConfig};
///
/// let mut out = OpenLoopRun::default();
/// for f in [0.0f64, 5.0, 10.0] {
///     let mut plant = Plant::new(SliderCrank::paper(), PlantConfig::default()).unwrap();
///     run_open_loop_into(&mut plant, &[f; 500], 1e-3, &mut out).unwrap();
///     assert_eq!(out.len(), 501);
/// }
/// ```
pub fn run_open_loop_into<T: Real>(
    plant: &mut Plant<T>,
    force: &[T],
    dt: T,
    out: &mut OpenLoopRun<T>,
) -> Result<(), PlantError> {
    let none = HeldInputs {
        load_torque: None,
        disturbance_force: None,
    };
    run_open_loop_disturbed_into(plant, force, &none, dt, out)
}

/// Per-sample disturbances of an open-loop run, each held over its sample like the force:
/// `None` leaves the plant's own (its configured load torque, no held disturbance force).
#[derive(Clone, Copy, Debug)]
pub struct HeldInputs<'a, T> {
    /// Load torque on the crank over sample `k`, N m (one value per force).
    pub load_torque: Option<&'a [T]>,
    /// Disturbance force on the slider over sample `k`, N (one value per force).
    pub disturbance_force: Option<&'a [T]>,
}

/// [`run_open_loop_into`] with per-sample load torques and disturbance forces (the replay of a
/// disturbed closed loop). Both tables, when given, hold one value per force.
pub fn run_open_loop_disturbed_into<T: Real>(
    plant: &mut Plant<T>,
    force: &[T],
    held: &HeldInputs<'_, T>,
    dt: T,
    out: &mut OpenLoopRun<T>,
) -> Result<(), PlantError> {
    out.clear();
    for (table, name) in [
        (held.load_torque, "load_torque"),
        (held.disturbance_force, "disturbance_force"),
    ] {
        if let Some(v) = table {
            if v.len() != force.len() {
                return Err(PlantError::OutOfRange(name));
            }
            if !v.iter().all(|x| x.is_finite()) {
                return Err(PlantError::NonFinite(name));
            }
        }
    }
    if !dt.is_finite() {
        return Err(PlantError::NonFinite("dt"));
    }
    if dt <= T::zero() {
        return Err(PlantError::OutOfRange("dt"));
    }
    if !force.iter().all(|f| f.is_finite()) {
        return Err(PlantError::NonFinite("force"));
    }
    out.reserve(force.len())?;
    let stats0 = plant.stats();
    let t_start = plant.time();
    out.record(plant);
    for (k, &f) in force.iter().enumerate() {
        // Sample times t_start + k dt, without accumulating t += dt.
        let t1 = t_start + c::<T>((k + 1) as f64) * dt;
        if t1 <= plant.time() {
            // dt below the resolution of the time at this t_start.
            return Err(PlantError::OutOfRange("dt"));
        }
        if let Some(v) = held.load_torque {
            plant.set_load_torque(v[k])?;
        }
        if let Some(v) = held.disturbance_force {
            plant.set_held_disturbance(v[k])?;
        }
        plant.step_to(f, t1)?;
        out.force.push(f);
        out.record(plant);
    }
    let s = plant.stats();
    out.stats = Stats {
        accepted: s.accepted - stats0.accepted,
        rejected: s.rejected - stats0.rejected,
        rhs_evals: s.rhs_evals - stats0.rhs_evals,
    };
    Ok(())
}

/// Open-loop simulation from `t = 0`: builds a plant, starts it at `(theta0, omega0)`
/// (each defaulting to the reference-consistent initial state of the spec) and holds
/// `force[k]` for `dt` each.
///
/// ```
/// use slidercrank_control::model::SliderCrank;
/// use slidercrank_sim::plant::{open_loop, PlantConfig};
///
/// let force = vec![0.0f64; 1000];
/// let run = open_loop(SliderCrank::paper(), PlantConfig::default(), &force, 1e-3, None, None)
///     .unwrap();
/// assert_eq!(run.len(), 1001);
/// // Free motion without friction conserves energy.
/// let (e0, e1) = (run.samples[0].energy, run.samples[1000].energy);
/// assert!((e1 - e0).abs() < 1e-9 * e0);
/// ```
pub fn open_loop<T: Real>(
    model: SliderCrank<T>,
    config: PlantConfig<T>,
    force: &[T],
    dt: T,
    theta0: Option<T>,
    omega0: Option<T>,
) -> Result<OpenLoopRun<T>, PlantError> {
    let mut plant = Plant::new(model, config)?;
    let (th, om) = default_initial_state(&model);
    plant.set_state(theta0.unwrap_or(th), omega0.unwrap_or(om))?;
    run_open_loop(&mut plant, force, dt)
}

#[cfg(test)]
mod tests;
