//! The sliding-mode controller of eq. (36) on the slider coordinate.
//!
//! Errors and sliding variable (eqs. 39–41, with the paper's `Phi` written `lambda`):
//!
//! ```text
//! e4  = a_d - a,   de4 = da_d - qd4,   s4 = de4 + lambda e4 + z
//! U_smc = ka sw(sigma) + kb s4,   sigma = s4 (usual law) or ds4 (paper-literal eq. 36)
//! ```
//!
//! `z` is the integral term of the surface (a departure from the paper, off by default:
//! `lambda_i = 0` gives the paper's `s4 = de4 + lambda e4` exactly). With `lambda_i > 0`
//! (1/s^2) it is the clamped running sum
//!
//! ```text
//! z_k = clip(z_{k-1} + lambda_i e4_k dt, -z_max, z_max),   z_max = integral_limit
//! ```
//!
//! with conditional integration as anti-windup: while the force is clipped by the limit and
//! the error pushes it further the same way (`e4 u > 0`), `z` keeps its previous value.
//! On the surface `s4 = 0` the error obeys `dde4 + lambda de4 + lambda_i e4 = 0`, so a
//! constant disturbance force leaves no steady-state error (without `z` it leaves
//! `e4 = d / (kb lambda)`).
//!
//! Sign: a positive slider force accelerates the slider (`d a''/d F1 = a'(theta)^2 / J >= 0`
//! in the reduced dynamics), so it makes `ds4 = dde4 + lambda de4` more negative: positive
//! gains drive `s4` to zero.
//!
//! `ds4` needs the slider acceleration error, which is not measured; it is estimated as a
//! backward difference of `s4`, low-pass filtered with time constant `tau_f`
//! (backward-Euler discretization):
//!
//! ```text
//! raw_k  = (s4_k - s4_{k-1}) / dt        (0 on the first sample after reset)
//! ds4_k  = ds4_{k-1} + dt / (tau_f + dt) (raw_k - ds4_{k-1})
//! ```
//!
//! `sw` is the sign function or a boundary-layer saturation ([`Switching`]). The output is
//! clipped to the force limit; the fault policy of [`crate::control`] applies.
//!
//! ```
//! use slidercrank_control::control::{Controller, Measurement};
//! use slidercrank_control::reference::ReferenceSample;
//! use slidercrank_control::smc::{Smc, SmcConfig};
//! use nalgebra::Vector4;
//! let mut smc = Smc::new(SmcConfig::<f64>::tuned()).unwrap();
//! let m = Measurement { q: Vector4::new(0.0, 0.0, 0.0, 0.29), qd: Vector4::zeros() };
//! let r = ReferenceSample { a: 0.3, ..Default::default() };
//! let out = smc.update(&m, &r, 1e-3);
//! assert!(out.e4 > 0.0 && out.force > 0.0); // slider behind: push it forward
//! assert!(out.force.abs() <= SmcConfig::<f64>::tuned().force_limit.max());
//! ```

use crate::control::{
    check_non_negative, check_positive, inputs_finite, ConfigError, ControlOutput, Controller,
    Fault, ForceLimit, Measurement, TUNED_FORCE_LIMIT,
};
use crate::observer::gt;
use crate::observer::Switching;
use crate::reference::ReferenceSample;
use crate::{c, Real};

/// Which variable the switching term acts on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SlidingLaw {
    /// `ka sw(s4) + kb s4`: the usual sliding-mode law.
    #[default]
    Usual,
    /// `ka sw(ds4) + kb s4`: eq. (36) as printed, with `ds4` estimated by a filtered
    /// backward difference.
    PaperLiteral,
}

/// Sliding-mode controller configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcConfig<T> {
    /// Slope of the sliding surface `s4 = de4 + lambda e4` (the paper's `Phi`), 1/s; `> 0`.
    pub lambda: T,
    /// Switching gain, N; `>= 0`.
    pub ka: T,
    /// Linear gain on `s4`, N s/m; `>= 0`.
    pub kb: T,
    /// Usual or paper-literal law.
    pub law: SlidingLaw,
    /// Switching function (for `Usual`, the boundary layer is in m/s; for `PaperLiteral`,
    /// in m/s^2).
    pub switching: Switching<T>,
    /// Time constant of the low-pass filter on the backward difference of `s4`, s; `>= 0`
    /// (0: unfiltered). Only used by [`SlidingLaw::PaperLiteral`].
    pub ds4_filter: T,
    /// Integral gain of the surface `s4 = de4 + lambda e4 + z`, `z = clip(lambda_i int e4)`,
    /// 1/s^2; `>= 0` (0: no integral term, the paper's surface).
    pub lambda_i: T,
    /// Bound of the integral term `|z| <= integral_limit`, m/s; `> 0` (`inf`: unbounded).
    pub integral_limit: T,
    /// Actuator force limit.
    pub force_limit: ForceLimit<T>,
}

