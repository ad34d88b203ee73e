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
    Fault, ForceLimit, Measurement,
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
    /// by 40 N; no force limit.
    pub fn tuned() -> Self {
        PidConfig {
            kp: c(49152.0),
            ki: c(524288.0),
            kd: c(1536.0),
            derivative: Derivative::Measured,
            anti_windup: AntiWindup::BackCalculation { kt: c(50.0) },
            integral_limit: ForceLimit::new(c(40.0)).unwrap_or(ForceLimit::none()),
            force_limit: ForceLimit::none(),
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
mod tests {
    use super::*;
    use crate::computed_torque::testsim::{check_fault_policy, run};
    use crate::model::SliderCrank;
    use nalgebra::Vector4;

    fn meas(a: f64, va: f64) -> Measurement<f64> {
        Measurement {
            q: Vector4::new(1.0, -0.5, -0.5, a),
            qd: Vector4::new(0.0, 0.0, 0.0, va),
        }
    }

    fn refr(a: f64, va: f64) -> ReferenceSample<f64> {
        ReferenceSample {
            a,
            da: va,
            ..Default::default()
        }
    }

    /// Tuned PID on the nominal plant with true velocities. Measured (2026-12-12): RMS e4
    /// about 80 um, max about 0.37 mm, peak force about 34 N. Bounds: RMS 0.15 mm, max 0.6 mm,
    /// force 40 N (the shared tuning criterion).
    #[test]
    fn tuned_closed_loop_bounds_f64() {
        let mut pid = Pid::new(PidConfig::<f64>::tuned()).unwrap();
        let s = run(
            &mut pid,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        std::println!("pid tuned: {s:?}");
        assert!(s.rms_e4 < 1.5e-4 && s.max_e4 < 6e-4, "{s:?}");
        assert!(s.max_f <= 40.0, "{s:?}");
        assert_eq!(s.faults, 0);
    }

    /// The same in f32 (controller in f32, plant in f64): within 5% of the f64 RMS.
    #[test]
    fn tuned_closed_loop_f32() {
        let mut p32 = Pid::new(PidConfig::<f32>::tuned()).unwrap();
        let s = run(
            &mut p32,
            &SliderCrank::paper(),
            &SliderCrank::<f32>::paper(),
            10.0,
            1e-3,
            2.5,
        );
        let mut p64 = Pid::new(PidConfig::<f64>::tuned()).unwrap();
        let d = run(
            &mut p64,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        assert!((s.rms_e4 - d.rms_e4).abs() < 0.05 * d.rms_e4, "{s:?} {d:?}");
        assert!(s.max_f <= 40.0);
    }

    /// The paper preset (a triple pole at 10 rad/s on the 1 kg slider mass) sees a mass at
    /// least 3.5 times larger and is poorly damped: it stays bounded but tracks badly
    /// (measured RMS about 6 cm, peak force about 95 N). The bounds only say "did not diverge".
    #[test]
    fn paper_preset_bounded() {
        let mut pid = Pid::new(PidConfig::<f64>::paper()).unwrap();
        let s = run(
            &mut pid,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            2.5,
        );
        std::println!("pid paper: {s:?}");
        assert!(s.rms_e4 < 0.1 && s.max_f < 150.0, "{s:?}");
    }

    /// Conditional integration does not integrate while saturated in the error's direction,
    /// so after a long saturation the output leaves the limit as soon as the error reverses;
    /// with back-calculation the integral settles at a bounded value; plain integration
    /// (back-calculation with kt = 0, no integral bound) winds up and takes long to recover.
    #[test]
    fn anti_windup_schemes() {
        let lim = 5.0;
        let base = PidConfig {
            kp: 100.0,
            ki: 1000.0,
            kd: 0.0,
            derivative: Derivative::Measured,
            anti_windup: AntiWindup::Clamping,
            integral_limit: ForceLimit::none(),
            force_limit: ForceLimit::new(lim).unwrap(),
        };
        let recover = |cfg: PidConfig<f64>| {
            let mut pid = Pid::new(cfg).unwrap();
            // 2 s with e4 = +0.1 m (saturated at +5 N).
            for _ in 0..2000 {
                let out = pid.update(&meas(0.2, 0.0), &refr(0.3, 0.0), 1e-3);
                assert!(out.force <= lim && out.saturated);
            }
            let i_wound = pid.integral();
            // Then e4 = -0.01 m: samples until the force turns negative.
            let mut n = 0;
            while pid.update(&meas(0.31, 0.0), &refr(0.3, 0.0), 1e-3).force >= 0.0 && n < 100_000 {
                n += 1;
            }
            (i_wound, n)
        };
        let (i_clamp, n_clamp) = recover(base);
        assert_eq!(i_clamp, 0.0);
        assert_eq!(n_clamp, 0);
        let (i_bc, n_bc) = recover(PidConfig {
            anti_windup: AntiWindup::BackCalculation { kt: 50.0 },
            ..base
        });
        // Equilibrium of dI = ki e + kt (F - u): u - F = ki e / kt = 2 N, so I = 5 + 2 - 10.
        assert!((i_bc - (-3.0)).abs() < 1e-6, "{i_bc}");
        assert!(n_bc <= 1, "{n_bc}");
        let (i_wu, n_wu) = recover(PidConfig {
            anti_windup: AntiWindup::BackCalculation { kt: 0.0 },
            ..base
        });
        assert!((i_wu - 200.0).abs() < 1e-6, "{i_wu}");
        assert!(n_wu > 1000, "{n_wu}");
        // The integral bound caps plain integration too.
        let (i_cap, _) = recover(PidConfig {
            anti_windup: AntiWindup::BackCalculation { kt: 0.0 },
            integral_limit: ForceLimit::new(8.0).unwrap(),
            ..base
        });
        assert_eq!(i_cap, 8.0);
    }

    /// The filtered difference converges to the error's rate on a ramp (first sample: 0).
    #[test]
    fn filtered_difference_derivative() {
        let cfg = PidConfig {
            kp: 0.0,
            ki: 0.0,
            kd: 2.0,
            derivative: Derivative::FilteredDifference { tau: 0.01 },
            ..PidConfig::<f64>::paper()
        };
        let mut pid = Pid::new(cfg).unwrap();
        let dt = 1e-3;
        let rate = 0.05; // e4 grows at 5 cm/s
        let mut last = 0.0;
        for k in 0..200 {
            let e = rate * k as f64 * dt;
            // The measured velocity is wrong on purpose: it must not be used.
            let out = pid.update(&meas(0.3 - e, 7.0), &refr(0.3, 0.0), dt);
            if k == 0 {
                assert_eq!(out.force, 0.0);
            }
            last = out.force;
        }
        // After 20 time constants the filter has converged: D = kd * rate.
        assert!((last - 2.0 * rate).abs() < 1e-9, "{last}");
        // Measured mode uses da_d - qd4.
        let mut pm = Pid::new(PidConfig {
            derivative: Derivative::Measured,
            ..cfg
        })
        .unwrap();
        let out = pm.update(&meas(0.3, 0.25), &refr(0.3, 0.5), dt);
        assert!((out.force - 2.0 * 0.25).abs() < 1e-12);
    }

    #[test]
    fn fault_policy() {
        check_fault_policy(
            || {
                let mut cfg = PidConfig::<f64>::tuned();
                cfg.force_limit = ForceLimit::new(50.0).unwrap();
                Pid::new(cfg).unwrap()
            },
            50.0,
        );
        check_fault_policy(
            || {
                let mut cfg = PidConfig::<f32>::tuned();
                cfg.derivative = Derivative::FilteredDifference { tau: 0.005 };
                cfg.anti_windup = AntiWindup::Clamping;
                cfg.force_limit = ForceLimit::new(50.0).unwrap();
                Pid::new(cfg).unwrap()
            },
            50.0f32,
        );
    }

    /// A held (faulted) sample does not advance the integral.
    #[test]
    fn fault_leaves_integral_untouched() {
        let mut pid = Pid::new(PidConfig::<f64>::paper()).unwrap();
        pid.update(&meas(0.29, 0.0), &refr(0.3, 0.0), 1e-3);
        let i = pid.integral();
        let out = pid.update(&meas(f64::NAN, 0.0), &refr(0.3, 0.0), 1e-3);
        assert_eq!(out.fault, Fault::NonFiniteInput);
        assert_eq!(pid.integral(), i);
    }

    #[test]
    fn force_limit_holds_in_closed_loop() {
        let mut cfg = PidConfig::<f64>::tuned();
        cfg.force_limit = ForceLimit::new(15.0).unwrap();
        let mut pid = Pid::new(cfg).unwrap();
        let s = run(
            &mut pid,
            &SliderCrank::paper(),
            &SliderCrank::paper(),
            10.0,
            1e-3,
            0.0,
        );
        assert!(s.max_f <= 15.0 && s.saturated > 0, "{s:?}");
    }

    #[test]
    fn config_validation() {
        let mut cfg = PidConfig::<f64>::tuned();
        cfg.kp = f64::INFINITY;
        assert_eq!(Pid::new(cfg).unwrap_err(), ConfigError::NonFinite("kp"));
        let mut cfg = PidConfig::<f64>::tuned();
        cfg.ki = -1.0;
        assert_eq!(Pid::new(cfg).unwrap_err(), ConfigError::Negative("ki"));
        let mut cfg = PidConfig::<f32>::tuned();
        cfg.derivative = Derivative::FilteredDifference { tau: 0.0 };
        assert_eq!(Pid::new(cfg).unwrap_err(), ConfigError::NotPositive("tau"));
        let mut cfg = PidConfig::<f32>::tuned();
        cfg.anti_windup = AntiWindup::BackCalculation { kt: f32::NAN };
        assert_eq!(cfg.validate().unwrap_err(), ConfigError::NonFinite("kt"));
        let mut pid = Pid::new(PidConfig::<f32>::tuned()).unwrap();
        assert!(pid.set_config(cfg).is_err());
        assert_eq!(*pid.config(), PidConfig::<f32>::tuned());
    }
}
