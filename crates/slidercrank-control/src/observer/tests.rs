use super::*;
use crate::model::SliderCrank;

/// True plant motion: the exact reduced dynamics integrated with RK4 (10 sub-steps per
/// sample) under a known force `force(t)`; returns the sampled (q, qd) and the force held
/// over each sample interval.
pub(crate) struct Motion<T: Real> {
    pub q: std::vec::Vec<Vector4<T>>,
    pub qd: std::vec::Vec<Vector4<T>>,
    pub force: std::vec::Vec<T>,
}

pub(crate) fn plant_motion<T: Real>(
    mech: &SliderCrank<T>,
    theta0: T,
    omega0: T,
    dt: T,
    n: usize,
    force: impl Fn(T) -> T,
) -> Motion<T> {
    let sub = 10;
    let h = dt / c::<T>(sub as f64);
    let (mut th, mut om) = (theta0, omega0);
    let mut out = Motion {
        q: std::vec::Vec::with_capacity(n),
        qd: std::vec::Vec::with_capacity(n),
        force: std::vec::Vec::with_capacity(n),
    };
    for k in 0..n {
        let (q, qd) = mech.state_from_reduced(th, om);
        out.q.push(q);
        out.qd.push(qd);
        let f = force(c::<T>(k as f64) * dt);
        out.force.push(f);
        let acc = |t: T, w: T| mech.reduced_acceleration(t, w, f, T::zero());
        let half = c::<T>(0.5);
        for _ in 0..sub {
            let k1t = om;
            let k1w = acc(th, om);
            let k2t = om + half * h * k1w;
            let k2w = acc(th + half * h * k1t, om + half * h * k1w);
            let k3t = om + half * h * k2w;
            let k3w = acc(th + half * h * k2t, om + half * h * k2w);
            let k4t = om + h * k3w;
            let k4w = acc(th + h * k3t, om + h * k3w);
            let six = c::<T>(6.0);
            th += h / six * (k1t + c::<T>(2.0) * (k2t + k3t) + k4t);
            om += h / six * (k1w + c::<T>(2.0) * (k2w + k3w) + k4w);
        }
    }
    out
}

/// The paper's initial state: a = 0.3 m on the upper branch, da/dt = 0.3 * 2.5133 m/s.
pub(crate) fn initial_state<T: Real>(mech: &SliderCrank<T>) -> (T, T) {
    let th = mech.theta_from_slider(c(0.3), true).unwrap();
    let r = mech.reduced(th);
    (th, c::<T>(0.3 * 2.5133) / r.da)
}

fn force_profile<T: Real>(t: T) -> T {
    c::<T>(2.0) * (c::<T>(3.0) * t).sin()
}

/// Runs the observer on the motion from a zero velocity estimate; returns, per sample, the
/// slider velocity error and the norm of the velocity error.
fn run<T: Real>(cfg: ObserverConfig<T>, m: &Motion<T>, dt: T) -> std::vec::Vec<(T, T)> {
    let mut obs = Observer::new(cfg).unwrap();
    obs.reset(&m.q[0], &Vector4::zeros()).unwrap();
    let mut errs = std::vec::Vec::new();
    let mut f_prev = T::zero();
    for k in 0..m.q.len() {
        let out = obs.update(&m.q[k], f_prev, dt);
        assert_eq!(out.fault, Fault::None);
        let ev = out.qd_hat - m.qd[k];
        errs.push((ev[3].abs(), ev.norm()));
        f_prev = m.force[k];
    }
    errs
}

fn max_after<T: Real>(errs: &[(T, T)], from: usize) -> (T, T) {
    errs[from..].iter().fold((T::zero(), T::zero()), |acc, e| {
        (acc.0.max(e.0), acc.1.max(e.1))
    })
}

