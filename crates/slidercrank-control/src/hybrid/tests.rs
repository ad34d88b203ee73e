use super::*;
use crate::model::SliderCrank;
use crate::observed::ObservedController;
use crate::observer::ObserverConfig;
use crate::reference::SineReference;
use crate::srwnn::InitRanges;
use nalgebra::Vector4;

type H5 = Hybrid<f64, 5, 4>;

fn random_weights(seed: u64) -> Weights<f64, 5, 4> {
    let ranges = InitRanges {
        a: (-0.1, 0.1),
        m: (-1.0, 1.0),
        d: (0.5, 1.5),
        theta: (-0.2, 0.2),
        w: (-0.1, 0.1),
    };
    Weights::random(seed, &ranges)
}

fn sample(t: f64) -> (Measurement<f64>, ReferenceSample<f64>) {
    let mech = SliderCrank::<f64>::paper();
    let r = SineReference::paper().sample(&mech, t);
    let (q, qd) = mech.state_from_reduced(r.theta1 + 0.01, r.omega1 * 0.9);
    (Measurement { q, qd }, r)
}

#[test]
fn output_is_the_sum_of_the_parts_and_limited() {
    let mut cfg = HybridConfig::with_weights(random_weights(1), InputSpec::extended());
    cfg.adaptation.enabled = false;
    let mut ctl = H5::new(cfg).unwrap();
    for k in 0..100 {
        let (m, r) = sample(k as f64 * 1e-2);
        let out = ctl.update(&m, &r, 1e-3);
        assert_eq!(out.fault, Fault::None);
        let (f, sat) = cfg.smc.force_limit.apply(out.u_smc + out.u_nn);
        assert_eq!(out.force, f);
        assert_eq!(out.saturated, sat);
        assert!(out.force.abs() <= 40.0);
        assert!((out.e4 - (r.a - m.q[3])).abs() < 1e-15);
    }
}

#[test]
fn adaptation_step_increases_the_network_output_when_s4_is_positive() {
    // W += dt Gamma s4 dU/dW: to first order U_NN changes by dt Gamma s4 |dU/dW|^2 >= 0.
    for gradient in [GradientMode::Truncated, GradientMode::Exact] {
        let mut cfg = HybridConfig::with_weights(random_weights(3), InputSpec::extended());
        cfg.adaptation.gradient = gradient;
        cfg.adaptation.sigma = 0.0;
        cfg.adaptation.freeze_when_saturated = false;
        let mut ctl = H5::new(cfg).unwrap();
        let (m, r) = sample(0.3);
        let before = *ctl.network();
        let out = ctl.update(&m, &r, 1e-3);
        assert!(out.s4 > 1e-3, "s4 = {}", out.s4);
        // Same input, same memory: the adapted network gives a larger output.
        let x = cfg.inputs.evaluate(&m, &r, out.e4, r.da - m.qd[3], out.s4);
        let mut old = before;
        let mut new = before;
        new.set_weights(*ctl.network().weights()).unwrap();
        let y_old = old.forward(&x).unwrap();
        let y_new = new.forward(&x).unwrap();
        assert!(y_new > y_old, "{gradient:?}: {y_new} <= {y_old}");
    }
}

#[test]
fn projection_keeps_weights_in_the_ball_and_finite() {
    let mut cfg = HybridConfig::with_weights(random_weights(5), InputSpec::extended());
    cfg.adaptation.radius = 0.5;
    cfg.adaptation.rates = PerGroup::uniform(1e6);
    cfg.adaptation.normalize = false;
    cfg.adaptation.freeze_when_saturated = false;
    let w0 = cfg.weights;
    let mut ctl = H5::new(cfg).unwrap();
    for k in 0..500 {
        let (mut m, r) = sample(k as f64 * 1e-3);
        m.q[3] -= 0.05 * ((k % 7) as f64 - 3.0);
        let out = ctl.update(&m, &r, 1e-3);
        assert!(out.force.is_finite() && out.force.abs() <= 40.0);
        let mut dev = *ctl.network().weights();
        dev.axpy(-1.0, &w0);
        assert!(dev.norm() <= 0.5 + 1e-9, "{}", dev.norm());
        // The reported |W| (computed without another pass after the projection) is |W|.
        let n = ctl.network().weights().norm();
        assert!(
            (out.weight_norm - n).abs() <= 1e-12 * n.max(1.0),
            "{} vs {n}",
            out.weight_norm
        );
    }
}

