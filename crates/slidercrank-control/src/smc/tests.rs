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