#[test]
fn tuned_observer_converges_from_zero_velocity_f64() {
    let mech = SliderCrank::<f64>::paper();
    let (th0, om0) = initial_state(&mech);
    let dt = 1e-3;
    let m = plant_motion(&mech, th0, om0, dt, 2000, force_profile);
    for (proj, integral) in [
        (VelocityProjection::None, false),
        (VelocityProjection::Tangent, false),
        (VelocityProjection::Tangent, true),
    ] {
        let mut cfg = if integral {
            ObserverConfig::tuned_integral()
        } else {
            ObserverConfig::tuned()
        };
        cfg.projection = proj;
        let errs = run(cfg, &m, dt);
        let initial = errs[0].1;
        assert!(initial > 1.0, "initial velocity error {initial}");
        let (slider, all) = max_after(&errs, 500);
        std::eprintln!(
            "{proj:?} integral {integral}: initial {initial:.3e}, after 0.5 s max |ev| {all:.3e}, slider {slider:.3e}"
        );
        // From 0.5 s on: the whole velocity error below 1e-4 of its initial value and the
        // slider velocity error below 1e-4 of the peak slider speed 0.754 m/s.
        assert!(
            all < 1e-4 * initial,
            "{proj:?} integral {integral}: max |ev| after 0.5 s = {all}"
        );
        assert!(
            slider < 1e-4 * 0.754,
            "{proj:?}: max slider error = {slider}"
        );
    }
}

#[test]
fn tuned_observer_converges_f32() {
    let mech = SliderCrank::<f32>::paper();
    let (th0, om0) = initial_state(&mech);
    let dt = 1e-3f32;
    let m = plant_motion(&mech, th0, om0, dt, 2000, force_profile);
    let errs = run(ObserverConfig::tuned(), &m, dt);
    let (slider, all) = max_after(&errs, 500);
    std::eprintln!("f32: after 0.5 s max |ev| {all:.3e}, slider {slider:.3e}");
    // f32 rounding of the unwrapped angles (~1e-6 rad) sets a floor; still 1e-3 of the peak.
    assert!(all < 1e-3 * errs[0].1, "max |ev| = {all}");
    assert!(slider < 1e-3 * 0.754, "max slider error = {slider}");
}

#[test]
fn paper_observer_does_not_converge() {
    // k0 = k1 = 1e-5 and no damping: in 2 s the velocity error stays at its initial size.
    let mech = SliderCrank::<f64>::paper();
    let (th0, om0) = initial_state(&mech);
    let dt = 1e-3;
    let m = plant_motion(&mech, th0, om0, dt, 2000, force_profile);
    let errs = run(ObserverConfig::paper(), &m, dt);
    let (_, all) = max_after(&errs, 1500);
    assert!(all > 0.5 * errs[0].1, "paper observer error {all}");
}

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
fn tangent_projection_satisfies_constraints() {
    let mech = SliderCrank::<f64>::paper();
    let (th0, om0) = initial_state(&mech);
    let m = plant_motion(&mech, th0, om0, 1e-3, 50, force_profile);
    let mut cfg = ObserverConfig::tuned();
    cfg.projection = VelocityProjection::Tangent;
    let mut obs = Observer::new(cfg).unwrap();
    obs.reset(&m.q[0], &Vector4::new(1.0, -2.0, 0.5, 0.3))
        .unwrap();
    for k in 0..m.q.len() {
        let out = obs.update(&m.q[k], m.force[k], 1e-3);
        let a = mech.constraint_jacobian(&m.q[k]);
        assert!((a * out.qd_hat).norm() < 1e-12);
    }
}

#[test]
fn unconstrained_model_term_runs() {
    let mech = SliderCrank::<f64>::paper();
    let (th0, om0) = initial_state(&mech);
    let m = plant_motion(&mech, th0, om0, 1e-3, 1000, force_profile);
    let mut cfg = ObserverConfig::tuned();
    cfg.model_term = ModelTerm::Unconstrained;
    let errs = run(cfg, &m, 1e-3);
    // The open-chain model is wrong for the closed chain, but the feedback keeps the error
    // bounded by the model error times lp / k1 (0.04 s).
    let (_, all) = max_after(&errs, 500);
    assert!(all.is_finite() && all < 0.5, "{all}");
}