#[test]
fn online_update_never_makes_weights_non_finite() {
    // Paper preset: no projection, no leak, no limit; huge but finite inputs.
    let mut ctl = Hybrid::new(HybridConfig::<f64, 2, 2>::paper()).unwrap();
    let mut s = 7u64;
    for k in 0..3000 {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mag = 10f64.powi(((s >> 33) % 600) as i32 - 300);
        let sign = if (s >> 20) & 1 == 1 { 1.0 } else { -1.0 };
        let (mut m, r) = sample(k as f64 * 1e-3);
        m.q[3] += sign * mag;
        m.qd[3] -= sign * mag;
        let out = ctl.update(&m, &r, 1e-3);
        assert!(out.force.is_finite(), "{out:?}");
        assert!(out.u_smc.is_finite() && out.u_nn.is_finite());
        assert!(ctl.network().weights().is_finite());
        assert!(out.weight_norm.is_finite());
    }
}

#[test]
fn non_finite_inputs_hold_last_output_and_reset_recovers() {
    let cfg = HybridConfig::with_weights(random_weights(9), InputSpec::extended());
    let mut ctl = H5::new(cfg).unwrap();
    let (m, r) = sample(0.1);
    let _ = ctl.update(&m, &r, 1e-3);
    let good = ctl.update(&m, &r, 1e-3);
    assert_eq!(good.fault, Fault::None);
    let net = *ctl.network();
    let mut bad_m = m;
    bad_m.qd[0] = f64::NAN; // also a feature-free coordinate: still rejected
    let bad_r = ReferenceSample {
        alpha1: f64::INFINITY,
        ..r
    };
    for (mm, rr, dt) in [
        (bad_m, r, 1e-3),
        (m, bad_r, 1e-3),
        (m, r, 0.0),
        (m, r, f64::NAN),
    ] {
        let out = ctl.update(&mm, &rr, dt);
        assert_eq!(out.fault, Fault::NonFiniteInput);
        assert_eq!(out.force, good.force);
        assert_eq!(*ctl.network(), net);
    }
    // Finite inputs whose law overflows: NonFiniteOutput, state untouched.
    let mut huge = m;
    huge.q[3] = -1e308;
    huge.qd[3] = -1e308;
    let hr = ReferenceSample {
        a: 1e308,
        da: 1e308,
        ..r
    };
    let out = ctl.update(&huge, &hr, 1e-3);
    assert_eq!(out.fault, Fault::NonFiniteOutput);
    assert_eq!(out.force, good.force);
    assert_eq!(*ctl.network(), net);
    // Huge finite errors: limited output.
    let mut big = m;
    big.q[3] = 1e150;
    let out = ctl.update(&big, &r, 1e-3);
    assert!(out.force.abs() <= 40.0 && out.saturated);
    assert!(ctl.network().weights().is_finite());
    // Reset: offline weights, memory zero, output zero.
    ctl.reset();
    assert_eq!(
        ctl.network().weights(),
        &H5::new(cfg).unwrap().network().weights().clone()
    );
    assert_eq!(*ctl.last(), ControlOutput::zero());
    // ... and from then on it behaves exactly like a fresh controller (weights adapted, memory
    // and SMC state rebuilt from the same samples).
    let mut fresh = H5::new(cfg).unwrap();
    for k in 0..100 {
        let (m, r) = sample(0.1 + k as f64 * 1e-3);
        let out = ctl.update(&m, &r, 1e-3);
        assert_eq!(out.fault, Fault::None);
        assert_eq!(out, fresh.update(&m, &r, 1e-3), "k = {k}");
    }
    assert_eq!(ctl.network(), fresh.network());
}

