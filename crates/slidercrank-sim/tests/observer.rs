//! The sliding-mode velocity observer on the simulator's plant: the plant is driven open loop
//! by a known force and the observer, fed the plant's positions and that force, must recover
//! the velocities (convergence from a zero estimate, noise, model mismatch, projection).

use nalgebra::Vector4;
use slidercrank_control::control::Fault;
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observer::{ModelTerm, Observer, ObserverConfig, VelocityProjection};
use slidercrank_control::Real;
use slidercrank_sim::plant::{open_loop, OpenLoopRun, PlantConfig};

/// Sample time of every test here, s.
const DT: f64 = 1e-3;
/// Peak slider speed of the paper's reference, m/s.
const PEAK_SPEED: f64 = 0.3 * 2.5133;

fn force_profile(t: f64) -> f64 {
    2.0 * (3.0 * t).sin()
}

/// The plant `params` from the spec's initial state, `force(k dt)` held over sample `k`,
/// `n` samples.
fn motion(params: Params<f64>, n: usize, force: impl Fn(f64) -> f64) -> OpenLoopRun<f64> {
    let f: Vec<f64> = (0..n).map(|k| force(k as f64 * DT)).collect();
    let model = SliderCrank::new(params).unwrap();
    open_loop(model, PlantConfig::default(), &f, DT, None, None).unwrap()
}

fn vec4<T: Real>(v: &[f64; 4]) -> Vector4<T> {
    Vector4::from_fn(|i, _| nalgebra::convert(v[i]))
}

fn to_f64<T: Real>(x: T) -> f64 {
    nalgebra::try_convert(x).unwrap_or(f64::NAN)
}

/// Runs the observer (in precision `T`) on the motion from a zero velocity estimate; per
/// sample, the slider velocity error and the norm of the velocity error (m/s, mixed units).
fn run<T: Real>(cfg: ObserverConfig<T>, m: &OpenLoopRun<f64>) -> Vec<(f64, f64)> {
    let mut obs = Observer::new(cfg).unwrap();
    let dt: T = nalgebra::convert(DT);
    obs.reset(&vec4(&m.samples[0].q), &Vector4::zeros())
        .unwrap();
    let mut errs = Vec::new();
    let mut f_prev = T::zero();
    for (k, s) in m.samples[..m.force.len()].iter().enumerate() {
        let out = obs.update(&vec4(&s.q), f_prev, dt);
        assert_eq!(out.fault, Fault::None);
        let ev: Vector4<f64> = out.qd_hat.map(to_f64) - Vector4::from(s.qd);
        errs.push((ev[3].abs(), ev.norm()));
        f_prev = nalgebra::convert(m.force[k]);
    }
    errs
}

fn max_after(errs: &[(f64, f64)], from: usize) -> (f64, f64) {
    errs[from..]
        .iter()
        .fold((0.0, 0.0), |acc, e| (acc.0.max(e.0), acc.1.max(e.1)))
}

#[test]
fn tuned_observer_converges_from_zero_velocity_f64() {
    let m = motion(Params::paper(), 2000, force_profile);
    for (proj, integral) in [
        (VelocityProjection::None, false),
        (VelocityProjection::Tangent, false),
        (VelocityProjection::Tangent, true),
    ] {
        let mut cfg = if integral {
            ObserverConfig::<f64>::tuned_integral()
        } else {
            ObserverConfig::tuned()
        };
        cfg.projection = proj;
        let errs = run(cfg, &m);
        let initial = errs[0].1;
        assert!(initial > 1.0, "initial velocity error {initial}");
        let (slider, all) = max_after(&errs, 500);
        println!(
            "{proj:?} integral {integral}: initial {initial:.3e}, after 0.5 s max |ev| {all:.3e}, slider {slider:.3e}"
        );
        // From 0.5 s on: the whole velocity error below 1e-4 of its initial value and the
        // slider velocity error below 1e-4 of the peak slider speed 0.754 m/s.
        assert!(
            all < 1e-4 * initial,
            "{proj:?} integral {integral}: max |ev| after 0.5 s = {all}"
        );
        assert!(
            slider < 1e-4 * PEAK_SPEED,
            "{proj:?}: max slider error = {slider}"
        );
    }
}

