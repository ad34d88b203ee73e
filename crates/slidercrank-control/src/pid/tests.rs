use super::*;
use crate::test_support::check_fault_policy;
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