#[test]
fn config_errors_name_the_argument() {
    let mut cfg = HybridConfig::with_weights(random_weights(1), InputSpec::extended());
    cfg.adaptation.rates.m = -1.0;
    assert_eq!(
        H5::new(cfg).unwrap_err().argument(),
        Some("adaptation.rates.m")
    );
    let mut cfg = HybridConfig::with_weights(random_weights(1), InputSpec::extended());
    cfg.inputs.scale[2] = 0.0;
    assert_eq!(H5::new(cfg).unwrap_err().argument(), Some("inputs.scale"));
    let mut cfg = HybridConfig::with_weights(random_weights(1), InputSpec::extended());
    cfg.weights.w[1] = f64::NAN;
    assert_eq!(H5::new(cfg).unwrap_err().argument(), Some("weights"));
    let mut cfg = HybridConfig::with_weights(random_weights(1), InputSpec::extended());
    cfg.adaptation.radius = 0.0;
    assert_eq!(
        H5::new(cfg).unwrap_err().argument(),
        Some("adaptation.radius")
    );
}

#[test]
fn observed_controller_runs_observer_and_controller() {
    let mech = SliderCrank::<f64>::paper();
    let cfg = HybridConfig::with_weights(random_weights(2), InputSpec::extended());
    let mut oc = ObservedController::new(ObserverConfig::tuned(), H5::new(cfg).unwrap()).unwrap();
    let r0 = SineReference::paper().sample(&mech, 0.0);
    let (q0, _) = mech.state_from_reduced(r0.theta1, r0.omega1);
    oc.reset(&q0, &Vector4::zeros()).unwrap();
    let (est, out) = oc.update(&q0, &r0, 1e-3);
    assert_eq!(est.q_hat, q0);
    assert_eq!(est.fault, Fault::None);
    assert_eq!(out.fault, Fault::None);
    let mut bad = q0;
    bad[3] = f64::NAN;
    // The tuned observer's gates reject the measurement: the controller runs on the
    // prediction and the output says so.
    let (est, next) = oc.update(&bad, &r0, 1e-3);
    assert_eq!(est.fault, Fault::MeasurementRejected);
    assert_eq!(next.fault, Fault::MeasurementRejected);
    assert!(next.force.is_finite() && next.force.abs() <= 40.0);
    assert!(est.q_hat.iter().all(|v| v.is_finite()));
    // Without gates the observer holds its estimate and the composition its force.
    let mut ungated = ObserverConfig::tuned();
    ungated.gate = crate::observer::Gate::off();
    let mut oc = ObservedController::new(ungated, H5::new(cfg).unwrap()).unwrap();
    oc.reset(&q0, &Vector4::zeros()).unwrap();
    let (_, out) = oc.update(&q0, &r0, 1e-3);
    let (est, held) = oc.update(&bad, &r0, 1e-3);
    assert_eq!(est.fault, Fault::NonFiniteInput);
    assert_eq!(held.fault, Fault::NonFiniteInput);
    assert_eq!(held.force, out.force);
}

