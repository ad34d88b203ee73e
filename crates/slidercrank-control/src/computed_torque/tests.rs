use super::*;
use crate::model::Params;
use crate::test_support::{check_fault_policy, on_reference};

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
    let (m, r) = on_reference::<f64>(0.7);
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
    let mut ct = SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f32>::paper()).unwrap();
    assert!(ct.set_config(s).is_err());
    assert_eq!(ct.config().kv, 20.0);
}
