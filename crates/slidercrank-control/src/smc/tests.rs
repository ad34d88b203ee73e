use super::*;
use crate::model::SliderCrank;
use nalgebra::Vector4;

fn meas(a: f64, da: f64) -> Measurement<f64> {
    Measurement {
        q: Vector4::new(0.0, 0.0, 0.0, a),
        qd: Vector4::new(0.0, 0.0, 0.0, da),
    }
}

fn refs(a: f64, da: f64) -> ReferenceSample<f64> {
    ReferenceSample {
        a,
        da,
        ..Default::default()
    }
}

#[test]
fn positive_force_reduces_the_slider_error_acceleration() {
    // e4'' = a_d'' - a'': a positive force must increase a'' (and so reduce e4'') at every
    // crank angle away from the dead centres, which is what positive ka, kb rely on.
    let mech = SliderCrank::<f64>::paper();
    for i in 0..64 {
        let th = -3.1 + 6.2 * (i as f64) / 63.0;
        let om = -3.0;
        let r = mech.reduced(th);
        let add = |f: f64| r.da * mech.reduced_acceleration(th, om, f, 0.0) + r.dda * om * om;
        let gain = add(1.0) - add(0.0);
        assert!(gain >= 0.0, "theta {th}: da''/dF = {gain}");
        assert!((gain - r.da * r.da / r.j).abs() < 1e-12);
    }
}

#[test]
fn usual_law_values() {
    let cfg = SmcConfig {
        lambda: 10.0,
        ka: 2.0,
        kb: 100.0,
        law: SlidingLaw::Usual,
        switching: Switching::Sign,
        ds4_filter: 0.0,
        lambda_i: 0.0,
        integral_limit: f64::INFINITY,
        force_limit: ForceLimit::none(),
    };
    let mut smc = Smc::new(cfg).unwrap();
    let out = smc.update(&meas(0.29, 0.1), &refs(0.3, 0.15), 1e-3);
    let s4 = 0.05 + 10.0 * 0.01;
    assert!((out.s4 - s4).abs() < 1e-15);
    assert!((out.u_smc - (2.0 + 100.0 * s4)).abs() < 1e-12);
    assert_eq!(out.force, out.u_smc);
    assert_eq!(out.u_nn, 0.0);
    let out = smc.update(&meas(0.31, 0.1), &refs(0.3, 0.0), 1e-3);
    assert!(out.force < 0.0);
}

#[test]
fn paper_literal_law_estimates_ds4() {
    // s4(t) = 0.5 t^2 -> ds4 = t; the filtered backward difference lags by about tau_f + dt/2.
    let mut cfg = SmcConfig::<f64>::paper();
    cfg.ds4_filter = 2e-3;
    let st0 = SmcState::default();
    let dt = 1e-3;
    let mut st = st0;
    let mut last = cfg.evaluate(&st0, 0.0, 0.0, dt).0;
    for k in 0..1000 {
        let t = k as f64 * dt;
        let (p, n) = cfg.evaluate(&st, 0.0, 0.5 * t * t, dt);
        st = n;
        last = p;
    }
    let t = 0.999;
    let expect = t - (2e-3 + 0.5e-3);
    assert!((last.ds4 - expect).abs() < 1e-6, "{} vs {expect}", last.ds4);
    // ka sgn(ds4) + kb s4.
    assert!((last.u - (0.01 + 0.01 * 0.5 * t * t)).abs() < 1e-12);
}

#[test]
fn force_limit_is_respected() {
    let mut smc = Smc::new(SmcConfig::<f64>::tuned()).unwrap();
    let lim = smc.config().force_limit.max();
    for (a, da) in [(0.0, -10.0), (0.6, 10.0), (1e200, 1e200), (-1e300, 0.0)] {
        let out = smc.update(&meas(a, da), &refs(0.3, 0.0), 1e-3);
        assert!(out.force.is_finite() && out.force.abs() <= lim, "{out:?}");
        assert!(out.saturated);
    }
}

#[test]
fn non_finite_inputs_hold_last_output_and_reset_recovers() {
    let mut smc = Smc::new(SmcConfig::<f64>::tuned()).unwrap();
    let good = smc.update(&meas(0.29, 0.0), &refs(0.3, 0.0), 1e-3);
    assert_eq!(good.fault, Fault::None);
    let st = *smc.state();
    let nan = f64::NAN;
    let bad_ref = ReferenceSample {
        dda: f64::INFINITY,
        ..refs(0.3, 0.0)
    };
    for (m, r, dt) in [
        (meas(nan, 0.0), refs(0.3, 0.0), 1e-3),
        (meas(0.3, f64::NEG_INFINITY), refs(0.3, 0.0), 1e-3),
        (meas(0.3, 0.0), bad_ref, 1e-3),
        (meas(0.3, 0.0), refs(0.3, 0.0), 0.0),
        (meas(0.3, 0.0), refs(0.3, 0.0), nan),
    ] {
        let out = smc.update(&m, &r, dt);
        assert_eq!(out.fault, Fault::NonFiniteInput);
        assert_eq!(out.force, good.force);
        assert_eq!(*smc.state(), st);
    }
    // Overflow inside the law (finite inputs): held with NonFiniteOutput.
    let out = smc.update(&meas(-1e308, -1e308), &refs(1e308, 1e308), 1e-3);
    assert_eq!(out.fault, Fault::NonFiniteOutput);
    assert_eq!(out.force, good.force);
    // The next finite sample is processed normally.
    let out = smc.update(&meas(0.31, 0.0), &refs(0.3, 0.0), 1e-3);
    assert_eq!(out.fault, Fault::None);
    assert!(out.force < 0.0);
    smc.reset();
    assert_eq!(*smc.last(), ControlOutput::default());
    assert_eq!(*smc.state(), SmcState::default());
}