/// The fault policy in f32 for any controller with a 40 N limit: NaN/inf inputs hold the last
/// force with `NonFiniteInput`; huge finite errors give a finite force within the limit; the
/// next normal sample and `reset` recover.
fn fault_policy_f32<C: Controller<f32>>(ctl: &mut C) {
    let mech = SliderCrank::<f32>::paper();
    let r = SineReference::<f32>::paper().sample(&mech, 0.2);
    let (q, qd) = mech.state_from_reduced(r.theta1 + 0.01, r.omega1);
    let m = Measurement { q, qd };
    let _ = ctl.update(&m, &r, 1e-3);
    let good = ctl.update(&m, &r, 1e-3);
    assert_eq!(good.fault, Fault::None);
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for i in 0..8 {
            let mut mm = m;
            if i < 4 {
                mm.q[i] = bad;
            } else {
                mm.qd[i - 4] = bad;
            }
            let out = ctl.update(&mm, &r, 1e-3);
            assert_eq!(out.fault, Fault::NonFiniteInput);
            assert_eq!(out.force, good.force);
        }
        let rr = ReferenceSample { da: bad, ..r };
        assert_eq!(ctl.update(&m, &rr, 1e-3).fault, Fault::NonFiniteInput);
    }
    for huge in [1e30f32, -1e30, 3e38, -3e38] {
        let mut mm = m;
        mm.q[3] = huge;
        mm.qd[3] = -huge;
        let out = ctl.update(&mm, &r, 1e-3);
        assert!(out.force.is_finite() && out.force.abs() <= 40.0, "{out:?}");
    }
    let out = ctl.update(&m, &r, 1e-3);
    assert!(out.force.is_finite() && out.force.abs() <= 40.0);
    ctl.reset();
    let out = ctl.update(&m, &r, 1e-3);
    assert_eq!(out.fault, Fault::None);
    assert!(out.force.is_finite() && out.force.abs() <= 40.0);
}

#[test]
fn fault_policy_f32_smc_and_hybrid() {
    fault_policy_f32(&mut crate::smc::Smc::new(SmcConfig::<f32>::tuned()).unwrap());
    let mut cfg =
        HybridConfig::with_weights(*Srwnn::<f32, 2, 2>::paper().weights(), InputSpec::paper());
    fault_policy_f32(&mut Hybrid::new(cfg).unwrap());
    cfg.adaptation = Adaptation::paper();
    cfg.adaptation.rates = PerGroup::uniform(1e3);
    fault_policy_f32(&mut Hybrid::new(cfg).unwrap());
}

/// In the dead zone, and frozen under saturation, the update runs with a zero step: the
/// weights stay exactly as they were (with a radius, so the projection pass runs too); outside
/// both they move.
#[test]
fn dead_zone_and_freeze_leave_the_weights_exactly() {
    let base = {
        let mut cfg = HybridConfig::with_weights(random_weights(9), InputSpec::extended());
        cfg.adaptation.radius = 5.0;
        cfg.adaptation.sigma = 0.5;
        cfg.adaptation.freeze_when_saturated = false;
        cfg
    };
    let run = |cfg: HybridConfig<f64, 5, 4>, offset: f64| {
        let mut ctl = H5::new(cfg).unwrap();
        let w_start = *ctl.network().weights();
        let mut saturated = 0;
        for k in 0..200 {
            let (mut m, r) = sample(k as f64 * 1e-3);
            m.q[3] -= offset;
            let out = ctl.update(&m, &r, 1e-3);
            assert_eq!(out.fault, Fault::None);
            saturated += usize::from(out.saturated);
        }
        (w_start, *ctl.network().weights(), saturated)
    };
    // A dead zone wider than any |s4| of the run.
    let mut cfg = base;
    cfg.adaptation.s4_dead_zone = 1e3;
    let (w_start, w_end, _) = run(cfg, 0.0);
    assert_eq!(w_start, w_end, "dead zone");
    // Frozen under saturation, after the weights have left W0 (so that a leak that was not
    // switched off would show): unsaturated steps first, then a large error against a 30 N
    // limit; every saturated step keeps the weights of the step before.
    let mut cfg = base;
    cfg.smc.force_limit = crate::control::ForceLimit::new(30.0).unwrap();
    cfg.adaptation.freeze_when_saturated = true;
    let mut ctl = H5::new(cfg).unwrap();
    let (mut moved, mut frozen_steps) = (false, 0);
    for k in 0..400 {
        let (mut m, r) = sample(k as f64 * 1e-3);
        // Small errors for 200 steps: the measured state is put on the reference.
        if k < 200 {
            let mech = SliderCrank::<f64>::paper();
            (m.q, m.qd) = mech.state_from_reduced(r.theta1, r.omega1);
            m.q[3] -= 1e-4;
        } else {
            m.q[3] -= 0.1;
        }
        let before = *ctl.network().weights();
        let out = ctl.update(&m, &r, 1e-3);
        if out.saturated {
            assert_eq!(*ctl.network().weights(), before, "k = {k}: frozen");
            frozen_steps += usize::from(k >= 200);
        } else {
            moved |= *ctl.network().weights() != before;
        }
    }
    assert!(moved, "the unsaturated steps adapt");
    assert!(frozen_steps >= 190, "saturated steps: {frozen_steps}");
    // Neither: the weights move.
    let mut cfg = base;
    cfg.adaptation.s4_dead_zone = 0.0;
    let (w_start, w_end, _) = run(cfg, 0.0);
    assert_ne!(w_start, w_end, "adaptation on");
}

