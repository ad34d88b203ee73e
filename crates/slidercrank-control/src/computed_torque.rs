//! Computed-torque baselines after Sawada and Itamiya (2012), in two forms.
//!
//! * [`SlaveRowComputedTorque`]: the form the paper compares against, built on the slider row
//!   (row 4) of the four-coordinate model only:
//!
//!   ```text
//!   F1 = D44(q) (dda_d + kv de4 + kp e4) + sum_j C4j(q, qd) qd_j + g4(q)
//!   ```
//!
//!   with `e4 = a_d - a`, `de4 = da_d - qd4`. In this model `D44 = m3`, `C4j = 0` and `g4 = 0`
//!   (they are still evaluated from the model, so the form stays general). The law does not see
//!   the reaction of the linkage on the slider (the constraint forces), so it underestimates the
//!   inertia the slider actually feels, `J / a'^2 >= 3.5 kg` against `m3 = 1 kg` here, and has no
//!   authority at the dead centres. Its feedback does the real work.
//!
//! * [`FullComputedTorque`]: model-based computed torque on the nominal closed chain, in slider
//!   coordinates, through the exact reduced dynamics
//!   `J thetadd + 1/2 J' thetad^2 + V' = F1 a'` (`thetad` = crank speed, `'` = d/dtheta1).
//!   Away from the dead centres it imposes a desired slider acceleration
//!   `v = dda_d + kv de4 + kp e4` through `add = a'' thetad^2 + a' thetadd`, that is
//!   `thetadd_s = (v - a'' thetad^2) / a'`. Near the dead centres (`a' -> 0`) that inverse is
//!   singular, so the crank reference of [`crate::reference`] is tracked instead,
//!   `thetadd_c = alpha1_d + kv_c (omega1_d - thetad) + kp_c wrap(theta1_d - theta1)`.
//!   The two are blended by a smooth weight of `|a'|` (a C1 smoothstep, 0 for `|a'| <= blend_lo`,
//!   1 for `|a'| >= blend_hi`):
//!
//!   ```text
//!   sigma    = smoothstep((|a'| - blend_lo) / (blend_hi - blend_lo))
//!   thetadd* = sigma thetadd_s + (1 - sigma) thetadd_c
//!   tau*     = J thetadd* + 1/2 J' thetad^2 + V'
//!   F1       = a' tau* / (a'^2 + (1 - sigma) delta^2)
//!   ```
//!
//!   The last line is a damped least-squares inverse of `tau = F1 a'`, damped only where the
//!   crank-space law is active (`sigma < 1`): where `sigma = 1` it is the exact `tau*/a'`
//!   (`|a'| >= blend_hi > 0`, no division by zero), near the dead centres the force is bounded by
//!   `|tau*| / (2 delta)` and goes to zero with `a'`. With a perfect model and true velocities the
//!   law reproduces the reference up to the zero-order hold and the damping near the dead
//!   centres (the ideal reference of the reproduction).
//!
//! Both controllers follow the fault policy of [`crate::control`]: on a non-finite input (or a
//! non-finite result) they leave their state alone and return the last safe output with the
//! fault flag set.
//!
//! ```
//! use slidercrank_control::computed_torque::{FullComputedTorque, FullComputedTorqueConfig};
//! use slidercrank_control::control::{Controller, Fault, Measurement};
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_control::reference::SineReference;
//!
//! let mech = SliderCrank::<f64>::paper();
//! let reference = SineReference::paper();
//! let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::tuned()).unwrap();
//! // A plant exactly on the reference at t = 1 s (true velocities).
//! let r = reference.sample(&mech, 1.0);
//! let (q, qd) = mech.state_from_reduced(r.theta1, r.omega1);
//! let out = ct.update(&Measurement { q, qd }, &r, 1e-3);
//! assert_eq!(out.fault, Fault::None);
//! // On the reference the command is the inverse dynamics: F1 a' = J alpha1 + 1/2 J' omega1^2.
//! let red = mech.reduced(r.theta1);
//! let tau = red.j * r.alpha1 + 0.5 * red.dj * r.omega1 * r.omega1 + red.dv;
//! assert!((out.force * red.da - tau).abs() < 1e-9);
//! ```

use nalgebra::Vector4;

use crate::control::{
    check_non_negative, check_positive, inputs_finite, ConfigError, ControlOutput, Controller,
    Fault, ForceLimit, Measurement, TUNED_FORCE_LIMIT,
};
use crate::model::SliderCrank;
use crate::reference::ReferenceSample;
use crate::{c, Real};

/// Angle wrapped to `(-pi, pi]`.
fn wrap_angle<T: Real>(x: T) -> T {
    let (s, co) = x.native_sin_cos();
    s.atan2(co)
}

