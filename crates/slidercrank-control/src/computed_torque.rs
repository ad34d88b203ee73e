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
    Fault, ForceLimit, Measurement,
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
    /// 3.55 kg, so at most about 21 rad/s and 0.73 on the plant); paper model, no force limit.
    pub fn tuned() -> Self {
        SlaveRowComputedTorqueConfig {
            kp: c(1600.0),
            kv: c(110.0),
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
    /// damping as [`FullComputedTorqueConfig::paper`].
    pub fn tuned() -> Self {
        FullComputedTorqueConfig {
            kp: c(2500.0),
            kv: c(100.0),
            kp_crank: c(2500.0),
            kv_crank: c(100.0),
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

/// A small closed-loop harness for the baselines' tests: the exact reduced plant
/// `J thetadd + 1/2 J' thetad^2 + V' = F1 a'` integrated by one classical RK4 step per sample
/// with the force held (zero-order hold), the controller fed the true positions and velocities
/// (`qd = dq/dtheta1 * omega`) and the paper's reference.
#[cfg(test)]
pub(crate) mod testsim {
    use super::*;
    use crate::reference::SineReference;

    /// Metrics over the evaluation window.
    #[derive(Clone, Copy, Debug)]
    pub struct Stats {
        /// RMS of e4 over the window, m.
        pub rms_e4: f64,
        /// Max |e4| over the window, m.
        pub max_e4: f64,
        /// Max |F1| over the window, N.
        pub max_f: f64,
        /// RMS F1 over the window, N.
        pub rms_f: f64,
        /// Max |theta1_d - theta1| over the window, rad.
        pub max_theta: f64,
        /// Samples flagged with a fault over the whole run.
        pub faults: usize,
        /// Samples saturated over the whole run.
        pub saturated: usize,
    }

    fn to_f64<T: Real>(x: T) -> f64 {
        nalgebra::try_convert::<T, f64>(x).unwrap_or(f64::NAN)
    }

    /// Runs `ctrl` on `plant` from the reference's initial state for `t_final` seconds at
    /// sample time `dt`; metrics over `t >= t_from`. `nominal` is the model the reference is
    /// evaluated with (in `T`).
    pub fn run<T: Real, C: Controller<T>>(
        ctrl: &mut C,
        plant: &SliderCrank<f64>,
        nominal: &SliderCrank<T>,
        t_final: f64,
        dt: f64,
        t_from: f64,
    ) -> Stats {
        let refr_t = SineReference::<T>::paper();
        let refr = SineReference::<f64>::paper();
        let (mut th, mut om) = refr.initial_state(plant);
        let n = (t_final / dt).round() as usize;
        let (mut se2, mut sf2, mut cnt) = (0.0, 0.0, 0usize);
        let mut st = Stats {
            rms_e4: 0.0,
            max_e4: 0.0,
            max_f: 0.0,
            rms_f: 0.0,
            max_theta: 0.0,
            faults: 0,
            saturated: 0,
        };
        let f = |th: f64, om: f64, force: f64| (om, plant.reduced_acceleration(th, om, force, 0.0));
        for k in 0..n {
            let t = k as f64 * dt;
            let r = refr_t.sample(nominal, c::<T>(t));
            let (q, qd) = plant.state_from_reduced(th, om);
            let m = Measurement {
                q: q.map(|v| c::<T>(v)),
                qd: qd.map(|v| c::<T>(v)),
            };
            let out = ctrl.update(&m, &r, c::<T>(dt));
            let force = to_f64(out.force);
            if out.fault != Fault::None {
                st.faults += 1;
            }
            if out.saturated {
                st.saturated += 1;
            }
            if t >= t_from - 1e-12 {
                let rf = refr.sample(plant, t);
                let e4 = rf.a - q[3];
                se2 += e4 * e4;
                sf2 += force * force;
                cnt += 1;
                st.max_e4 = st.max_e4.max(e4.abs());
                st.max_f = st.max_f.max(force.abs());
                st.max_theta = st.max_theta.max(wrap_angle(rf.theta1 - th).abs());
            }
            // One RK4 step with the force held.
            let (k1a, k1b) = f(th, om, force);
            let (k2a, k2b) = f(th + 0.5 * dt * k1a, om + 0.5 * dt * k1b, force);
            let (k3a, k3b) = f(th + 0.5 * dt * k2a, om + 0.5 * dt * k2b, force);
            let (k4a, k4b) = f(th + dt * k3a, om + dt * k3b, force);
            th += dt / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            om += dt / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b);
            if !(th.is_finite() && om.is_finite()) {
                st.rms_e4 = f64::INFINITY;
                return st;
            }
        }
        let cnt = cnt.max(1) as f64;
        st.rms_e4 = (se2 / cnt).sqrt();
        st.rms_f = (sf2 / cnt).sqrt();
        st
    }

    /// A measurement and reference on the paper's trajectory at time `t` (in `T`).
    pub fn on_reference<T: Real>(t: f64) -> (Measurement<T>, ReferenceSample<T>) {
        let mech = SliderCrank::<T>::paper();
        let r = SineReference::<T>::paper().sample(&mech, c::<T>(t));
        // A small offset so that the feedback terms are exercised.
        let (q, qd) = mech.state_from_reduced(r.theta1 + c::<T>(0.01), r.omega1);
        (Measurement { q, qd }, r)
    }

    /// The fault policy of `crate::control` for any controller built by `make` (with a force
    /// limit `limit`): non-finite inputs hold the last safe output and flag the fault; huge
    /// finite inputs give a finite, limited output; `reset` restores the initial behaviour.
    pub fn check_fault_policy<T: Real, C: Controller<T>>(make: impl Fn() -> C, limit: T) {
        let dt = c::<T>(1e-3);
        let mut ctrl = make();
        let mut last = ControlOutput::<T>::zero();
        for k in 0..50 {
            let (m, r) = on_reference::<T>(0.3 + 1e-3 * k as f64);
            last = ctrl.update(&m, &r, dt);
            assert_eq!(last.fault, Fault::None);
            assert!(last.force.is_finite() && last.force.abs() <= limit);
        }
        let (m0, r0) = on_reference::<T>(0.35);
        let nan = T::zero() / T::zero();
        let inf = T::one() / T::zero();
        // Non-finite measurements, references and sample times.
        let mut bad = [(m0, r0, dt); 7];
        bad[0].0.q[3] = nan;
        bad[1].0.qd[0] = inf;
        bad[2].0.q[0] = -inf;
        bad[3].1.a = nan;
        bad[4].1.alpha1 = inf;
        bad[5].2 = nan;
        bad[6].2 = T::zero();
        for (m, r, h) in bad.iter() {
            let out = ctrl.update(m, r, *h);
            assert_eq!(out.fault, Fault::NonFiniteInput);
            assert_eq!(out.force, last.force, "held output");
            assert!(out.force.is_finite() && out.force.abs() <= limit);
        }
        // Huge finite inputs: finite and limited, whatever the fault flag says.
        let big = T::max_value().unwrap_or(inf) * c::<T>(0.5);
        for v in [c::<T>(1e6), c::<T>(1e30), big, -big] {
            let mut m = m0;
            m.q[3] = v;
            m.qd[3] = v;
            m.qd[0] = v;
            let out = ctrl.update(&m, &r0, dt);
            assert!(
                out.force.is_finite() && out.force.abs() <= limit,
                "huge {v:?}"
            );
            if out.fault != Fault::None {
                assert_eq!(out.fault, Fault::NonFiniteOutput);
            }
        }
        // Recovers with the next finite sample (finite output, no fault) ...
        let out = ctrl.update(&m0, &r0, dt);
        assert_eq!(out.fault, Fault::None);
        assert!(out.force.is_finite() && out.force.abs() <= limit);
        // ... and after reset behaves exactly like a new controller.
        ctrl.reset();
        let mut fresh = make();
        for k in 0..20 {
            let (m, r) = on_reference::<T>(0.5 + 1e-3 * k as f64);
            let a = ctrl.update(&m, &r, dt);
            let b = fresh.update(&m, &r, dt);
            assert_eq!(a, b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testsim::{check_fault_policy, run};
    use super::*;
    use crate::model::Params;

    fn heavy() -> SliderCrank<f64> {
        SliderCrank::new(Params::paper().scaled_inertia(1.3)).unwrap()
    }

    /// With a perfect model and true velocities the full computed torque is the ideal
    /// reference: what remains is the zero-order hold (the force is computed at the sample and
    /// held for 1 ms while the inverse dynamics change) and the damping near the dead centres.
    /// Measured: RMS e4 about 0.4 um, max about 1 um. Bounds: RMS 2 um, max 5 um (a tenth of
    /// the 0.2 mm RMS target of the proposed controller would be 20 um); the force must stay
    /// within 10% of the inverse dynamics' 22.6 N peak.
    #[test]
    fn full_ct_tracks_nominal_plant_f64() {
        let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
        let s = run(
            &mut ct,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        std::println!("full CT tuned, nominal: {s:?}");
        assert!(s.rms_e4 < 2e-6, "{s:?}");
        assert!(s.max_e4 < 5e-6, "{s:?}");
        assert!(s.max_f < 25.0, "{s:?}");
        assert!(s.max_theta < 1e-4, "{s:?}");
        assert_eq!(s.faults, 0);
    }

    /// The paper preset (10 rad/s) is slower but still follows closely on the nominal plant.
    #[test]
    fn full_ct_paper_preset_tracks() {
        let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::paper()).unwrap();
        let s = run(
            &mut ct,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        std::println!("full CT paper, nominal: {s:?}");
        assert!(s.rms_e4 < 1e-4 && s.max_e4 < 3e-4, "{s:?}");
        assert!(s.max_f < 30.0, "{s:?}");
    }

    /// With the true inertias 30% above the nominal ones the tuned full computed torque loses
    /// accuracy (the feed-forward is 30% short) but stays far below the 0.5 mm RMS target.
    #[test]
    fn full_ct_with_heavier_plant() {
        let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
        let s = run(&mut ct, &heavy(), &SliderCrank::paper(), 10.0, 1e-3, 2.5);
        std::println!("full CT tuned, heavy: {s:?}");
        assert!(s.rms_e4 < 1e-4 && s.max_e4 < 2e-4, "{s:?}");
        assert!(s.max_f < 40.0, "{s:?}");
    }

    /// f32: the controller in single precision (plant in f64). The reference's crank angle is
    /// unwrapped (up to about 26 rad over 10 s), so its f32 rounding (about 2e-6 rad, 1 um
    /// at the slider) sets the floor.
    #[test]
    fn full_ct_tracks_f32() {
        let mut ct = FullComputedTorque::<f32>::new(FullComputedTorqueConfig::tuned()).unwrap();
        let s = run(
            &mut ct,
            &SliderCrank::paper(),
            &SliderCrank::<f32>::paper(),
            10.0,
            1e-3,
            2.5,
        );
        std::println!("full CT tuned f32: {s:?}");
        assert!(s.rms_e4 < 2e-5 && s.max_e4 < 1e-4, "{s:?}");
        assert!(s.max_f < 25.0, "{s:?}");
    }

    /// The slider-row form is blind to the linkage: it tracks only through its feedback, so
    /// its error is orders of magnitude above the full form's. Tuned (40 rad/s nominal):
    /// measured RMS about 5.3 mm, max about 20 mm, peak force 39.7 N (it was tuned to 40 N).
    /// Bounds: RMS 6 mm, max 25 mm, force 40 N.
    #[test]
    fn slave_row_ct_bounded_and_worse_than_full() {
        let mut ct =
            SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f64>::tuned()).unwrap();
        let s = run(
            &mut ct,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        std::println!("slave-row CT tuned: {s:?}");
        assert!(s.rms_e4 < 6e-3 && s.max_e4 < 2.5e-2, "{s:?}");
        assert!(s.max_f <= 40.0, "{s:?}");
        let mut full = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
        let f = run(
            &mut full,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        assert!(s.rms_e4 > 100.0 * f.rms_e4);
        // The paper preset (10 rad/s on 1 kg) stays bounded but is far off: RMS about 5 cm.
        let mut p =
            SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f64>::paper()).unwrap();
        let sp = run(
            &mut p,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        std::println!("slave-row CT paper: {sp:?}");
        assert!(sp.rms_e4 < 0.1 && sp.max_f < 30.0, "{sp:?}");
        assert!(sp.rms_e4 > s.rms_e4);
    }

    /// f32 variant of the slider-row form: same numbers as f64 to a few percent.
    #[test]
    fn slave_row_ct_f32() {
        let mut ct =
            SlaveRowComputedTorque::<f32>::new(SlaveRowComputedTorqueConfig::tuned()).unwrap();
        let s = run(
            &mut ct,
            &SliderCrank::paper(),
            &SliderCrank::<f32>::paper(),
            10.0,
            1e-3,
            2.5,
        );
        let mut c64 =
            SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f64>::tuned()).unwrap();
        let d = run(
            &mut c64,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        assert!((s.rms_e4 - d.rms_e4).abs() < 0.02 * d.rms_e4, "{s:?} {d:?}");
    }

    /// The slider-row law is literally D44 (dda_d + kv de4 + kp e4) + C4 qd + g4, with the
    /// model's D44 = m3 (here changed to 2 kg) and C4 = g4 = 0 (also with gravity on).
    #[test]
    fn slave_row_law_uses_row_four() {
        let mut p = Params::paper();
        p.m3 = 2.0;
        p.gravity = 9.81;
        let cfg = SlaveRowComputedTorqueConfig {
            model: SliderCrank::new(p).unwrap(),
            kp: 50.0,
            kv: 7.0,
            force_limit: ForceLimit::none(),
        };
        let mut ct = SlaveRowComputedTorque::new(cfg).unwrap();
        let (m, r) = super::testsim::on_reference::<f64>(0.7);
        let out = ct.update(&m, &r, 1e-3);
        let e4 = r.a - m.q[3];
        let de4 = r.da - m.qd[3];
        let expect = 2.0 * (r.dda + 7.0 * de4 + 50.0 * e4);
        assert!((out.force - expect).abs() < 1e-12 * expect.abs().max(1.0));
        assert!((out.u_smc + out.u_nn - out.force).abs() < 1e-12);
    }

    /// On the reference (true state, sigma = 1) the full law is the inverse dynamics, and its
    /// feed-forward part carries all of it; near a dead centre the damped inverse is bounded.
    #[test]
    fn full_ct_is_inverse_dynamics_on_reference() {
        let mech = SliderCrank::<f64>::paper();
        let refr = crate::reference::SineReference::<f64>::paper();
        let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
        let mut n_blend = 0;
        for k in 0..2500 {
            let t = 1e-3 * k as f64;
            let r = refr.sample(&mech, t);
            let (q, qd) = mech.state_from_reduced(r.theta1, r.omega1);
            let out = ct.update(&Measurement { q, qd }, &r, 1e-3);
            let red = mech.reduced(r.theta1);
            let tau = red.j * r.alpha1 + 0.5 * red.dj * r.omega1 * r.omega1;
            if ct.last_blend() == 1.0 {
                assert!((out.force * red.da - tau).abs() < 1e-9, "t={t}");
                assert!(out.u_smc.abs() < 1e-9, "t={t}");
            } else {
                n_blend += 1;
                assert!(
                    out.force.abs()
                        <= tau.abs() / (2.0 * 0.005 * (1.0 - ct.last_blend()).sqrt()) + 1e-9
                );
            }
        }
        // Both dead centres are passed in one period: the blend is used.
        assert!(n_blend > 50, "{n_blend}");
    }

    /// A whole-turn offset of the crank is not an error for the crank-space law.
    #[test]
    fn full_ct_wraps_crank_error() {
        let mech = SliderCrank::<f64>::paper();
        let refr = crate::reference::SineReference::<f64>::paper();
        let mut a = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
        let mut b = a;
        // t where the blend is active (near the first bottom dead centre).
        let t = (1.5 * core::f64::consts::PI) / refr.omega;
        let r = refr.sample(&mech, t);
        let (q, qd) = mech.state_from_reduced(r.theta1 + 0.003, r.omega1);
        let mut q2 = q;
        q2[0] += 2.0 * core::f64::consts::PI;
        let fa = a.update(&Measurement { q, qd }, &r, 1e-3);
        let fb = b.update(&Measurement { q: q2, qd }, &r, 1e-3);
        assert!(a.last_blend() < 1.0);
        assert!((fa.force - fb.force).abs() < 1e-9 * fa.force.abs().max(1.0));
    }

    #[test]
    fn fault_policy_both_forms() {
        let lim = 50.0;
        check_fault_policy(
            || {
                let mut cfg = FullComputedTorqueConfig::<f64>::tuned();
                cfg.force_limit = ForceLimit::new(lim).unwrap();
                FullComputedTorque::new(cfg).unwrap()
            },
            lim,
        );
        check_fault_policy(
            || {
                let mut cfg = SlaveRowComputedTorqueConfig::<f64>::tuned();
                cfg.force_limit = ForceLimit::new(lim).unwrap();
                SlaveRowComputedTorque::new(cfg).unwrap()
            },
            lim,
        );
        check_fault_policy(
            || {
                let mut cfg = FullComputedTorqueConfig::<f32>::tuned();
                cfg.force_limit = ForceLimit::new(50.0).unwrap();
                FullComputedTorque::new(cfg).unwrap()
            },
            50.0f32,
        );
        check_fault_policy(
            || {
                let mut cfg = SlaveRowComputedTorqueConfig::<f32>::tuned();
                cfg.force_limit = ForceLimit::new(50.0).unwrap();
                SlaveRowComputedTorque::new(cfg).unwrap()
            },
            50.0f32,
        );
    }

    /// A tight force limit holds in closed loop and is reported.
    #[test]
    fn force_limit_holds_in_closed_loop() {
        for lim in [5.0, 15.0] {
            let mut cfg = FullComputedTorqueConfig::<f64>::tuned();
            cfg.force_limit = ForceLimit::new(lim).unwrap();
            let mut ct = FullComputedTorque::new(cfg).unwrap();
            let s = run(
                &mut ct,
                &SliderCrank::paper(),
                &SliderCrank::paper(),
                10.0,
                1e-3,
                0.0,
            );
            assert!(s.max_f <= lim && s.saturated > 0, "{s:?}");
            let mut cfg = SlaveRowComputedTorqueConfig::<f64>::tuned();
            cfg.force_limit = ForceLimit::new(lim).unwrap();
            let mut ct = SlaveRowComputedTorque::new(cfg).unwrap();
            let s = run(
                &mut ct,
                &SliderCrank::paper(),
                &SliderCrank::paper(),
                10.0,
                1e-3,
                0.0,
            );
            assert!(s.max_f <= lim && s.saturated > 0, "{s:?}");
        }
    }

    #[test]
    fn config_validation() {
        let mut f = FullComputedTorqueConfig::<f64>::tuned();
        f.kp = f64::NAN;
        assert_eq!(
            FullComputedTorque::new(f).unwrap_err(),
            ConfigError::NonFinite("kp")
        );
        let mut f = FullComputedTorqueConfig::<f64>::tuned();
        f.blend_hi = f.blend_lo;
        assert_eq!(
            FullComputedTorque::new(f).unwrap_err(),
            ConfigError::OutOfRange("blend_hi")
        );
        let mut f = FullComputedTorqueConfig::<f64>::tuned();
        f.delta = 0.0;
        assert_eq!(
            FullComputedTorque::new(f).unwrap_err(),
            ConfigError::NotPositive("delta")
        );
        let mut f = FullComputedTorqueConfig::<f64>::tuned();
        f.blend_lo = -1.0;
        assert_eq!(f.validate().unwrap_err(), ConfigError::Negative("blend_lo"));
        let mut s = SlaveRowComputedTorqueConfig::<f32>::paper();
        s.kv = -1.0;
        assert_eq!(
            SlaveRowComputedTorque::new(s).unwrap_err(),
            ConfigError::NotPositive("kv")
        );
        // set_config rejects a bad config and keeps the old one.
        let mut ct =
            SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f32>::paper()).unwrap();
        assert!(ct.set_config(s).is_err());
        assert_eq!(ct.config().kv, 20.0);
    }
}