#[test]
fn non_finite_inputs_hold_last_estimate_and_reset_recovers() {
    let mech = SliderCrank::<f64>::paper();
    let (q0, qd0) = mech.state_from_reduced(1.0, -3.0);
    let mut obs = Observer::new(ObserverConfig::tuned()).unwrap();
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

/// Metrics of a closed-loop test run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LoopMetrics<T> {
    /// RMS of e4 over t in [2.5, t_final], m.
    pub rms_e4: T,
    /// max |e4| over t in [2.5, t_final], m.
    pub max_e4: T,
    /// max |F1| over t in [2.5, t_final], N.
    pub max_f: T,
    /// RMS of the observer's slider velocity error after 0.5 s, m/s.
    pub rms_obs: T,
    /// Whether every output was finite and fault-free.
    pub clean: bool,
}

/// The paper's scenario in closed loop at 1 kHz with zero-order hold: plant = exact reduced
/// dynamics of `plant` (RK4, 10 sub-steps), observer `obs_cfg` (nominal model inside) from a
/// zero velocity estimate, controller `ctrl`.
pub(crate) fn closed_loop<T: Real, C: crate::control::Controller<T>>(
    plant: &SliderCrank<T>,
    obs_cfg: ObserverConfig<T>,
    ctrl: &mut C,
    t_final: f64,
) -> LoopMetrics<T> {
    use crate::control::Measurement;
    use crate::reference::SineReference;
    let dt = c::<T>(1e-3);
    let n = (t_final / 1e-3).round() as usize;
    let reference = SineReference::<T>::paper();
    let nominal = obs_cfg.model;
    let (mut th, mut om) = initial_state(plant);
    let mut obs = Observer::new(obs_cfg).unwrap();
    obs.reset(&plant.kinematics(th).q, &Vector4::zeros())
        .unwrap();
    ctrl.reset();
    let mut f = T::zero();
    let (mut se, mut me, mut mf, mut so, mut no, mut ne) =
        (T::zero(), T::zero(), T::zero(), T::zero(), 0usize, 0usize);
    let mut clean = true;
    let sub = 10;
    let h = dt / c::<T>(sub as f64);
    for k in 0..n {
        let t = c::<T>(k as f64) * dt;
        let (q, qd) = plant.state_from_reduced(th, om);
        let est = obs.update(&q, f, dt);
        let r = reference.sample(&nominal, t);
        let out = ctrl.update(&Measurement { q, qd: est.qd_hat }, &r, dt);
        clean &= out.fault == Fault::None && est.fault == Fault::None && out.force.is_finite();
        f = out.force;
        let tf = k as f64 * 1e-3;
        if tf >= 0.5 {
            so += (est.qd_hat[3] - qd[3]) * (est.qd_hat[3] - qd[3]);
            no += 1;
        }
        if tf >= 2.5 {
            let e4 = r.a - q[3];
            se += e4 * e4;
            me = me.max(e4.abs());
            mf = mf.max(f.abs());
            ne += 1;
        }
        let acc = |t: T, w: T| plant.reduced_acceleration(t, w, f, T::zero());
        let half = c::<T>(0.5);
        for _ in 0..sub {
            let k1w = acc(th, om);
            let k2w = acc(th + half * h * om, om + half * h * k1w);
            let k3w = acc(th + half * h * (om + half * h * k1w), om + half * h * k2w);
            let k4w = acc(th + h * (om + half * h * k2w), om + h * k3w);
            let six = c::<T>(6.0);
            let two = c::<T>(2.0);
            th += h / six
                * (om + two * (om + half * h * k1w) + two * (om + half * h * k2w) + om + h * k3w);
            om += h / six * (k1w + two * (k2w + k3w) + k4w);
        }
    }
    LoopMetrics {
        rms_e4: (se / c::<T>(ne.max(1) as f64)).sqrt(),
        max_e4: me,
        max_f: mf,
        rms_obs: (so / c::<T>(no.max(1) as f64)).sqrt(),
        clean,
    }
}

