use super::*;
use crate::test_support::{check_fault_policy, on_reference};

type Wnn5 = WaiWnn<f64, 5>;

/// The analytic gradient of the network's output matches central differences.
#[test]
fn gradient_matches_finite_differences() {
    let mut cfg = WaiWnnConfig::<f64, 3>::tuned();
    cfg.init.w = [1.5, -2.0, 0.7];
    cfg.init.m = [[0.3, -0.2], [-0.5, 0.4], [0.1, 0.9]];
    cfg.init.d = [[0.8, 1.2], [0.6, 1.5], [1.1, 0.9]];
    let net = WaiWnn::new(cfg).unwrap();
    let x = [0.37, -0.21];
    let (_, g) = net.forward(&x);
    let h = 1e-6;
    // Output with one weight moved by `delta` (the weight picked by `pick`).
    let moved = |pick: &dyn Fn(&mut WnnWeights<f64, 3>) -> &mut f64, delta: f64| {
        let mut n = net;
        *pick(&mut n.weights) += delta;
        n.forward(&x).0
    };
    let cd = |pick: &dyn Fn(&mut WnnWeights<f64, 3>) -> &mut f64| {
        (moved(pick, h) - moved(pick, -h)) / (2.0 * h)
    };
    for j in 0..3 {
        let n = cd(&|w| &mut w.w[j]);
        assert!((n - g.w[j]).abs() < 1e-8, "w {j}: {n} vs {}", g.w[j]);
        for k in 0..2 {
            let n = cd(&|w| &mut w.m[j][k]);
            assert!(
                (n - g.m[j][k]).abs() < 1e-8,
                "m {j}{k}: {n} vs {}",
                g.m[j][k]
            );
            let n = cd(&|w| &mut w.d[j][k]);
            assert!(
                (n - g.d[j][k]).abs() < 1e-8,
                "d {j}{k}: {n} vs {}",
                g.d[j][k]
            );
        }
    }
}

/// One learning step with s4 > 0 raises the network's output at the same input (the law
/// is gradient descent of s4^2/2 with a positive input gain), with s4 < 0 lowers it.
#[test]
fn learning_step_has_the_right_sign() {
    for sign in [1.0, -1.0] {
        let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
        cfg.init.w = [3.0, -1.0, 2.0, 0.5, -2.0];
        cfg.eta_w = 1e3;
        let mut c = Wnn5::new(cfg).unwrap();
        let (mut m, r) = on_reference::<f64>(0.8);
        m.q[3] = r.a - sign * 2e-3; // e4 = sign * 2 mm
        m.qd[3] = r.da;
        let before = c.update(&m, &r, 1e-3);
        assert!(before.s4 * sign > 0.0);
        let after = c.update(&m, &r, 1e-3);
        assert!(
            (after.u_nn - before.u_nn) * sign > 0.0,
            "{before:?} {after:?}"
        );
    }
}

/// A saturated sample that asks for more does not learn (no learning wind-up).
#[test]
fn no_learning_while_saturated() {
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.force_limit = ForceLimit::new(0.5).unwrap();
    let mut c = Wnn5::new(cfg).unwrap();
    let (mut m, r) = on_reference::<f64>(0.8);
    m.q[3] = r.a - 0.05;
    m.qd[3] = r.da;
    let out = c.update(&m, &r, 1e-3);
    assert!(out.saturated && out.force == 0.5);
    assert_eq!(c.weights(), &cfg.init);
}

#[test]
fn fault_policy() {
    check_fault_policy(
        || {
            let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
            cfg.force_limit = ForceLimit::new(50.0).unwrap();
            Wnn5::new(cfg).unwrap()
        },
        50.0,
    );
    check_fault_policy(
        || {
            let mut cfg = WaiWnnConfig::<f32, 3>::paper();
            cfg.boundary_layer = 0.0; // sign function
            cfg.force_limit = ForceLimit::new(50.0).unwrap();
            WaiWnn::new(cfg).unwrap()
        },
        50.0f32,
    );
}

#[test]
fn config_validation() {
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.lambda = 0.0;
    assert_eq!(
        Wnn5::new(cfg).unwrap_err(),
        ConfigError::NotPositive("lambda")
    );
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.init.d[2][1] = 0.01;
    assert_eq!(
        Wnn5::new(cfg).unwrap_err(),
        ConfigError::OutOfRange("init.d")
    );
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.init.w[0] = f64::NAN;
    assert_eq!(Wnn5::new(cfg).unwrap_err(), ConfigError::NonFinite("init"));
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.k_rb_max = 1.0;
    assert_eq!(
        Wnn5::new(cfg).unwrap_err(),
        ConfigError::OutOfRange("k_rb_max")
    );
    let mut cfg = WaiWnnConfig::<f32, 2>::tuned();
    cfg.input_scale[1] = -1.0;
    assert_eq!(
        cfg.validate().unwrap_err(),
        ConfigError::NotPositive("input_scale")
    );
}

/// The diagonal layout spreads the translations over [-1, 1].
#[test]
fn diagonal_layout() {
    let w = WnnWeights::<f64, 5>::diagonal(1.0);
    assert_eq!(w.m[0], [-1.0, -1.0]);
    assert_eq!(w.m[2], [0.0, 0.0]);
    assert_eq!(w.m[4], [1.0, 1.0]);
    let one = WnnWeights::<f32, 1>::diagonal(0.5);
    assert_eq!(one.m[0], [0.0, 0.0]);
    assert_eq!(one.d[0], [0.5, 0.5]);
}
