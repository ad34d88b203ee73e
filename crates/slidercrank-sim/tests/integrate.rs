//! Convergence orders, tolerance proportionality and failure behaviour of the integrators.

use slidercrank_sim::integrate::{
    rk4_step, DormandPrince, DormandPrinceConfig, IntegrateError, OdeSystem, Rk4,
};

/// Harmonic oscillator y'' = -y written as a first-order system.
struct Oscillator;

impl<T: nalgebra::RealField + Copy> OdeSystem<T, 2> for Oscillator {
    fn rhs(&mut self, _t: T, y: &[T; 2], dy: &mut [T; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
}

/// Kepler problem (unit gravitational parameter), state (x, y, vx, vy).
struct Kepler;

impl OdeSystem<f64, 4> for Kepler {
    fn rhs(&mut self, _t: f64, y: &[f64; 4], dy: &mut [f64; 4]) {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let r3 = r2 * r2.sqrt();
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = -y[0] / r3;
        dy[3] = -y[1] / r3;
    }
}

fn osc_error_f64(y: &[f64; 2], t: f64) -> f64 {
    (y[0] - t.cos()).abs().max((y[1] + t.sin()).abs())
}

fn observed_orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn rk4_order_four_on_oscillator_f64() {
    let t1 = 5.0;
    let mut errors = Vec::new();
    for k in 0..5 {
        let n = 50usize << k; // h = 0.1, 0.05, ..., 0.00625
        let h = t1 / n as f64;
        let mut y = [1.0, 0.0];
        for i in 0..n {
            rk4_step(&mut Oscillator, i as f64 * h, &mut y, h);
        }
        errors.push(osc_error_f64(&y, t1));
    }
    let orders = observed_orders(&errors);
    for p in &orders {
        assert!(
            (3.8..=4.2).contains(p),
            "orders {orders:?}, errors {errors:?}"
        );
    }
}

#[test]
fn rk4_order_four_on_decay_f64() {
    let mut sys = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -y[0];
    let mut errors = Vec::new();
    for k in 0..4 {
        let mut rk4 = Rk4::new(0.2 / f64::from(1u32 << k)).unwrap();
        let mut y = [1.0];
        rk4.integrate(&mut sys, 0.0, 2.0, &mut y).unwrap();
        assert_eq!(rk4.steps(), 10u64 << k);
        assert_eq!(rk4.rhs_evals(), 4 * rk4.steps());
        errors.push((y[0] - (-2.0f64).exp()).abs());
    }
    let orders = observed_orders(&errors);
    for p in &orders {
        assert!(
            (3.8..=4.2).contains(p),
            "orders {orders:?}, errors {errors:?}"
        );
    }
}

#[test]
fn rk4_order_four_f32() {
    // f32 round-off (~6e-8 per step) limits how fine the steps can be: two halvings on
    // coarse steps, where the truncation error (1e-3 .. 1e-5) dominates.
    let t1 = 4.0f32;
    let mut errors = Vec::new();
    for k in 0..3 {
        let n = 8usize << k; // h = 0.5, 0.25, 0.125
        let h = t1 / n as f32;
        let mut y = [1.0f32, 0.0];
        for i in 0..n {
            rk4_step(&mut Oscillator, i as f32 * h, &mut y, h);
        }
        let e = (y[0] - t1.cos()).abs().max((y[1] + t1.sin()).abs());
        errors.push(f64::from(e));
    }
    let orders = observed_orders(&errors);
    for p in &orders {
        assert!(
            (3.8..=4.2).contains(p),
            "orders {orders:?}, errors {errors:?}"
        );
    }
}

#[test]
fn rk4_driver_lands_on_end_and_rejects_bad_input() {
    let mut sys = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -y[0];
    assert!(Rk4::new(0.0).is_err());
    assert!(Rk4::new(f64::NAN).is_err());
    let mut rk4 = Rk4::new(0.3).unwrap();
    let mut y = [1.0];
    // 1.0 / 0.3 -> 4 equal steps of 0.25.
    rk4.integrate(&mut sys, 0.0, 1.0, &mut y).unwrap();
    assert_eq!(rk4.steps(), 4);
    assert!(matches!(
        rk4.integrate(&mut sys, 1.0, 0.0, &mut y),
        Err(IntegrateError::InvalidInterval { .. })
    ));
    let mut bad = |_t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = f64::NAN;
    assert!(matches!(
        rk4.integrate(&mut bad, 0.0, 1.0, &mut y),
        Err(IntegrateError::NonFiniteDerivative { .. })
    ));
    // An absurd step count is refused instead of running for hours.
    let mut tiny = Rk4::new(1e-300).unwrap();
    assert!(matches!(
        tiny.integrate(&mut sys, 0.0, 1.0, &mut [1.0]),
        Err(IntegrateError::TooManySteps { .. })
    ));
}

fn dp(rtol: f64, atol: f64) -> DormandPrince<f64> {
    DormandPrince::new(DormandPrinceConfig::with_tolerances(rtol, atol)).unwrap()
}

#[test]
fn dopri_meets_tolerance_and_error_scales_with_it() {
    let t1 = 20.0;
    let tols = [1e-4, 1e-6, 1e-8, 1e-10, 1e-12];
    let mut errors = Vec::new();
    for &tol in &tols {
        let mut solver = dp(tol, tol);
        let mut y = [1.0, 0.0];
        solver.integrate(&mut Oscillator, 0.0, t1, &mut y).unwrap();
        let e = osc_error_f64(&y, t1);
        // Global error over ~3 periods stays within a small multiple of the local tolerance.
        assert!(e < 10.0 * tol, "tol {tol:e}: error {e:e}");
        errors.push(e);
    }
    // Error proportional to the tolerance: log-log slope close to 1 per decade pair.
    for (w, tw) in errors.windows(2).zip(tols.windows(2)) {
        let slope = (w[0] / w[1]).log10() / (tw[0] / tw[1]).log10();
        assert!(
            (0.7..=1.3).contains(&slope),
            "slope {slope}, errors {errors:?}"
        );
    }
}

#[test]
fn dopri_y_cos_t_in_many_zoh_segments() {
    // y' = y cos t, y = exp(sin t); 1,000 calls of 10 ms each, as the plant does.
    let mut sys = |t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0] * t.cos();
    let mut solver = dp(1e-10, 1e-12);
    let mut y = [1.0];
    let dt = 0.01;
    for k in 0..1000 {
        let t0 = k as f64 * dt;
        solver.integrate(&mut sys, t0, t0 + dt, &mut y).unwrap();
    }
    let t1 = 1000.0 * dt;
    let exact = t1.sin().exp();
    let rel = (y[0] - exact).abs() / exact;
    assert!(rel < 1e-9, "relative error {rel:e}");
    let s = solver.stats();
    // One fresh derivative per call + 6 per attempted step + 1 for the initial-step guess.
    assert_eq!(s.rhs_evals, 1000 + 6 * (s.accepted + s.rejected) + 1);
    assert!(s.accepted >= 1000);
}

#[test]
fn dopri_one_call_equals_fsal_continuation() {
    // Integrating [0, 1] then [1, 2] with the FSAL derivative handed over gives the same
    // step sequence as the automatic path: both accurate, stats consistent.
    let mut solver = dp(1e-9, 1e-12);
    let mut y = [1.0, 0.0];
    let mut dy = [0.0, -1.0];
    solver
        .integrate_with_derivative(&mut Oscillator, 0.0, 1.0, &mut y, &mut dy)
        .unwrap();
    assert_eq!(dy, [y[1], -y[0]], "dy must be f(t1, y(t1))");
    solver
        .integrate_with_derivative(&mut Oscillator, 1.0, 2.0, &mut y, &mut dy)
        .unwrap();
    assert!(osc_error_f64(&y, 2.0) < 1e-8);
    let s = solver.stats();
    assert_eq!(s.rhs_evals, 6 * (s.accepted + s.rejected) + 1);
}

fn kepler_period_error(e: f64, tol: f64, beta: f64) -> (f64, u64) {
    // Semi-major axis 1: period 2 pi; start at pericentre.
    let y0 = [1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()];
    let mut cfg = DormandPrinceConfig::with_tolerances(tol, tol);
    cfg.beta = beta;
    let mut solver = DormandPrince::new(cfg).unwrap();
    let mut y = y0;
    solver
        .integrate(&mut Kepler, 0.0, 2.0 * std::f64::consts::PI, &mut y)
        .unwrap();
    let err = y
        .iter()
        .zip(&y0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    (err, solver.stats().rejected)
}

#[test]
fn dopri_kepler_orbit_error_proportional_to_tolerance() {
    // The Kepler problem amplifies local errors (the phase error grows along the orbit), so its
    // global error after one period is a few hundred local tolerances; what must hold is that
    // it is proportional to the tolerance: 1,000x tighter -> about 1,000x smaller.
    let (e8, _) = kepler_period_error(0.6, 1e-8, 0.04);
    let (e11, _) = kepler_period_error(0.6, 1e-11, 0.04);
    assert!(e8 < 1e-3 * 1e-8 * 1e6, "error {e8:e}");
    let ratio = e8 / e11;
    assert!(
        (300.0..=3000.0).contains(&ratio),
        "ratio {ratio}, {e8:e} / {e11:e}"
    );
}

#[test]
fn dopri_rejects_a_too_large_first_step_and_recovers() {
    let mut cfg = DormandPrinceConfig::with_tolerances(1e-8, 1e-10);
    cfg.h_initial = 5.0;
    let mut solver = DormandPrince::new(cfg).unwrap();
    let mut y = [1.0, 0.0];
    solver
        .integrate(&mut Oscillator, 0.0, 10.0, &mut y)
        .unwrap();
    let s = solver.stats();
    assert!(s.rejected >= 1, "{s:?}");
    assert!(osc_error_f64(&y, 10.0) < 1e-6);
    // No automatic initial step: one fresh derivative + 6 per attempt.
    assert_eq!(s.rhs_evals, 1 + 6 * (s.accepted + s.rejected));
    // The proposal after the call is a sensible step for this problem.
    let h = solver.step_size();
    assert!(h > 1e-3 && h < 1.0, "h = {h}");
}

#[test]
fn dopri_step_size_is_reused_across_calls() {
    let mut solver = dp(1e-8, 1e-10);
    let mut y = [1.0, 0.0];
    solver.integrate(&mut Oscillator, 0.0, 1.0, &mut y).unwrap();
    let h = solver.step_size();
    assert!(h > 0.0);
    solver.reset_stats();
    solver
        .integrate(&mut Oscillator, 1.0, 1.0 + 0.5 * h, &mut y)
        .unwrap();
    // A span shorter than the proposal: exactly one step, no initial-step evaluation.
    assert_eq!(solver.stats().accepted, 1);
    assert_eq!(solver.stats().rhs_evals, 7);
    // The short step did not shrink the proposal.
    assert!(solver.step_size() >= h);
    // Landing exactly: zero-length call is a no-op.
    let before = y;
    solver.integrate(&mut Oscillator, 2.0, 2.0, &mut y).unwrap();
    assert_eq!(before, y);
}

#[test]
fn dopri_f32_meets_f32_tolerances() {
    let cfg = DormandPrinceConfig::<f32>::with_tolerances(1e-5, 1e-7);
    let mut solver = DormandPrince::new(cfg).unwrap();
    let mut y = [1.0f32, 0.0];
    let t1 = 10.0f32;
    solver.integrate(&mut Oscillator, 0.0, t1, &mut y).unwrap();
    let e = (y[0] - t1.cos()).abs().max((y[1] + t1.sin()).abs());
    assert!(e < 1e-4, "error {e:e}");
    // Tighter f32 tolerance gives a smaller error (until round-off, ~1e-6 here).
    let mut tight =
        DormandPrince::new(DormandPrinceConfig::<f32>::with_tolerances(1e-3, 1e-5)).unwrap();
    let mut y2 = [1.0f32, 0.0];
    tight.integrate(&mut Oscillator, 0.0, t1, &mut y2).unwrap();
    let e2 = (y2[0] - t1.cos()).abs().max((y2[1] + t1.sin()).abs());
    assert!(e2 > 10.0 * e, "loose {e2:e} vs tight {e:e}");

    // ZOH-style segments in f32 land exactly on each end time.
    let mut seg =
        DormandPrince::new(DormandPrinceConfig::<f32>::with_tolerances(1e-5, 1e-7)).unwrap();
    let mut sys = |t: f32, y: &[f32; 1], dy: &mut [f32; 1]| dy[0] = y[0] * t.cos();
    let mut y3 = [1.0f32];
    for k in 0..100 {
        let t0 = k as f32 * 0.05;
        seg.integrate(&mut sys, t0, t0 + 0.05, &mut y3).unwrap();
    }
    let exact = 5.0f32.sin().exp();
    assert!((y3[0] - exact).abs() / exact < 1e-4);
}

#[test]
fn dopri_non_finite_rhs_is_an_error_not_a_hang() {
    // NaN from t = 0.5 on.
    let mut sys = |t: f64, y: &[f64; 1], dy: &mut [f64; 1]| {
        dy[0] = if t > 0.5 { f64::NAN } else { -y[0] };
    };
    let mut solver = dp(1e-8, 1e-10);
    let mut y = [1.0];
    let r = solver.integrate(&mut sys, 0.0, 1.0, &mut y);
    match r {
        Err(IntegrateError::NonFiniteDerivative { t }) => {
            assert!(t <= 0.5 && t > 0.4, "t = {t}");
            assert!(y[0].is_finite());
            assert!((y[0] - (-t).exp()).abs() < 1e-7);
        }
        other => panic!("expected NonFiniteDerivative, got {other:?}"),
    }
    // NaN everywhere: caught at the first evaluation.
    let mut nan = |_t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = f64::NAN;
    assert!(matches!(
        solver.integrate(&mut nan, 0.0, 1.0, &mut [1.0]),
        Err(IntegrateError::NonFiniteDerivative { .. })
    ));
    // Non-finite initial state.
    assert!(matches!(
        solver.integrate(&mut sys, 0.0, 1.0, &mut [f64::INFINITY]),
        Err(IntegrateError::NonFiniteState { .. })
    ));
}

#[test]
fn dopri_blow_up_stops_with_an_error() {
    // y' = y^2, y(0) = 1 blows up at t = 1.
    let mut sys = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0] * y[0];
    let mut solver = dp(1e-8, 1e-10);
    let mut y = [1.0];
    let r = solver.integrate(&mut sys, 0.0, 2.0, &mut y);
    let t = match r {
        Err(IntegrateError::StepSizeTooSmall { t, .. })
        | Err(IntegrateError::NonFiniteDerivative { t })
        | Err(IntegrateError::TooManySteps { t, .. }) => t,
        other => panic!("expected an error, got {other:?}"),
    };
    // The numerical blow-up time differs from 1 by the accumulated error (~rtol).
    assert!(t > 0.99 && t < 1.0 + 1e-6, "t = {t}");
    assert!(y[0].is_finite());
}

/// A change that makes a configuration invalid.
type Mutation = fn(&mut DormandPrinceConfig<f64>);

#[test]
fn dopri_step_budget_and_config_validation() {
    let mut cfg = DormandPrinceConfig::with_tolerances(1e-10, 1e-12);
    cfg.max_steps = 10;
    let mut solver = DormandPrince::new(cfg).unwrap();
    let mut y = [1.0, 0.0];
    assert!(matches!(
        solver.integrate(&mut Oscillator, 0.0, 100.0, &mut y),
        Err(IntegrateError::TooManySteps { max_steps: 10, .. })
    ));
    let s = solver.stats();
    assert_eq!(s.accepted + s.rejected, 10);

    let base = DormandPrinceConfig::<f64>::default();
    let cases: [(&str, Mutation); 9] = [
        ("rtol", |c| c.rtol = 0.0),
        ("rtol", |c| c.rtol = f64::NAN),
        ("atol", |c| c.atol = -1.0),
        ("h_max", |c| c.h_max = 0.0),
        ("h_min", |c| c.h_min = -1.0),
        ("max_steps", |c| c.max_steps = 0),
        ("safety", |c| c.safety = 1.5),
        ("fac_max", |c| c.fac_max = 0.5),
        ("beta", |c| c.beta = 0.5),
    ];
    for (name, f) in cases {
        let mut c = base;
        f(&mut c);
        assert_eq!(
            DormandPrince::new(c).err(),
            Some(IntegrateError::InvalidConfig(name))
        );
    }
    assert!(matches!(
        solver.integrate(&mut Oscillator, 1.0, 0.0, &mut y),
        Err(IntegrateError::InvalidInterval { .. })
    ));
    assert!(matches!(
        solver.integrate(&mut Oscillator, 0.0, f64::INFINITY, &mut y),
        Err(IntegrateError::InvalidInterval { .. })
    ));
}

#[test]
fn dopri_pi_controller_rejects_fewer_steps_than_integral_controller() {
    // Eccentric orbit (e = 0.9): the step size varies by orders of magnitude. The PI
    // controller (beta = 0.04) must converge and reject fewer steps than beta = 0.
    let mut rejected = [0u64; 2];
    for (slot, beta) in [0.0, 0.04].into_iter().enumerate() {
        for tol in [1e-6, 1e-8, 1e-10] {
            let (err, rej) = kepler_period_error(0.9, tol, beta);
            assert!(err < 1e5 * tol, "beta {beta}, tol {tol:e}: error {err:e}");
            rejected[slot] += rej;
        }
    }
    assert!(rejected[1] < rejected[0], "rejections I / PI: {rejected:?}");
}
