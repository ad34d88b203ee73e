use super::*;
use crate::model::SliderCrank;

#[test]
fn discrete_stability_condition_is_sharp() {
    // Without model term and with a constant true position the error dynamics are exactly the
    // linear map M of the module docs: stable iff 0 < dt k1 < 2 lp and dt lp < 2.
    let q = Vector4::new(0.3, 0.1, -0.4, 0.2);
    let dt = 1e-3;
    let cases = [
        (1900.0, 1.0e5, 0.0, true),
        (2100.0, 1.0e5, 0.0, false),
        (100.0, 1.0e4, 0.0, true),
        (100.0, 2.1e5, 0.0, false),
        // With the integral injection (Jury's test on the cubic); in continuous time
        // Routh-Hurwitz asks lp k1 > ki (1.125e6 and 7.2e7 here).
        (150.0, 7500.0, 1.25e5, true),
        (150.0, 7500.0, 8.0e5, true),
        (150.0, 7500.0, 1.5e6, false),
        (600.0, 1.2e5, 8.0e6, true),
        (600.0, 1.2e5, 2.0e8, false),
    ];
    for (lp, k1, ki, stable) in cases {
        let cfg = ObserverConfig {
            model: SliderCrank::<f64>::paper(),
            k0: [0.0; 4],
            k1: [k1; 4],
            lp: [lp; 4],
            switching: Switching::Sign,
            model_term: ModelTerm::None,
            projection: VelocityProjection::None,
            ki: [ki; 4],
            gate: Gate::off(),
        };
        assert_eq!(cfg.stable_for(dt), stable, "lp {lp} k1 {k1} ki {ki}");
        let mut obs = Observer::new(cfg).unwrap();
        obs.reset(&(q + Vector4::repeat(1e-3)), &Vector4::repeat(0.1))
            .unwrap();
        let mut out = obs.update(&q, 0.0, dt);
        for _ in 0..20000 {
            out = obs.update(&q, 0.0, dt);
        }
        let err = (out.q_hat - q).norm() + out.qd_hat.norm();
        if stable {
            assert!(err < 1e-6, "lp {lp} k1 {k1} ki {ki}: {err}");
        } else {
            assert!(
                err > 1.0 || out.fault != Fault::None,
                "lp {lp} k1 {k1} ki {ki}: {err}"
            );
        }
    }
}

#[test]
fn null_space_dynamics_equal_kkt() {
    let mut vertical = crate::model::Params::<f64>::paper().scaled_inertia(1.7);
    vertical.gravity = 9.81;
    for mech in [
        SliderCrank::<f64>::paper(),
        SliderCrank::new(vertical).unwrap(),
    ] {
        null_space_case(&mech);
    }
}

fn null_space_case(mech: &SliderCrank<f64>) {
    let mut s = 0.123_f64;
    let mut rnd = || {
        s = (s * 9301.0 + 49297.0) % 233280.0;
        s / 233280.0 * 2.0 - 1.0
    };
    for _ in 0..200 {
        let th = 4.0 * rnd();
        let q = mech.kinematics(th).q;
        let qd = Vector4::new(5.0 * rnd(), 5.0 * rnd(), 5.0 * rnd(), 2.0 * rnd());
        let f = 30.0 * rnd();
        let tau = Vector4::new(0.0, 0.0, 0.0, f);
        let kkt = mech.forward_dynamics(&q, &qd, &tau).unwrap();
        let ns = constrained_acceleration(mech, &q, &qd, f).unwrap();
        assert!(
            (kkt - ns).norm() < 1e-10 * (1.0 + kkt.norm()),
            "{kkt} vs {ns}"
        );
    }
}