#[test]
fn tuned_observer_with_position_noise() {
    for (name, cfg) in [
        ("tuned", ObserverConfig::tuned()),
        ("tuned_integral", ObserverConfig::tuned_integral()),
    ] {
        noise_case(name, cfg);
    }
}

fn noise_case(name: &str, cfg: ObserverConfig<f64>) {
    // White position noise of std sigma = 1e-5 (m, rad) on every measured coordinate. From q to
    // xhat2 the linear observer is k1 s / (s^2 + lp s + k1), whose white-noise gain gives a
    // velocity noise std of sigma k1 sqrt(dt / (2 lp)) = 5.6e-5 per coordinate (before the
    // tangent projection, which averages). Asserted: RMS slider velocity error after 0.5 s
    // below 1e-4 m/s (0.013% of the peak slider speed). Measured: 1.1e-5 (tuned) and 2.2e-5
    // (tuned_integral, whose higher k1 and extra integrator pass more noise).
    let mech = SliderCrank::<f64>::paper();
    let (th0, om0) = initial_state(&mech);
    let dt = 1e-3;
    let m = plant_motion(&mech, th0, om0, dt, 2000, force_profile);
    let mut obs = Observer::new(cfg).unwrap();
    obs.reset(&m.q[0], &Vector4::zeros()).unwrap();
    let mut s = 12345u64;
    let mut noise = || {
        // Sum of 4 uniforms in [-0.5, 0.5): std sqrt(4/12) = 0.577; scaled to std 1e-5.
        let mut acc = 0.0;
        for _ in 0..4 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            acc += (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        acc / 0.577 * 1e-5
    };
    let (mut se, mut n) = (0.0, 0);
    let mut f_prev = 0.0;
    for k in 0..m.q.len() {
        let mut q = m.q[k];
        for i in 0..4 {
            q[i] += noise();
        }
        let out = obs.update(&q, f_prev, dt);
        f_prev = m.force[k];
        if k >= 500 {
            se += (out.qd_hat[3] - m.qd[k][3]).powi(2);
            n += 1;
        }
    }
    let rms = (se / n as f64).sqrt();
    std::eprintln!("{name}, noise 1e-5: RMS slider velocity error {rms:.3e} m/s");
    assert!(rms < 1e-4, "{name}: {rms}");
}

#[test]
fn integral_injection_removes_the_mismatch_bias() {
    // True plant 30% heavier than the observer's model: the tuned observer keeps a velocity
    // bias of about (lp / k1) delta; the integral injection estimates delta and removes it.
    let nominal = SliderCrank::<f64>::paper();
    let heavy = SliderCrank::new(nominal.params().scaled_inertia(1.3)).unwrap();
    let (th0, om0) = initial_state(&heavy);
    let dt = 1e-3;
    let force = |t: f64| 8.0 * (3.0 * t).sin();
    let m = plant_motion(&heavy, th0, om0, dt, 3000, force);
    let rms_after = |cfg: ObserverConfig<f64>| {
        let errs = run(cfg, &m, dt);
        let tail = &errs[1000..];
        (tail.iter().map(|e| e.0 * e.0).sum::<f64>() / tail.len() as f64).sqrt()
    };
    let plain = rms_after(ObserverConfig::tuned());
    let integral = rms_after(ObserverConfig::tuned_integral());
    std::eprintln!("30% heavier plant: RMS slider velocity error after 1 s: tuned {plain:.3e}, with integral {integral:.3e}");
    assert!(ObserverConfig::<f64>::tuned_integral().stable_for(dt));
    assert!(plain > 1e-4, "{plain}");
    assert!(integral < 0.2 * plain, "{integral} vs {plain}");
}