/// The adaptation's low-pass on s4: a first-order step response, `s4 (1 - (tau/(tau+dt))^k)`
/// (backward Euler), from zero after a reset; with no filter the law sees s4 itself.
#[test]
fn s4_filter_has_a_first_order_step_response() {
    let (mut m, r) = sample(0.2);
    m.q[3] -= 1e-3; // a constant error: s4 is the same at every step (same m, same r)
    for tau in [0.0, 0.015] {
        let mut cfg = HybridConfig::with_weights(random_weights(4), InputSpec::extended());
        cfg.adaptation.s4_filter = tau;
        let mut ctl = H5::new(cfg).unwrap();
        let dt = 1e-3;
        for k in 1..=60 {
            let out = ctl.update(&m, &r, dt);
            assert_eq!(out.fault, Fault::None);
            let want = out.s4 * (1.0 - (tau / (tau + dt)).powi(k));
            let got = ctl.adaptation_s4();
            assert!(
                (got - want).abs() <= 1e-12 * out.s4.abs(),
                "tau {tau}, k {k}: {got} vs {want}"
            );
            if tau == 0.0 {
                assert_eq!(got, out.s4);
            }
        }
        // After 60 steps (4 tau): within (15/16)^60 = 2.1% of s4, not yet at it.
        let rel = (ctl.adaptation_s4() / ctl.last().s4 - 1.0).abs();
        assert!(tau == 0.0 || (0.015..0.025).contains(&rel), "{rel}");
        ctl.reset();
        assert_eq!(ctl.adaptation_s4(), 0.0);
    }
}

/// Zero-mean measurement noise alone (the state on the reference, noise on the slider
/// position and velocity): the low-pass on s4 makes the weights' path much shorter (the sum of
/// |W_{k+1} - W_k|, which is what turns into force chattering), for the same noise.
#[test]
fn s4_filter_moves_the_weights_less_under_noise() {
    let mech = SliderCrank::<f64>::paper();
    let path = |tau: f64| {
        let mut cfg = HybridConfig::with_weights(random_weights(6), InputSpec::extended());
        cfg.adaptation.s4_filter = tau;
        cfg.adaptation.s4_dead_zone = 0.0;
        let mut ctl = H5::new(cfg).unwrap();
        let mut s = 11u64;
        let mut uniform = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut length = 0.0;
        for k in 0..2000 {
            let r = SineReference::paper().sample(&mech, k as f64 * 1e-3);
            let (mut q, mut qd) = mech.state_from_reduced(r.theta1, r.omega1);
            q[3] += 2e-5 * uniform();
            qd[3] += 2e-3 * uniform();
            let before = *ctl.network().weights();
            let out = ctl.update(&Measurement { q, qd }, &r, 1e-3);
            assert_eq!(out.fault, Fault::None);
            let mut step = *ctl.network().weights();
            step.axpy(-1.0, &before);
            length += step.norm();
        }
        length
    };
    let (raw, filtered) = (path(0.0), path(0.015));
    assert!(raw > 0.0);
    assert!(filtered < 0.3 * raw, "filtered {filtered} vs raw {raw}");
}