#[test]
fn non_finite_inputs_hold_last_estimate_and_reset_recovers() {
    let mech = SliderCrank::<f64>::paper();
    let (q0, qd0) = mech.state_from_reduced(1.0, -3.0);
    // The hold policy of an observer without gates (the gates: `gates_reject_and_predict`).
    let mut cfg = ObserverConfig::tuned();
    cfg.gate = Gate::off();
    let mut obs = Observer::new(cfg).unwrap();
    obs.reset(&q0, &qd0).unwrap();
    let good = obs.update(&q0, 0.0, 1e-3);
    let good = {
        let _ = good;
        obs.update(&q0, 1.0, 1e-3)
    };
    let state = obs.state();
    let mut bad_q = q0;
    bad_q[2] = f64::NAN;
    for (q, f, dt) in [
        (bad_q, 0.0, 1e-3),
        (q0, f64::INFINITY, 1e-3),
        (q0, 0.0, 0.0),
        (q0, 0.0, -1e-3),
        (q0, 0.0, f64::NAN),
    ] {
        let out = obs.update(&q, f, dt);
        assert_eq!(out.fault, Fault::NonFiniteInput);
        assert_eq!(out.q_hat, good.q_hat);
        assert_eq!(out.qd_hat, good.qd_hat);
        assert_eq!(obs.state(), state);
    }
    // Huge but finite inputs: outputs stay finite (possibly held with a fault).
    let huge = Vector4::repeat(1e300);
    for _ in 0..10 {
        let out = obs.update(&huge, 1e300, 1e-3);
        assert!(out
            .q_hat
            .iter()
            .chain(out.qd_hat.iter())
            .all(|v| v.is_finite()));
    }
    // Reset recovers normal operation.
    obs.reset(&q0, &qd0).unwrap();
    let out = obs.update(&q0, 0.0, 1e-3);
    assert_eq!(out.fault, Fault::None);
    assert_eq!(out.q_hat, q0);
    assert!(obs.reset(&bad_q, &qd0).is_err());
}

#[test]
fn config_validation_names_the_argument() {
    let mut cfg = ObserverConfig::<f64>::tuned();
    cfg.k1[2] = -1.0;
    assert_eq!(Observer::new(cfg).unwrap_err().argument(), Some("k1"));
    let mut cfg = ObserverConfig::<f64>::tuned();
    cfg.lp[0] = f64::NAN;
    assert_eq!(Observer::new(cfg).unwrap_err().argument(), Some("lp"));
    let mut cfg = ObserverConfig::<f64>::tuned();
    cfg.switching = Switching::Saturation {
        boundary_layer: 0.0,
    };
    assert_eq!(
        Observer::new(cfg).unwrap_err().argument(),
        Some("boundary_layer")
    );
}

/// With the tuned gates, a NaN, an off-stroke and an off-closure measurement are each rejected:
/// the estimate is the model's prediction (finite), flagged; a good measurement is used again.
#[test]
fn gates_reject_and_predict() {
    let mech = SliderCrank::<f64>::paper();
    let dt = 1e-3;
    let mut obs = Observer::new(ObserverConfig::tuned()).unwrap();
    let at = |t: f64| {
        let th = 1.0 + 2.0 * t;
        mech.state_from_reduced(th, 2.0).0
    };
    obs.reset(&at(0.0), &Vector4::zeros()).unwrap();
    // Past the arming time, on a smooth motion: nothing is rejected.
    let mut k = 0;
    while (k as f64) * dt < 0.5 {
        k += 1;
        assert_eq!(
            obs.update(&at(k as f64 * dt), 0.0, dt).fault,
            Fault::None,
            "k = {k}"
        );
    }
    for corrupt in [
        |q: &mut Vector4<f64>| q[3] = f64::NAN,
        |q: &mut Vector4<f64>| q[3] = 1e30,
        |q: &mut Vector4<f64>| q[3] = 0.0,
        |q: &mut Vector4<f64>| q[0] += 0.5,
    ] {
        k += 1;
        let mut q = at(k as f64 * dt);
        corrupt(&mut q);
        let (x1, x2) = obs.state();
        let out = obs.update(&q, 0.0, dt);
        assert_eq!(out.fault, Fault::MeasurementRejected);
        assert!(out
            .q_hat
            .iter()
            .chain(out.qd_hat.iter())
            .all(|v| v.is_finite()));
        // It ran on the prediction: close to where the state said the chain would be.
        assert!((out.q_hat - (x1 + x2 * dt)).norm() < 1e-3);
        k += 1;
        assert_eq!(obs.update(&at(k as f64 * dt), 0.0, dt).fault, Fault::None);
    }
}
