//! A PID controller on the slider error `e4 = a_d - a`, with anti-windup: the baseline everyone
//! knows.
//!
//! ```text
//! P = kp e4
//! D = kd de4,   de4 = da_d - qd4 (measured/observer velocity)
//!               or a first-order filtered difference of e4 (time constant tau)
//! F1 = limit(P + I + D)
//! ```
//!
//! The integral term `I` (kept in newtons, so that retuning `ki` does not make the output jump)
//! is advanced after the output by forward Euler, with one of two anti-windup schemes:
//!
//! * [`AntiWindup::Clamping`] (conditional integration): `I += ki e4 dt` unless the output is
//!   saturated and `e4` has the sign that would push it further into saturation;
//! * [`AntiWindup::BackCalculation`]: `I += dt (ki e4 + kt (F1 - (P + I + D)))`, which bleeds
//!   the integral off at rate `kt` while the limit is active.
//!
//! In both cases `I` is then clipped to [`PidConfig::integral_limit`]. Without a force limit
//! the output never saturates and both schemes are plain integration.
//!
//! The fault policy is that of [`crate::control`]: a non-finite input or result leaves the
//! state (integral, filter) untouched and returns the last safe output, flagged.
//!
//! ```
//! use slidercrank_control::control::{Controller, Measurement};
//! use slidercrank_control::pid::{Pid, PidConfig};
//! use slidercrank_control::reference::ReferenceSample;
//! use nalgebra::Vector4;
//!
//! let mut pid = Pid::<f64>::new(PidConfig::paper()).unwrap();
//! let r = ReferenceSample { a: 0.31, ..Default::default() };
//! let m = Measurement { q: Vector4::new(1.0, -0.5, -0.5, 0.30), qd: Vector4::zeros() };
//! let out = pid.update(&m, &r, 1e-3);
//! // First sample: I = 0, de4 = 0, so F1 = kp e4 = 300 * 0.01.
//! assert!((out.force - 3.0).abs() < 1e-12);
//! assert!((pid.parts().p - 3.0).abs() < 1e-12);
//! // The integral has moved by ki e4 dt = 1000 * 0.01 * 1e-3.
//! assert!((pid.parts().i_next - 0.01).abs() < 1e-12);
//! ```

use crate::control::{
    check_non_negative, check_positive, inputs_finite, ConfigError, ControlOutput, Controller,
    Fault, ForceLimit, Measurement, TUNED_FORCE_LIMIT,
};
use crate::reference::ReferenceSample;
use crate::{c, Real};

/// Where the derivative term takes the error rate from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Derivative<T> {
    /// `de4 = da_d - qd[3]`: the measured (observer) slider velocity.
    Measured,
    /// A first-order low-pass filtered backward difference of e4 with time constant `tau`
    /// (s, finite, > 0): `D_f += dt/(tau + dt) ((e4 - e4_prev)/dt - D_f)`; 0 on the first
    /// sample after a reset.
    FilteredDifference {
        /// Filter time constant, s.
        tau: T,
    },
}

/// Anti-windup scheme of the integral term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AntiWindup<T> {
    /// Conditional integration: stop integrating while saturated in the error's direction.
    Clamping,
    /// Back-calculation with tracking gain `kt` (1/s, finite, >= 0).
    BackCalculation {
        /// Tracking gain, 1/s.
        kt: T,
    },
}

/// Configuration of [`Pid`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidConfig<T: Real> {
    /// Proportional gain, N/m (finite, >= 0).
    pub kp: T,
    /// Integral gain, N/(m s) (finite, >= 0).
    pub ki: T,
    /// Derivative gain, N s/m (finite, >= 0).
    pub kd: T,
    /// Source of the error rate.
    pub derivative: Derivative<T>,
    /// Anti-windup scheme.
    pub anti_windup: AntiWindup<T>,
    /// Bound on the integral term, N (none by default).
    pub integral_limit: ForceLimit<T>,
    /// Actuator force limit.
    pub force_limit: ForceLimit<T>,
}

impl<T: Real> PidConfig<T> {
    /// Gains a reader of the paper would pick (the paper gives none, an assumption): a triple
    /// closed-loop pole at 10 rad/s on the nominal slider mass m3 = 1 kg,
    /// `kd = 3 w m3 = 30 N s/m`, `kp = 3 w^2 m3 = 300 N/m`, `ki = w^3 m3 = 1000 N/(m s)`;
    /// measured velocity, clamping anti-windup, no limits.
    pub fn paper() -> Self {
        PidConfig {
            kp: c(300.0),
            ki: c(1000.0),
            kd: c(30.0),
            derivative: Derivative::Measured,
            anti_windup: AntiWindup::Clamping,
            integral_limit: ForceLimit::none(),
            force_limit: ForceLimit::none(),
        }
    }

    /// The project's tuning (see `docs/baselines.md`): a triple pole at 32 rad/s on an
    /// effective slider mass of 16 kg (`kd = 3 w M = 1536 N s/m`, `kp = 3 w^2 M = 49152 N/m`,
    /// `ki = w^3 M = 524288 N/(m s)`), the stiffest placement of a scan that meets the
    /// criterion all tuned baselines share (in the runner with the tuned observer: peak force
    /// at most 40 N, also with 10 um slider noise, chattering with that noise at most
    /// 1000 N/s, peak force at most 60 N on a 30% heavier plant);
    /// measured velocity, back-calculation anti-windup (`kt = 50 1/s`), integral term bounded
    /// by 40 N; force limit [`TUNED_FORCE_LIMIT`].
    pub fn tuned() -> Self {
        PidConfig {
            kp: c(49152.0),
            ki: c(524288.0),
            kd: c(1536.0),
            derivative: Derivative::Measured,
            anti_windup: AntiWindup::BackCalculation { kt: c(50.0) },
            integral_limit: ForceLimit::new(c(TUNED_FORCE_LIMIT)).unwrap_or(ForceLimit::none()),
            force_limit: ForceLimit::new(c(TUNED_FORCE_LIMIT)).unwrap_or_default(),
        }
    }