#[test]
fn tuned_observer_converges_f32() {
    let m = motion(Params::paper(), 2000, force_profile);
    let errs = run(ObserverConfig::<f32>::tuned(), &m);
    let (slider, all) = max_after(&errs, 500);
    println!("f32: after 0.5 s max |ev| {all:.3e}, slider {slider:.3e}");
    // f32 rounding of the unwrapped angles (~1e-6 rad) sets a floor; still 1e-3 of the peak.
    assert!(all < 1e-3 * errs[0].1, "max |ev| = {all}");
    assert!(slider < 1e-3 * PEAK_SPEED, "max slider error = {slider}");
}

#[test]
fn paper_observer_does_not_converge() {
    // k0 = k1 = 1e-5 and no damping: in 2 s the velocity error stays at its initial size.
    let m = motion(Params::paper(), 2000, force_profile);
    let errs = run(ObserverConfig::<f64>::paper(), &m);
    let (_, all) = max_after(&errs, 1500);
    assert!(all > 0.5 * errs[0].1, "paper observer error {all}");
}

#[test]
fn tangent_projection_satisfies_constraints() {
    let mech = SliderCrank::<f64>::paper();
    let m = motion(Params::paper(), 50, force_profile);
    let mut cfg = ObserverConfig::tuned();
    cfg.projection = VelocityProjection::Tangent;
    let mut obs = Observer::new(cfg).unwrap();
    obs.reset(
        &Vector4::from(m.samples[0].q),
        &Vector4::new(1.0, -2.0, 0.5, 0.3),
    )
    .unwrap();
    for (k, s) in m.samples[..m.force.len()].iter().enumerate() {
        let q = Vector4::from(s.q);
        let out = obs.update(&q, m.force[k], DT);
        let a = mech.constraint_jacobian(&q);
        assert!((a * out.qd_hat).norm() < 1e-12);
    }
}

#[test]
fn unconstrained_model_term_runs() {
    let m = motion(Params::paper(), 1000, force_profile);
    let mut cfg = ObserverConfig::<f64>::tuned();
    cfg.model_term = ModelTerm::Unconstrained;
    let errs = run(cfg, &m);
    // The open-chain model is wrong for the closed chain, but the feedback keeps the error
    // bounded by the model error times lp / k1 (0.04 s).
    let (_, all) = max_after(&errs, 500);
    assert!(all.is_finite() && all < 0.5, "{all}");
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
    let m = motion(Params::paper(), 2000, force_profile);
    let mut obs = Observer::new(cfg).unwrap();
    obs.reset(&Vector4::from(m.samples[0].q), &Vector4::zeros())
        .unwrap();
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
    for (k, smp) in m.samples[..m.force.len()].iter().enumerate() {
        let mut q = Vector4::from(smp.q);
        for i in 0..4 {
            q[i] += noise();
        }
        let out = obs.update(&q, f_prev, DT);
        f_prev = m.force[k];
        if k >= 500 {
            se += (out.qd_hat[3] - smp.qd[3]).powi(2);
            n += 1;
        }
    }
    let rms = (se / n as f64).sqrt();
    println!("{name}, noise 1e-5: RMS slider velocity error {rms:.3e} m/s");
    assert!(rms < 1e-4, "{name}: {rms}");
}

#[test]
fn integral_injection_removes_the_mismatch_bias() {
    // True plant 30% heavier than the observer's model: the tuned observer keeps a velocity
    // bias of about (lp / k1) delta; the integral injection estimates delta and removes it.
    let m = motion(Params::paper().scaled_inertia(1.3), 3000, |t| {
        8.0 * (3.0 * t).sin()
    });
    let rms_after = |cfg: ObserverConfig<f64>| {
        let errs = run(cfg, &m);
        let tail = &errs[1000..];
        (tail.iter().map(|e| e.0 * e.0).sum::<f64>() / tail.len() as f64).sqrt()
    };
    let plain = rms_after(ObserverConfig::tuned());
    let integral = rms_after(ObserverConfig::tuned_integral());
    println!("30% heavier plant: RMS slider velocity error after 1 s: tuned {plain:.3e}, with integral {integral:.3e}");
    assert!(ObserverConfig::<f64>::tuned_integral().stable_for(DT));
    assert!(plain > 1e-4, "{plain}");
    assert!(integral < 0.2 * plain, "{integral} vs {plain}");
}