#[test]
fn config_errors_name_the_argument() {
    let mut cfg = SmcConfig::<f64>::tuned();
    cfg.lambda = 0.0;
    assert_eq!(Smc::new(cfg).unwrap_err().argument(), Some("lambda"));
    let mut cfg = SmcConfig::<f64>::tuned();
    cfg.kb = f64::NAN;
    assert_eq!(Smc::new(cfg).unwrap_err().argument(), Some("kb"));
    let mut cfg = SmcConfig::<f64>::tuned();
    cfg.ka = -1.0;
    assert_eq!(Smc::new(cfg).unwrap_err().argument(), Some("ka"));
}

/// A 1 kg slider `a'' = F + d` under the SMC for 10 s at 1 kHz (semi-implicit Euler), held
/// at `a_d = 0.3 m` against a constant disturbance force `d`; returns the final error and
/// the largest |force|.
fn hold_against<T: Real + Default>(cfg: SmcConfig<T>, d: T) -> (T, T) {
    let mut smc = Smc::new(cfg).unwrap();
    let dt = c::<T>(1e-3);
    let (mut a, mut v) = (c::<T>(0.3), T::zero());
    let mut peak = T::zero();
    let mut e4 = T::zero();
    for _ in 0..10_000 {
        let m = Measurement {
            q: Vector4::new(T::zero(), T::zero(), T::zero(), a),
            qd: Vector4::new(T::zero(), T::zero(), T::zero(), v),
        };
        let r = ReferenceSample {
            a: c(0.3),
            ..Default::default()
        };
        let out = smc.update(&m, &r, dt);
        assert_eq!(out.fault, Fault::None);
        assert!(out.force.is_finite() && out.force.abs() <= cfg.force_limit.max());
        if out.force.abs() > peak {
            peak = out.force.abs();
        }
        e4 = out.e4;
        v += (out.force + d) * dt;
        a += v * dt;
    }
    (e4, peak)
}

#[test]
fn integral_surface_removes_a_constant_disturbance_error() {
    // Plain surface: s4 -> -d / (kb + ka / phi) = 5 / 400 m/s, so e4 -> s4 / lambda = 0.625 mm.
    let plain = SmcConfig::<f64>::tuned();
    let (e_plain, _) = hold_against(plain, -5.0);
    assert!(
        (e_plain - 0.625e-3).abs() < 1e-5,
        "plain surface: e4 = {e_plain}"
    );
    // With the integral term the error goes to zero (the force settles at 5 N).
    let integral = SmcConfig {
        lambda_i: 100.0,
        ..plain
    };
    let (e_int, peak) = hold_against(integral, -5.0);
    assert!(e_int.abs() < 1e-7, "integral surface: e4 = {e_int}");
    assert!(peak < 10.0, "peak force {peak}");
    // The same in f32.
    let (e32, _) = hold_against(
        SmcConfig {
            lambda_i: 100.0,
            ..SmcConfig::<f32>::tuned()
        },
        -5.0,
    );
    assert!(e32.abs() < 1e-5, "f32: e4 = {e32}");
}

#[test]
fn integral_term_is_bounded_and_does_not_wind_up() {
    // A disturbance the 40 N actuator cannot hold: the force saturates, and the integral term
    // stays within its bound (the clip) and does not grow while saturated (conditional
    // integration), so it is at most what the unsaturated samples put into it.
    let cfg = SmcConfig {
        lambda_i: 100.0,
        integral_limit: 0.05,
        ..SmcConfig::<f64>::tuned()
    };
    let mut smc = Smc::new(cfg).unwrap();
    let mut grew_while_saturated = false;
    for k in 0..2000 {
        let a = 0.3 - 1e-4 * f64::from(k);
        let before = smc.state().z;
        let out = smc.update(&meas(a, -0.1), &refs(0.3, 0.0), 1e-3);
        let z = smc.state().z;
        assert!(z.abs() <= 0.05 && out.force.abs() <= 40.0);
        if out.saturated && z > before {
            grew_while_saturated = true;
        }
    }
    assert!(!grew_while_saturated);
    // lambda_i = 0: no integral state at all.
    let mut smc = Smc::new(SmcConfig::<f64>::tuned()).unwrap();
    smc.update(&meas(0.2, 0.0), &refs(0.3, 0.0), 1e-3);
    assert_eq!(smc.state().z, 0.0);
    // A bad bound is named.
    let mut bad = cfg;
    bad.integral_limit = 0.0;
    assert_eq!(
        Smc::new(bad).unwrap_err().argument(),
        Some("integral_limit")
    );
    bad.integral_limit = f64::NAN;
    assert_eq!(
        Smc::new(bad).unwrap_err().argument(),
        Some("integral_limit")
    );
    bad.integral_limit = f64::INFINITY;
    bad.lambda_i = -1.0;
    assert_eq!(Smc::new(bad).unwrap_err().argument(), Some("lambda_i"));
}