    /// Checks the gains and the options.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_non_negative(self.kp, "kp")?;
        check_non_negative(self.ki, "ki")?;
        check_non_negative(self.kd, "kd")?;
        if let Derivative::FilteredDifference { tau } = self.derivative {
            check_positive(tau, "tau")?;
        }
        if let AntiWindup::BackCalculation { kt } = self.anti_windup {
            check_non_negative(kt, "kt")?;
        }
        Ok(())
    }
}

impl<T: Real> Default for PidConfig<T> {
    fn default() -> Self {
        Self::paper()
    }
}

/// The three terms of the last good sample, N (before the force limit), and the integral term
/// the next sample will use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidParts<T> {
    /// Proportional term.
    pub p: T,
    /// Integral term used by this sample.
    pub i: T,
    /// Derivative term.
    pub d: T,
    /// Integral term after this sample's anti-windup update.
    pub i_next: T,
}

/// PID with anti-windup on the slider error (see the [module documentation](self)).
///
/// [`ControlOutput::u_smc`] holds the whole PID sum before the limit, [`ControlOutput::u_nn`]
/// is 0; [`Pid::parts`] gives the P, I and D terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid<T: Real> {
    cfg: PidConfig<T>,
    integral: T,
    prev_e4: T,
    d_filt: T,
    have_prev: bool,
    parts: PidParts<T>,
    last: ControlOutput<T>,
}

impl<T: Real> Pid<T> {
    /// A controller from a checked configuration.
    pub fn new(cfg: PidConfig<T>) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let z = T::zero();
        Ok(Pid {
            cfg,
            integral: z,
            prev_e4: z,
            d_filt: z,
            have_prev: false,
            parts: PidParts {
                p: z,
                i: z,
                d: z,
                i_next: z,
            },
            last: ControlOutput::zero(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PidConfig<T> {
        &self.cfg
    }

    /// Replaces the configuration (checked first; the integral term, in newtons, is kept).
    pub fn set_config(&mut self, cfg: PidConfig<T>) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }

    /// The P, I and D terms of the last good sample.
    pub fn parts(&self) -> PidParts<T> {
        self.parts
    }

    /// The integral term the next sample will use, N.
    pub fn integral(&self) -> T {
        self.integral
    }
}

impl<T: Real> Controller<T> for Pid<T> {
    fn update(&mut self, m: &Measurement<T>, r: &ReferenceSample<T>, dt: T) -> ControlOutput<T> {
        if !inputs_finite(m, r, dt) {
            return self.last.held(Fault::NonFiniteInput);
        }
        let cfg = &self.cfg;
        let e4 = r.a - m.q[3];
        let (de4, d_filt) = match cfg.derivative {
            Derivative::Measured => (r.da - m.qd[3], self.d_filt),
            Derivative::FilteredDifference { tau } => {
                if self.have_prev {
                    let raw = (e4 - self.prev_e4) / dt;
                    let f = self.d_filt + dt / (tau + dt) * (raw - self.d_filt);
                    (f, f)
                } else {
                    (T::zero(), T::zero())
                }
            }
        };
        let p = cfg.kp * e4;
        let i = self.integral;
        let d = cfg.kd * de4;
        let u = p + i + d;
        let (force, saturated) = cfg.force_limit.apply(u);
        let i_raw = match cfg.anti_windup {
            AntiWindup::Clamping => {
                let winding = saturated && (e4 * u > T::zero());
                if winding {
                    i
                } else {
                    i + cfg.ki * e4 * dt
                }
            }
            AntiWindup::BackCalculation { kt } => i + dt * (cfg.ki * e4 + kt * (force - u)),
        };
        let (i_next, _) = cfg.integral_limit.apply(i_raw);
        let out = ControlOutput {
            force,
            u_smc: u,
            u_nn: T::zero(),
            e4,
            s4: T::zero(),
            weight_norm: T::zero(),
            saturated,
            fault: Fault::None,
        };
        if !out.is_finite() || !i_next.is_finite() || !d_filt.is_finite() {
            // The difference memory is what overflowed (after a finite but absurd error such
            // as 1e38 m) and would keep every later step non-finite: restart the derivative.
            self.have_prev = false;
            self.d_filt = T::zero();
            return self.last.held(Fault::NonFiniteOutput);
        }
        self.integral = i_next;
        self.prev_e4 = e4;
        self.d_filt = d_filt;
        self.have_prev = true;
        self.parts = PidParts { p, i, d, i_next };
        self.last = out;
        out
    }

    fn reset(&mut self) {
        let z = T::zero();
        self.integral = z;
        self.prev_e4 = z;
        self.d_filt = z;
        self.have_prev = false;
        self.parts = PidParts {
            p: z,
            i: z,
            d: z,
            i_next: z,
        };
        self.last = ControlOutput::zero();
    }
}

#[cfg(test)]
mod tests;