/// Default bound of the surface's integral term, m/s (40 N at `kb = 400 N s/m`).
pub const DEFAULT_INTEGRAL_LIMIT: f64 = 0.1;

impl<T: Real> SmcConfig<T> {
    /// Eq. (36) as printed: `ka = kb = 0.01`, sign of `ds4`, no force limit.
    ///
    /// The paper does not give `Phi`; `lambda = 10 /s` is chosen: four times the reference
    /// frequency 2.5133 rad/s, so the sliding surface is fast compared with the reference and
    /// slow compared with the 1 kHz sample rate. `ds4` is filtered with `tau_f = 5 ms`.
    ///
    /// ```
    /// let cfg = slidercrank_control::smc::SmcConfig::<f64>::paper();
    /// assert_eq!((cfg.ka, cfg.kb), (0.01, 0.01));
    /// ```
    pub fn paper() -> Self {
        SmcConfig {
            lambda: c(10.0),
            ka: c(0.01),
            kb: c(0.01),
            law: SlidingLaw::PaperLiteral,
            switching: Switching::Sign,
            ds4_filter: c(5e-3),
            lambda_i: T::zero(),
            integral_limit: c(DEFAULT_INTEGRAL_LIMIT),
            force_limit: ForceLimit::none(),
        }
    }

    /// The project's tuning (see `docs/controllers.md`): `lambda = 20 /s`, `kb = 150 N s/m`,
    /// `ka = 5 N` on `sat(s4 / 0.02 m/s)`, force limit 40 N.
    ///
    /// ```
    /// let cfg = slidercrank_control::smc::SmcConfig::<f32>::tuned();
    /// assert!(cfg.validate().is_ok());
    /// ```
    pub fn tuned() -> Self {
        SmcConfig {
            lambda: c(20.0),
            ka: c(5.0),
            kb: c(150.0),
            law: SlidingLaw::Usual,
            switching: Switching::Saturation {
                boundary_layer: c(0.02),
            },
            ds4_filter: c(5e-3),
            lambda_i: T::zero(),
            integral_limit: c(DEFAULT_INTEGRAL_LIMIT),
            force_limit: ForceLimit::new(c(TUNED_FORCE_LIMIT)).unwrap_or_default(),
        }
    }

    /// Checks the gains.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive(self.lambda, "lambda")?;
        check_non_negative(self.ka, "ka")?;
        check_non_negative(self.kb, "kb")?;
        check_non_negative(self.ds4_filter, "ds4_filter")?;
        check_non_negative(self.lambda_i, "lambda_i")?;
        // `inf` is allowed (no bound); NaN and values <= 0 are not.
        if !gt(self.integral_limit, T::zero()) {
            return Err(ConfigError::NotPositive("integral_limit"));
        }
        self.switching.validate("boundary_layer")?;
        if !gt(self.force_limit.max(), T::zero()) {
            return Err(ConfigError::NotPositive("force_limit"));
        }
        Ok(())
    }

    /// Evaluates the law for the errors `e4`, `de4` from the filter state `state`; returns
    /// the parts and the next state (nothing is changed: the caller commits).
    pub fn evaluate(
        &self,
        state: &SmcState<T>,
        e4: T,
        de4: T,
        dt: T,
    ) -> (SmcParts<T>, SmcState<T>) {
        // The integral term only exists with lambda_i > 0, so that lambda_i = 0 computes the
        // paper's surface exactly (no `+ 0`).
        let (s4, z) = if gt(self.lambda_i, T::zero()) {
            let lim = self.integral_limit;
            let z = state.z + self.lambda_i * e4 * dt;
            // The clip by comparisons (`max`/`min` are calls on a Cortex-M).
            let z = if z > lim {
                lim
            } else if z < -lim {
                -lim
            } else {
                z
            };
            (de4 + self.lambda * e4 + z, z)
        } else {
            (de4 + self.lambda * e4, T::zero())
        };
        // Backward difference, low-pass filtered; zero on the first sample after reset.
        let ds4 = if state.primed {
            let raw = (s4 - state.s4_prev) / dt;
            let alpha = dt / (self.ds4_filter + dt);
            state.ds4 + alpha * (raw - state.ds4)
        } else {
            T::zero()
        };
        let sigma = match self.law {
            SlidingLaw::Usual => s4,
            SlidingLaw::PaperLiteral => ds4,
        };
        let u = self.ka * self.switching.apply(sigma) + self.kb * s4;
        (
            SmcParts {
                e4,
                de4,
                s4,
                ds4,
                u,
            },
            SmcState {
                s4_prev: s4,
                ds4,
                z,
                primed: true,
            },
        )
    }
}