/// C1 smoothstep: 0 below 0, 1 above 1, `3x^2 - 2x^3` in between.
fn smoothstep<T: Real>(x: T) -> T {
    let x = x.max(T::zero()).min(T::one());
    x * x * (c::<T>(3.0) - c::<T>(2.0) * x)
}

// ---------------------------------------------------------------------------------------------
// (i) The paper's form: slider row of the model only.
// ---------------------------------------------------------------------------------------------

/// Configuration of [`SlaveRowComputedTorque`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlaveRowComputedTorqueConfig<T: Real> {
    /// Nominal model (only its slider row D44, C4j, g4 is used).
    pub model: SliderCrank<T>,
    /// Position gain kp, 1/s^2 (finite, > 0).
    pub kp: T,
    /// Velocity gain kv, 1/s (finite, > 0).
    pub kv: T,
    /// Actuator force limit.
    pub force_limit: ForceLimit<T>,
}

impl<T: Real> SlaveRowComputedTorqueConfig<T> {
    /// Gains a reader of the paper would pick (the paper gives none, an assumption): a
    /// critically damped error dynamics with natural frequency 10 rad/s on the nominal slider
    /// mass, `kp = 100 1/s^2`, `kv = 20 1/s`; paper model, no force limit.
    pub fn paper() -> Self {
        SlaveRowComputedTorqueConfig {
            model: SliderCrank::paper(),
            kp: c(100.0),
            kv: c(20.0),
            force_limit: ForceLimit::none(),
        }
    }

    /// The project's tuning (see `docs/baselines.md`): the stiffest gains that keep the peak
    /// force at or below 40 N (the force target of the proposed controller) on the nominal
    /// plant with true velocities, `kp = 1600 1/s^2`, `kv = 110 1/s` (natural frequency
    /// 40 rad/s and damping ratio 1.4 on the nominal 1 kg; the slider really feels at least
    /// 3.55 kg, so at most about 21 rad/s and 0.73 on the plant); paper model, force limit
    /// [`TUNED_FORCE_LIMIT`].
    pub fn tuned() -> Self {
        SlaveRowComputedTorqueConfig {
            kp: c(1600.0),
            kv: c(110.0),
            force_limit: ForceLimit::new(c(TUNED_FORCE_LIMIT)).unwrap_or_default(),
            ..Self::paper()
        }
    }

    /// Checks the gains.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive(self.kp, "kp")?;
        check_positive(self.kv, "kv")?;
        Ok(())
    }
}

impl<T: Real> Default for SlaveRowComputedTorqueConfig<T> {
    fn default() -> Self {
        Self::paper()
    }
}

/// Computed torque on the slider row of the model only (the paper's comparison, after Sawada
/// and Itamiya 2012): `F1 = D44 (dda_d + kv de4 + kp e4) + sum_j C4j qd_j + g4`.
///
/// [`ControlOutput::u_smc`] holds the feedback part `D44 (kv de4 + kp e4)`,
/// [`ControlOutput::u_nn`] the model part `D44 dda_d + C4. qd + g4`.
///
/// ```
/// use slidercrank_control::computed_torque::{SlaveRowComputedTorque, SlaveRowComputedTorqueConfig};
/// use slidercrank_control::control::{Controller, Measurement};
/// use slidercrank_control::reference::ReferenceSample;
/// use nalgebra::Vector4;
///
/// let mut ct = SlaveRowComputedTorque::<f32>::new(SlaveRowComputedTorqueConfig::paper()).unwrap();
/// let r = ReferenceSample { a: 0.31, dda: 0.5, ..Default::default() };
/// let m = Measurement { q: Vector4::new(1.0, -0.5, -0.5, 0.30), qd: Vector4::zeros() };
/// let out = ct.update(&m, &r, 1e-3);
/// // D44 = m3 = 1 kg: F1 = 0.5 + 100 * 0.01.
/// assert!((out.force - 1.5).abs() < 1e-5);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlaveRowComputedTorque<T: Real> {
    cfg: SlaveRowComputedTorqueConfig<T>,
    last: ControlOutput<T>,
}

