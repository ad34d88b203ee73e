//! The interface every controller of this crate shares.
//!
//! A controller is a plain struct built from a config. It is called once per sample with the
//! measurement (positions, and velocities from the observer or, for ablations, the true ones),
//! the reference sample and the sample time, and returns the force and its parts. All memory is
//! inside the struct; a step never allocates and its cost does not depend on the data.
//!
//! Fault policy (the same for every controller): if any input is NaN or infinite, or the
//! controller's own computation produces a non-finite value, the controller does not touch its
//! internal state, returns the last safe (finite, limited) force and reports
//! [`Fault::NonFiniteInput`] or [`Fault::NonFiniteOutput`]. It keeps doing so while the fault
//! persists and resumes normal operation with the next finite sample; [`Controller::reset`]
//! returns it to its initial state (last safe force 0).

use nalgebra::Vector4;

use crate::reference::ReferenceSample;
use crate::Real;

/// Actuator limit of every controller's `tuned()` configuration, N (so that the tuned
/// controllers are compared on the same actuator).
pub const TUNED_FORCE_LIMIT: f64 = 40.0;

/// What a controller measures at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement<T: Real> {
    /// Positions q = (theta1, theta2, theta3, a), rad and m.
    pub q: Vector4<T>,
    /// Velocities qd (observer estimate, or the true ones in ablations), rad/s and m/s.
    pub qd: Vector4<T>,
}

/// Why an output is the held last safe value instead of a new one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Fault {
    /// Normal operation.
    #[default]
    None,
    /// An input (measurement, reference or dt) was NaN or infinite, or dt <= 0.
    NonFiniteInput,
    /// The controller's own computation gave a non-finite value.
    NonFiniteOutput,
    /// The observer's gates rejected the measurement (not finite, off the stroke, off the
    /// mechanism's closure, or too far from the prediction): the estimate is the model's
    /// prediction and the controller ran on it ([`crate::observer::Gate`]).
    MeasurementRejected,
}

/// One controller output: the force applied to the slider and its parts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput<T> {
    /// The slider force F1 actually commanded (after the force limit), N.
    pub force: T,
    /// Sliding-mode (or, for baselines, feedback) part before the limit, N.
    pub u_smc: T,
    /// Neural-network (or model-based feed-forward) part before the limit, N.
    pub u_nn: T,
    /// Slider tracking error e4 = a_d - a, m.
    pub e4: T,
    /// Sliding variable s4 = de4 + lambda e4, m/s (0 for controllers without one).
    pub s4: T,
    /// Norm of the adapted weights (0 for controllers without any).
    pub weight_norm: T,
    /// Whether the force limit clipped the output.
    pub saturated: bool,
    /// Fault status of this sample.
    pub fault: Fault,
}

impl<T: Real> ControlOutput<T> {
    /// The initial (reset) output: force 0, all parts 0, no fault.
    pub fn zero() -> Self {
        let z = T::zero();
        ControlOutput {
            force: z,
            u_smc: z,
            u_nn: z,
            e4: z,
            s4: z,
            weight_norm: z,
            saturated: false,
            fault: Fault::None,
        }
    }

    /// This output held with the fault flag set (the fault policy above).
    pub fn held(&self, fault: Fault) -> Self {
        ControlOutput { fault, ..*self }
    }

    /// Whether every numeric field is finite.
    pub fn is_finite(&self) -> bool {
        self.force.is_finite()
            && self.u_smc.is_finite()
            && self.u_nn.is_finite()
            && self.e4.is_finite()
            && self.s4.is_finite()
            && self.weight_norm.is_finite()
    }
}

/// A fixed-step slider-force controller.
pub trait Controller<T: Real> {
    /// One sample: returns the force to hold until the next sample.
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &ReferenceSample<T>,
        dt: T,
    ) -> ControlOutput<T>;

    /// Returns the controller to its initial state (memories, adapted weights, last output).
    fn reset(&mut self);
}