/// Freezing after a delay: the first `freeze_delay` s of a continuous clip still adapt, the
/// rest do not; an unclipped sample restarts the count.
#[test]
fn freeze_delay_freezes_only_sustained_saturation() {
    let mut cfg = HybridConfig::with_weights(random_weights(9), InputSpec::extended());
    cfg.smc.force_limit = crate::control::ForceLimit::new(30.0).unwrap();
    cfg.adaptation.freeze_when_saturated = true;
    cfg.adaptation.freeze_delay = 0.0205; // 20 samples at 1 ms (and a margin for rounding)
    cfg.adaptation.s4_dead_zone = 0.0;
    let mut ctl = H5::new(cfg).unwrap();
    let mut run = 0usize;
    let mut checked = 0;
    for k in 0..300 {
        let (mut m, r) = sample(k as f64 * 1e-3);
        m.q[3] -= 0.1; // far off: saturated from the start
        let before = *ctl.network().weights();
        let out = ctl.update(&m, &r, 1e-3);
        run = if out.saturated { run + 1 } else { 0 };
        let moved = *ctl.network().weights() != before;
        if run > 0 {
            assert_eq!(moved, run <= 20, "k {k}, clipped for {run} samples");
            checked += 1;
        }
    }
    assert!(checked > 250, "{checked}");
    // Invalid delays are named.
    for bad in [-1.0, f64::NAN] {
        cfg.adaptation.freeze_delay = bad;
        let e = H5::new(cfg).unwrap_err();
        assert_eq!(e.argument(), Some("adaptation.freeze_delay"));
    }
}

/// e-modification: with the weights away from W0, the leak towards W0 grows with |s4| (no
/// gradient step: zero rates).
#[test]
fn e_modification_leak_grows_with_s4() {
    let leak_after = |nu: f64, err: f64| {
        let mut cfg = HybridConfig::with_weights(random_weights(3), InputSpec::extended());
        cfg.adaptation.rates = PerGroup::uniform(0.0);
        cfg.adaptation.sigma = 0.0;
        cfg.adaptation.e_modification = nu;
        cfg.adaptation.s4_dead_zone = 0.0;
        cfg.adaptation.freeze_when_saturated = false;
        cfg.smc.force_limit = crate::control::ForceLimit::none();
        let w0 = cfg.weights;
        let mut ctl = H5::new(cfg).unwrap();
        // Move the weights away from W0 and adapt from there (W0 stays the leak's centre).
        let mut w = w0;
        w.a[0] += 1.0;
        ctl.net.set_weights(w).unwrap();
        let mech = SliderCrank::<f64>::paper();
        let r = SineReference::paper().sample(&mech, 0.2);
        let (mut q, qd) = mech.state_from_reduced(r.theta1, r.omega1);
        q[3] -= err; // s4 = lambda err
        let out = ctl.update(&Measurement { q, qd }, &r, 1e-3);
        let s4 = out.s4.abs().min(cfg.adaptation.s4_limit);
        (1.0 - (ctl.network().weights().a[0] - w0.a[0]), s4)
    };
    assert_eq!(
        leak_after(0.0, 1e-3).0,
        0.0,
        "no leak without e-modification"
    );
    for err in [1e-4, 1e-3] {
        let (leak, s4) = leak_after(50.0, err);
        // One step: W - W0 shrinks by dt nu |s4|.
        assert!(
            (leak - 1e-3 * 50.0 * s4).abs() < 1e-12,
            "{leak} vs {}",
            0.05 * s4
        );
    }
    assert!(leak_after(50.0, 1e-3).0 > 5.0 * leak_after(50.0, 1e-4).0);
}