impl<T: Real> SlaveRowComputedTorque<T> {
    /// A controller from a checked configuration.
    pub fn new(cfg: SlaveRowComputedTorqueConfig<T>) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(SlaveRowComputedTorque {
            cfg,
            last: ControlOutput::zero(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SlaveRowComputedTorqueConfig<T> {
        &self.cfg
    }

    /// Replaces the configuration (checked first; the state is kept).
    pub fn set_config(&mut self, cfg: SlaveRowComputedTorqueConfig<T>) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }
}

impl<T: Real> Controller<T> for SlaveRowComputedTorque<T> {
    fn update(&mut self, m: &Measurement<T>, r: &ReferenceSample<T>, dt: T) -> ControlOutput<T> {
        if !inputs_finite(m, r, dt) {
            return self.last.held(Fault::NonFiniteInput);
        }
        let model = &self.cfg.model;
        let d44 = model.mass_matrix(&m.q)[(3, 3)];
        let cq: Vector4<T> = model.coriolis(&m.q, &m.qd).row(3).transpose();
        let c4 = cq.dot(&m.qd);
        let g4 = model.gravity_vector(&m.q)[3];
        let e4 = r.a - m.q[3];
        let de4 = r.da - m.qd[3];
        let u_fb = d44 * (self.cfg.kv * de4 + self.cfg.kp * e4);
        let u_model = d44 * r.dda + c4 + g4;
        let (force, saturated) = self.cfg.force_limit.apply(u_fb + u_model);
        let out = ControlOutput {
            force,
            u_smc: u_fb,
            u_nn: u_model,
            e4,
            s4: T::zero(),
            weight_norm: T::zero(),
            saturated,
            fault: Fault::None,
        };
        if !out.is_finite() {
            return self.last.held(Fault::NonFiniteOutput);
        }
        self.last = out;
        out
    }

    fn reset(&mut self) {
        self.last = ControlOutput::zero();
    }
}

// ---------------------------------------------------------------------------------------------
// (ii) Full model-based computed torque on the closed chain.
// ---------------------------------------------------------------------------------------------

/// Configuration of [`FullComputedTorque`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullComputedTorqueConfig<T: Real> {
    /// Nominal model of the closed chain.
    pub model: SliderCrank<T>,
    /// Slider-space position gain kp, 1/s^2 (finite, > 0).
    pub kp: T,
    /// Slider-space velocity gain kv, 1/s (finite, > 0).
    pub kv: T,
    /// Crank-space position gain kp_c, 1/s^2 (finite, > 0), used near the dead centres.
    pub kp_crank: T,
    /// Crank-space velocity gain kv_c, 1/s (finite, > 0), used near the dead centres.
    pub kv_crank: T,
    /// `|a'|` (m/rad) at and below which only the crank-space law acts (finite, >= 0).
    pub blend_lo: T,
    /// `|a'|` (m/rad) at and above which only the slider-space law acts (finite, > blend_lo).
    pub blend_hi: T,
    /// Damping `delta` (m/rad) of the least-squares inverse of `tau = F1 a'` near the dead
    /// centres (finite, > 0).
    pub delta: T,
    /// Actuator force limit.
    pub force_limit: ForceLimit<T>,
}

impl<T: Real> FullComputedTorqueConfig<T> {
    /// Gains a reader of the paper would pick (an assumption, the paper has no such
    /// controller): the same error dynamics as [`SlaveRowComputedTorqueConfig::paper`],
    /// `kp = kp_c = 100 1/s^2`, `kv = kv_c = 20 1/s`; blend between `|a'|` = 0.02 and
    /// 0.06 m/rad (the peak `|a'|` is about 0.35 m/rad), `delta = 0.005 m/rad`; no force limit.
    pub fn paper() -> Self {
        FullComputedTorqueConfig {
            model: SliderCrank::paper(),
            kp: c(100.0),
            kv: c(20.0),
            kp_crank: c(100.0),
            kv_crank: c(20.0),
            blend_lo: c(0.02),
            blend_hi: c(0.06),
            delta: c(0.005),
            force_limit: ForceLimit::none(),
        }
    }

    /// The project's tuning (see `docs/baselines.md`): natural frequency 50 rad/s, critically
    /// damped, in both spaces (`kp = kp_c = 2500 1/s^2`, `kv = kv_c = 100 1/s`), same blend and
    /// damping as [`FullComputedTorqueConfig::paper`], force limit [`TUNED_FORCE_LIMIT`].
    pub fn tuned() -> Self {
        FullComputedTorqueConfig {
            kp: c(2500.0),
            kv: c(100.0),
            kp_crank: c(2500.0),
            kv_crank: c(100.0),
            force_limit: ForceLimit::new(c(TUNED_FORCE_LIMIT)).unwrap_or_default(),
            ..Self::paper()
        }
    }

    /// Checks the gains and the regularization.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive(self.kp, "kp")?;
        check_positive(self.kv, "kv")?;
        check_positive(self.kp_crank, "kp_crank")?;
        check_positive(self.kv_crank, "kv_crank")?;
        check_non_negative(self.blend_lo, "blend_lo")?;
        check_positive(self.blend_hi, "blend_hi")?;
        if self.blend_hi <= self.blend_lo {
            return Err(ConfigError::OutOfRange("blend_hi"));
        }
        check_positive(self.delta, "delta")?;
        Ok(())
    }
}