/// A controller borrowed mutably is a controller (so a caller can keep and inspect it).
impl<T: Real, C: Controller<T> + ?Sized> Controller<T> for &mut C {
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &ReferenceSample<T>,
        dt: T,
    ) -> ControlOutput<T> {
        (**self).update(measurement, reference, dt)
    }

    fn reset(&mut self) {
        (**self).reset();
    }
}

/// A symmetric actuator force limit |F1| <= max, N. `None`-like behaviour with infinity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceLimit<T> {
    max: T,
}

impl<T: Real> ForceLimit<T> {
    /// A limit of `max` newtons; `max` must be positive (infinity means no limit).
    pub fn new(max: T) -> Option<Self> {
        (max > T::zero()).then_some(ForceLimit { max })
    }

    /// No limit.
    pub fn none() -> Self {
        ForceLimit {
            max: T::max_value().unwrap_or(T::one() / T::zero()),
        }
    }

    /// The limit, N.
    pub fn max(&self) -> T {
        self.max
    }

    /// Clips `f` to the limit; returns the clipped value and whether it was clipped.
    pub fn apply(&self, f: T) -> (T, bool) {
        if f > self.max {
            (self.max, true)
        } else if f < -self.max {
            (-self.max, true)
        } else {
            (f, false)
        }
    }
}

impl<T: Real> Default for ForceLimit<T> {
    fn default() -> Self {
        Self::none()
    }
}

/// Whether every input of a controller step is finite (and dt positive).
pub(crate) fn inputs_finite<T: Real>(m: &Measurement<T>, r: &ReferenceSample<T>, dt: T) -> bool {
    m.q.iter().all(|v| v.is_finite())
        && m.qd.iter().all(|v| v.is_finite())
        && [r.t, r.a, r.da, r.dda, r.theta1, r.omega1, r.alpha1, dt]
            .iter()
            .all(|v| v.is_finite())
        && dt > T::zero()
}

/// Why a controller or observer configuration was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigError {
    /// The named parameter is NaN or infinite.
    NonFinite(&'static str),
    /// The named parameter must be strictly positive.
    NotPositive(&'static str),
    /// The named parameter must not be negative.
    Negative(&'static str),
    /// The named parameter is outside its documented range.
    OutOfRange(&'static str),
    /// The embedded model's parameters are invalid.
    Model(crate::model::ModelError),
}

impl ConfigError {
    /// The name of the offending parameter, where there is one.
    pub fn argument(&self) -> Option<&'static str> {
        match *self {
            ConfigError::NonFinite(n)
            | ConfigError::NotPositive(n)
            | ConfigError::Negative(n)
            | ConfigError::OutOfRange(n) => Some(n),
            ConfigError::Model(m) => m.argument(),
        }
    }
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            ConfigError::NonFinite(n) => write!(f, "{n} must be finite (got NaN or infinity)"),
            ConfigError::NotPositive(n) => write!(f, "{n} must be strictly positive"),
            ConfigError::Negative(n) => write!(f, "{n} must not be negative"),
            ConfigError::OutOfRange(n) => write!(f, "{n} is outside its allowed range"),
            ConfigError::Model(m) => write!(f, "{m}"),
        }
    }
}

impl From<crate::model::ModelError> for ConfigError {
    fn from(e: crate::model::ModelError) -> Self {
        ConfigError::Model(e)
    }
}

/// Checks that `v` is finite and `> 0`, naming it in the error.
pub(crate) fn check_positive<T: Real>(v: T, name: &'static str) -> Result<(), ConfigError> {
    if !v.is_finite() {
        Err(ConfigError::NonFinite(name))
    } else if v <= T::zero() {
        Err(ConfigError::NotPositive(name))
    } else {
        Ok(())
    }
}

/// Checks that `v` is finite and `>= 0`, naming it in the error.
pub(crate) fn check_non_negative<T: Real>(v: T, name: &'static str) -> Result<(), ConfigError> {
    if !v.is_finite() {
        Err(ConfigError::NonFinite(name))
    } else if v < T::zero() {
        Err(ConfigError::Negative(name))
    } else {
        Ok(())
    }
}