impl<T: Real> Default for SmcConfig<T> {
    fn default() -> Self {
        Self::tuned()
    }
}

/// The memory of the law: previous `s4` and the filtered `ds4`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcState<T> {
    /// `s4` of the previous sample.
    pub s4_prev: T,
    /// Filtered estimate of `ds4`.
    pub ds4: T,
    /// Integral term of the surface, m/s (0 without one).
    pub z: T,
    /// Whether `s4_prev` is valid (false after reset).
    pub primed: bool,
}

impl<T: Real> SmcState<T> {
    /// The reset state.
    pub fn new() -> Self {
        SmcState {
            s4_prev: T::zero(),
            ds4: T::zero(),
            z: T::zero(),
            primed: false,
        }
    }

    /// Anti-windup by conditional integration: `self` (the state after a sample) with the
    /// integral term of `prev` (the state before it) when the force was clipped and the
    /// error `e4` pushed the law's output `u` further out (`e4 u > 0`).
    pub fn with_anti_windup(self, prev: &SmcState<T>, saturated: bool, e4: T, u: T) -> Self {
        if saturated && e4 * u > T::zero() {
            SmcState { z: prev.z, ..self }
        } else {
            self
        }
    }
}

impl<T: Real> Default for SmcState<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// The parts of one evaluation of the law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcParts<T> {
    /// `e4 = a_d - a`, m.
    pub e4: T,
    /// `de4 = da_d - qd4`, m/s.
    pub de4: T,
    /// `s4 = de4 + lambda e4`, m/s.
    pub s4: T,
    /// Filtered estimate of `ds4`, m/s^2.
    pub ds4: T,
    /// `U_smc`, N (before the force limit).
    pub u: T,
}

/// The sliding-mode controller (implements [`Controller`]; `u_nn = 0`).
#[derive(Clone, Copy, Debug)]
pub struct Smc<T: Real> {
    cfg: SmcConfig<T>,
    state: SmcState<T>,
    last: ControlOutput<T>,
}

impl<T: Real> Smc<T> {
    /// A controller with a validated configuration.
    pub fn new(cfg: SmcConfig<T>) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Smc {
            cfg,
            state: SmcState::new(),
            last: ControlOutput::zero(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SmcConfig<T> {
        &self.cfg
    }

    /// Replaces the configuration (validated); the state is kept.
    pub fn set_config(&mut self, cfg: SmcConfig<T>) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }

    /// The filter state.
    pub fn state(&self) -> &SmcState<T> {
        &self.state
    }

    /// The last safe output.
    pub fn last(&self) -> &ControlOutput<T> {
        &self.last
    }
}

/// The slider errors `(e4, de4)` from a measurement and a reference sample.
#[inline]
pub fn slider_errors<T: Real>(m: &Measurement<T>, r: &ReferenceSample<T>) -> (T, T) {
    (r.a - m.q[3], r.da - m.qd[3])
}

impl<T: Real> Controller<T> for Smc<T> {
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &ReferenceSample<T>,
        dt: T,
    ) -> ControlOutput<T> {
        if !inputs_finite(measurement, reference, dt) {
            let mut out = self.last;
            out.fault = Fault::NonFiniteInput;
            return out;
        }
        let (e4, de4) = slider_errors(measurement, reference);
        let (parts, next) = self.cfg.evaluate(&self.state, e4, de4, dt);
        if !(parts.u.is_finite() && parts.s4.is_finite() && parts.ds4.is_finite()) {
            let mut out = self.last;
            out.fault = Fault::NonFiniteOutput;
            return out;
        }
        let (force, saturated) = self.cfg.force_limit.apply(parts.u);
        self.state = next.with_anti_windup(&self.state, saturated, e4, parts.u);
        self.last = ControlOutput {
            force,
            u_smc: parts.u,
            u_nn: T::zero(),
            e4,
            s4: parts.s4,
            weight_norm: T::zero(),
            saturated,
            fault: Fault::None,
        };
        self.last
    }

    fn reset(&mut self) {
        self.state = SmcState::new();
        self.last = ControlOutput::zero();
    }
}

#[cfg(test)]
mod tests;