impl<T: Real> Default for FullComputedTorqueConfig<T> {
    fn default() -> Self {
        Self::paper()
    }
}

/// Full model-based computed torque on the nominal closed chain, regularized at the dead
/// centres (see the [module documentation](self) for the law).
///
/// The crank speed is taken from the measurement, `thetad = qd[0]` (the observer's estimate).
/// [`ControlOutput::u_nn`] holds the model (feed-forward) part, the force the law gives with
/// all feedback gains zero; [`ControlOutput::u_smc`] the rest (feedback), both before the limit.
/// [`ControlOutput::s4`] is 0 (no sliding variable); [`FullComputedTorque::last_blend`] gives
/// the blend weight sigma.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullComputedTorque<T: Real> {
    cfg: FullComputedTorqueConfig<T>,
    last: ControlOutput<T>,
    sigma: T,
}

impl<T: Real> FullComputedTorque<T> {
    /// A controller from a checked configuration.
    pub fn new(cfg: FullComputedTorqueConfig<T>) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(FullComputedTorque {
            cfg,
            last: ControlOutput::zero(),
            sigma: T::one(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FullComputedTorqueConfig<T> {
        &self.cfg
    }

    /// Replaces the configuration (checked first; the state is kept).
    pub fn set_config(&mut self, cfg: FullComputedTorqueConfig<T>) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }

    /// The blend weight sigma of the last good sample (1: slider space, 0: crank space).
    pub fn last_blend(&self) -> T {
        self.sigma
    }

    /// The force law before the limit: `(force, feed-forward part, sigma)`.
    fn law(&self, m: &Measurement<T>, r: &ReferenceSample<T>) -> (T, T, T) {
        let cfg = &self.cfg;
        let theta = m.q[0];
        let w = m.qd[0];
        let red = cfg.model.reduced(theta);
        let sigma = smoothstep((red.da.abs() - cfg.blend_lo) / (cfg.blend_hi - cfg.blend_lo));
        let one = T::one();
        // Slider space, weighted by sigma: where sigma > 0, |a'| > blend_lo >= 0; where
        // sigma = 0 (a' may be 0), a' is replaced by 1 so that the unused term stays finite
        // (a select, not a branch: the same arithmetic every step).
        let e4 = r.a - m.q[3];
        let de4 = r.da - m.qd[3];
        let centripetal = red.dda * w * w;
        let da_s = if sigma > T::zero() { red.da } else { one };
        let v = r.dda + cfg.kv * de4 + cfg.kp * e4;
        let (acc_s, acc_s_ff) = ((v - centripetal) / da_s, (r.dda - centripetal) / da_s);
        // Crank space (wrapped angle error: a whole-turn offset is not an error).
        let acc_c_ff = r.alpha1;
        let acc_c =
            acc_c_ff + cfg.kv_crank * (r.omega1 - w) + cfg.kp_crank * wrap_angle(r.theta1 - theta);
        let acc = sigma * acc_s + (one - sigma) * acc_c;
        let acc_ff = sigma * acc_s_ff + (one - sigma) * acc_c_ff;
        let bias = c::<T>(0.5) * red.dj * w * w + red.dv;
        let denom = red.da * red.da + (one - sigma) * cfg.delta * cfg.delta;
        let gain = red.da / denom;
        let force = gain * (red.j * acc + bias);
        let ff = gain * (red.j * acc_ff + bias);
        (force, ff, sigma)
    }
}

impl<T: Real> Controller<T> for FullComputedTorque<T> {
    fn update(&mut self, m: &Measurement<T>, r: &ReferenceSample<T>, dt: T) -> ControlOutput<T> {
        if !inputs_finite(m, r, dt) {
            return self.last.held(Fault::NonFiniteInput);
        }
        let (f, ff, sigma) = self.law(m, r);
        let (force, saturated) = self.cfg.force_limit.apply(f);
        let out = ControlOutput {
            force,
            u_smc: f - ff,
            u_nn: ff,
            e4: r.a - m.q[3],
            s4: T::zero(),
            weight_norm: T::zero(),
            saturated,
            fault: Fault::None,
        };
        if !out.is_finite() || !sigma.is_finite() {
            return self.last.held(Fault::NonFiniteOutput);
        }
        self.last = out;
        self.sigma = sigma;
        out
    }

    fn reset(&mut self) {
        self.last = ControlOutput::zero();
        self.sigma = T::one();
    }
}

#[cfg(test)]
mod tests;
