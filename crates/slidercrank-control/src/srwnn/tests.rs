//! Unit tests of the SRWNN: flat layout, forward pass against an independent reference,
//! gradients against finite differences (f64 and f32, both modes), guards and error policy,
//! training steps and optimizers.
#![allow(clippy::needless_range_loop)]

use super::*;
use std::vec::Vec;

type W22 = Weights<f64, 2, 2>;

/// Independent reference of eqs. (18)-(23) on a flat weight vector (written from the paper,
/// not from the implementation): returns y(n) for every sample, starting from zero memory.
fn reference_run<const NI: usize, const NW: usize>(w: &[f64], xs: &[[f64; NI]]) -> Vec<f64> {
    let nn = NI * NW;
    let a = &w[..NI];
    let m = &w[NI..NI + nn];
    let d = &w[NI + nn..NI + 2 * nn];
    let th = &w[NI + 2 * nn..NI + 3 * nn];
    let ww = &w[NI + 3 * nn..];
    let mut mem = vec![0.0; nn];
    let mut out = Vec::new();
    for x in xs {
        let mut y: f64 = (0..NI).map(|k| a[k] * x[k]).sum();
        let mut new_mem = vec![0.0; nn];
        for j in 0..NW {
            let mut prod = 1.0;
            for k in 0..NI {
                let i = j * NI + k;
                let u = x[k] + mem[i] * th[i];
                let z = (u - m[i]) / d[i];
                let p = -z * (-0.5 * z * z).exp();
                new_mem[i] = p;
                prod *= p;
            }
            y += ww[j] * prod;
        }
        mem = new_mem;
        out.push(y);
    }
    out
}

fn inputs<const NI: usize>(n: usize, amp: f64) -> Vec<[f64; NI]> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.01;
            let mut x = [0.0; NI];
            for (k, v) in x.iter_mut().enumerate() {
                *v = amp * ((1.3 + 0.7 * k as f64) * t + 0.4 * k as f64).sin();
            }
            x
        })
        .collect()
}

fn mild<const NI: usize, const NW: usize>(seed: u64) -> Srwnn<f64, NI, NW> {
    Srwnn::random(seed)
}

fn flat<const NI: usize, const NW: usize>(w: &Weights<f64, NI, NW>) -> Vec<f64> {
    let mut v = vec![0.0; Weights::<f64, NI, NW>::LEN];
    w.copy_to_slice(&mut v).unwrap();
    v
}

#[test]
fn flat_layout_is_j_major_and_round_trips() {
    assert_eq!(W22::LEN, 16);
    assert_eq!(Weights::<f64, 5, 8>::LEN, 5 + 3 * 40 + 8);
    let mut w = W22::zeros();
    for i in 0..W22::LEN {
        w.set(i, i as f64).unwrap();
    }
    assert_eq!(w.a, [0.0, 1.0]);
    assert_eq!(w.m, [[2.0, 3.0], [4.0, 5.0]]);
    assert_eq!(w.d, [[6.0, 7.0], [8.0, 9.0]]);
    assert_eq!(w.theta, [[10.0, 11.0], [12.0, 13.0]]);
    assert_eq!(w.w, [14.0, 15.0]);
    let v: Vec<f64> = w.iter().collect();
    assert_eq!(v, (0..16).map(|i| i as f64).collect::<Vec<_>>());
    for i in 0..W22::LEN {
        assert_eq!(W22::index(W22::slot(i).unwrap()), Some(i));
        assert_eq!(w.get(i), Some(i as f64));
    }
    assert_eq!(W22::slot(16), None);
    assert!(w.set(16, 0.0).is_err());
    let back = W22::from_slice(&v).unwrap();
    assert_eq!(back, w);
    assert_eq!(
        W22::from_slice(&v[..15]),
        Err(SrwnnError::BadLength {
            expected: 16,
            got: 15
        })
    );
    // The same for a non-square size.
    type W35 = Weights<f64, 3, 5>;
    for i in 0..W35::LEN {
        assert_eq!(W35::index(W35::slot(i).unwrap()), Some(i));
    }
    assert_eq!(W35::slot(3 + 4), Some(Slot::M(1, 1)));
    assert_eq!(W35::slot(3 + 15 + 14), Some(Slot::D(4, 2)));
    // In-place scaling touches every entry once, like map.
    let mut w35 = W35::zeros();
    for i in 0..W35::LEN {
        w35.set(i, 1.0 + i as f64).unwrap();
    }
    let mapped = w35.map(|v| -0.75 * v);
    w35.scale(-0.75);
    assert_eq!(w35, mapped);
    assert_eq!(w35.get(W35::LEN - 1), Some(-0.75 * W35::LEN as f64));
}

#[test]
fn paper_preset_matches_eq_58() {
    let net = Srwnn::<f64, 2, 2>::paper();
    let v = flat(net.weights());
    let expected = [
        0.1999, 3.5, 3.7, 1.3, 7.1, 6.0, 0.7, 1.8999, 0.15, 6.4, 12.7, 10.4, 5.5, 0.9, 2.3, 1.2,
    ];
    assert_eq!(v, expected);
    // For inputs near zero the product nodes vanish and y is the linear PD part.
    let mut net = net;
    let y = net.forward(&[1e-3, 2e-3]).unwrap();
    let linear = 0.1999e-3 + 3.5 * 2e-3;
    assert!((y - linear).abs() < 1e-5, "y = {y}, linear part = {linear}");
}

#[test]
fn forward_matches_independent_reference() {
    fn check<const NI: usize, const NW: usize>(net0: Srwnn<f64, NI, NW>, amp: f64) {
        let xs = inputs::<NI>(400, amp);
        let want = reference_run::<NI, NW>(&flat(net0.weights()), &xs);
        let mut net = net0;
        for (x, w) in xs.iter().zip(want.iter()) {
            let y = net.forward(x).unwrap();
            assert!((y - w).abs() <= 1e-12 * (1.0 + w.abs()), "{y} vs {w}");
        }
    }
    check(Srwnn::<f64, 2, 2>::paper(), 0.5);
    check(mild::<2, 2>(3), 1.0);
    check(mild::<3, 4>(4), 1.0);
    check(mild::<5, 8>(5), 1.0);
}

/// Central finite difference of `f` in flat coordinate `i`.
fn fd<const NI: usize, const NW: usize>(
    w: &Weights<f64, NI, NW>,
    i: usize,
    h: f64,
    mut f: impl FnMut(&Weights<f64, NI, NW>) -> f64,
) -> f64 {
    let mut wp = *w;
    let mut wm = *w;
    *wp.get_mut(i).unwrap() += h;
    *wm.get_mut(i).unwrap() -= h;
    (f(&wp) - f(&wm)) / (2.0 * h)
}

fn assert_close(got: f64, want: f64, rel: f64, abs: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want.abs() + abs,
        "{what}: analytic {got:e} vs finite difference {want:e}"
    );
}

#[test]
fn truncated_gradient_matches_fd_with_memory_held_fixed() {
    fn check<const NI: usize, const NW: usize>(net0: Srwnn<f64, NI, NW>, warm: usize) {
        let xs = inputs::<NI>(warm + 1, 0.8);
        let mut net = net0;
        for x in &xs[..warm] {
            net.forward(x).unwrap();
        }
        let state = *net.state();
        let x = xs[warm];
        let mut g = Weights::zeros();
        let mut n2 = net;
        n2.forward_gradient(&x, GradientMode::Truncated, &mut g)
            .unwrap();
        // Non-trivial memory, otherwise the theta part is vacuous.
        assert!(state.memory.iter().flatten().any(|v| v.abs() > 1e-3));
        for i in 0..Weights::<f64, NI, NW>::LEN {
            let want = fd(net.weights(), i, 1e-6, |w| {
                let mut t = Srwnn::new(*w, *net.config()).unwrap();
                t.set_state(state).unwrap();
                t.peek(&x).unwrap()
            });
            assert_close(g.get(i).unwrap(), want, 1e-6, 1e-9, &format!("index {i}"));
        }
    }
    check(mild::<2, 2>(11), 50);
    check(mild::<3, 4>(12), 50);
    check(mild::<5, 8>(13), 50);
    check(Srwnn::<f64, 2, 2>::paper(), 50);
}

/// y at the last step of `xs`, run from reset with weights `w`.
fn run_last<const NI: usize, const NW: usize>(
    w: &Weights<f64, NI, NW>,
    cfg: &SrwnnConfig<f64>,
    xs: &[[f64; NI]],
) -> f64 {
    let mut t = Srwnn::new(*w, *cfg).unwrap();
    let mut y = 0.0;
    for x in xs {
        y = t.forward(x).unwrap();
    }
    y
}

fn exact_check<const NI: usize, const NW: usize>(
    net0: Srwnn<f64, NI, NW>,
    xs: &[[f64; NI]],
    h: f64,
    rel: f64,
) -> f64 {
    let mut net = net0;
    net.reset();
    let n = xs.len();
    for x in &xs[..n - 1] {
        net.forward(x).unwrap();
    }
    let mut g = Weights::zeros();
    net.forward_gradient(&xs[n - 1], GradientMode::Exact, &mut g)
        .unwrap();
    assert_eq!(net.sensitivity_clips(), 0);
    let mut worst: f64 = 0.0;
    let scale = g.max_abs().max(1e-6);
    for i in 0..Weights::<f64, NI, NW>::LEN {
        let want = fd(net0.weights(), i, h, |w| run_last(w, net0.config(), xs));
        let got = g.get(i).unwrap();
        worst = worst.max((got - want).abs() / scale);
        assert_close(got, want, rel, rel * scale, &format!("index {i}"));
    }
    worst
}

#[test]
fn exact_gradient_matches_fd_over_whole_sequence() {
    // Mild weights: 500 steps from reset.
    exact_check(mild::<2, 2>(21), &inputs::<2>(500, 1.0), 1e-6, 1e-6);
    exact_check(mild::<3, 4>(22), &inputs::<3>(500, 1.0), 1e-6, 1e-6);
    exact_check(mild::<5, 8>(23), &inputs::<5>(300, 1.0), 1e-6, 1e-6);
    // Stronger self-feedback, where truncated and exact differ clearly. Over 500 steps the
    // finite differences of this one stop converging in h (round-off amplified through the
    // feedback), so the window is 200 steps.
    let mut w = *mild::<2, 2>(24).weights();
    w.theta = [[1.5, -1.2], [0.9, 2.0]];
    let net = Srwnn::new(w, SrwnnConfig::default()).unwrap();
    exact_check(net, &inputs::<2>(200, 1.0), 1e-6, 1e-6);
}

#[test]
fn exact_gradient_paper_weights_short_window() {
    // The paper's weights make phi_12 oscillate chaotically (see docs/srwnn.md): the exact
    // gradient grows by about 1e3 within 100 steps and central differences stop converging
    // in h there. Over 40 steps (inputs of tracking-error size, 0.05) and 20 steps (0.5)
    // they converge, with a small step.
    exact_check(
        Srwnn::<f64, 2, 2>::paper(),
        &inputs::<2>(40, 0.05),
        1e-8,
        1e-5,
    );
    exact_check(
        Srwnn::<f64, 2, 2>::paper(),
        &inputs::<2>(20, 0.5),
        1e-7,
        1e-5,
    );
}

#[test]
fn exact_and_truncated_agree_without_feedback_and_differ_with_it() {
    let mut w = *mild::<2, 3>(31).weights();
    w.theta = [[0.0; 2]; 3];
    let mut a = Srwnn::new(w, SrwnnConfig::default()).unwrap();
    let mut b = a;
    let (mut ga, mut gb) = (Weights::zeros(), Weights::zeros());
    for x in inputs::<2>(50, 1.0) {
        a.forward_gradient(&x, GradientMode::Exact, &mut ga)
            .unwrap();
        b.forward_gradient(&x, GradientMode::Truncated, &mut gb)
            .unwrap();
        for (p, q) in ga.iter().zip(gb.iter()) {
            // theta-gradients and dz/dm, dz/dd coincide when theta = 0.
            assert!((p - q).abs() <= 1e-14 * (1.0 + p.abs()));
        }
    }
    w.theta = [[0.8; 2]; 3];
    let mut c = Srwnn::new(w, SrwnnConfig::default()).unwrap();
    let mut d = c;
    for x in inputs::<2>(50, 1.0) {
        c.forward_gradient(&x, GradientMode::Exact, &mut ga)
            .unwrap();
        d.forward_gradient(&x, GradientMode::Truncated, &mut gb)
            .unwrap();
    }
    let mut diff = ga;
    diff.axpy(-1.0, &gb);
    assert!(diff.norm() > 1e-3 * ga.norm(), "modes should differ");
}

#[test]
fn f32_gradients_match_f64_and_finite_differences() {
    let net64 = mild::<2, 3>(41);
    let w32: Weights<f32, 2, 3> = {
        let v = flat(net64.weights());
        let v32: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        Weights::from_slice(&v32).unwrap()
    };
    let w64: Weights<f64, 2, 3> = {
        let mut v = vec![0.0f32; Weights::<f32, 2, 3>::LEN];
        w32.copy_to_slice(&mut v).unwrap();
        Weights::from_slice(&v.iter().map(|&x| x as f64).collect::<Vec<_>>()).unwrap()
    };
    let xs = inputs::<2>(200, 1.0);
    for mode in [GradientMode::Truncated, GradientMode::Exact] {
        let mut a = Srwnn::<f32, 2, 3>::new(w32, SrwnnConfig::default()).unwrap();
        let mut b = Srwnn::<f64, 2, 3>::new(w64, SrwnnConfig::default()).unwrap();
        let (mut ga, mut gb) = (Weights::zeros(), Weights::zeros());
        for x in &xs {
            let x32 = [x[0] as f32, x[1] as f32];
            let ya = a.forward_gradient(&x32, mode, &mut ga).unwrap();
            let yb = b.forward_gradient(x, mode, &mut gb).unwrap();
            assert!((ya as f64 - yb).abs() < 1e-5 * (1.0 + yb.abs()));
        }
        let scale = gb.max_abs();
        for (p, q) in ga.iter().zip(gb.iter()) {
            assert!((p as f64 - q).abs() < 1e-4 * scale, "{p} vs {q}");
        }
    }
    // f32 finite differences (truncated, memory held fixed) with a step fitting f32.
    let mut net = Srwnn::<f32, 2, 3>::new(w32, SrwnnConfig::default()).unwrap();
    for x in &xs[..30] {
        net.forward(&[x[0] as f32, x[1] as f32]).unwrap();
    }
    let state = *net.state();
    let x = [0.3f32, -0.2];
    let mut g = Weights::zeros();
    let mut n2 = net;
    n2.forward_gradient(&x, GradientMode::Truncated, &mut g)
        .unwrap();
    let h = 1e-2f32;
    for i in 0..Weights::<f32, 2, 3>::LEN {
        let eval = |dv: f32| {
            let mut w = *net.weights();
            *w.get_mut(i).unwrap() += dv;
            let mut t = Srwnn::new(w, *net.config()).unwrap();
            t.set_state(state).unwrap();
            t.peek(&x).unwrap()
        };
        let want = (eval(h) - eval(-h)) / (2.0 * h);
        let got = g.get(i).unwrap();
        assert!(
            (got - want).abs() <= 2e-3 + 1e-2 * want.abs(),
            "index {i}: {got} vs {want}"
        );
    }
}

#[test]
fn dilation_guard_keeps_sign_and_minimum() {
    let mut w = W22::splat(0.5);
    w.d = [[0.0, -1e-9], [2e-4, -3.0]];
    let net = Srwnn::new(w, SrwnnConfig::default()).unwrap();
    assert_eq!(net.weights().d, [[1e-3, -1e-3], [1e-3, -3.0]]);
    // An update that drives a dilation through zero stops at +-d_min.
    let mut net = net;
    let mut delta = W22::zeros();
    delta.d = [[-1.0, 1.0], [0.0, 0.0]];
    net.apply_update(&delta, 1e-3 + 1e-12).unwrap();
    // 1e-3 - (1e-3 + 1e-12) = -1e-12 -> -d_min; -1e-3 + (1e-3 + 1e-12) = 1e-12 -> +d_min.
    assert_eq!(net.weights().d[0], [-1e-3, 1e-3]);
    // Custom minimum, and an invalid one.
    let cfg = SrwnnConfig {
        d_min: 0.2,
        ..SrwnnConfig::default()
    };
    let net = Srwnn::new(w, cfg).unwrap();
    assert!(net.weights().d.iter().flatten().all(|d| d.abs() >= 0.2));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let cfg = SrwnnConfig {
            d_min: bad,
            ..SrwnnConfig::default()
        };
        assert_eq!(
            Srwnn::new(w, cfg).unwrap_err(),
            SrwnnError::InvalidConfig("d_min")
        );
    }
    // Output stays finite for any finite input with the guard at work.
    let mut w = W22::splat(1.0);
    w.d = [[0.0; 2]; 2];
    let mut net = Srwnn::new(w, SrwnnConfig::default()).unwrap();
    for x in [[0.0, 0.0], [1e-3, -1e-3], [5.0, 1e6]] {
        assert!(net.forward(&x).unwrap().is_finite());
    }
}

#[test]
fn non_finite_inputs_and_weights_are_rejected_and_leave_state_untouched() {
    let mut net = mild::<2, 2>(51);
    for x in inputs::<2>(20, 1.0) {
        net.forward(&x).unwrap();
    }
    let before = net;
    for (x, idx) in [
        ([f64::NAN, 0.0], 0),
        ([0.0, f64::INFINITY], 1),
        ([f64::NEG_INFINITY, f64::NAN], 0),
    ] {
        assert_eq!(
            net.forward(&x),
            Err(SrwnnError::NonFiniteInput { index: idx })
        );
        let mut g = W22::splat(7.0);
        assert!(net
            .forward_gradient(&x, GradientMode::Exact, &mut g)
            .is_err());
        assert_eq!(g, W22::splat(7.0), "gradient must not be written");
        assert!(net
            .train_step(&x, 0.0, &PerGroup::uniform(0.1), GradientMode::Exact)
            .is_err());
        assert_eq!(net, before);
    }
    // A finite but absurd input whose z overflows: rejected, state untouched.
    let mut w = *net.weights();
    w.d = [[1e-3; 2]; 2];
    net.set_weights(w).unwrap();
    let before = net;
    assert_eq!(
        net.forward(&[f64::MAX, 0.0]),
        Err(SrwnnError::NonFiniteResult)
    );
    assert_eq!(net, before);
    // Non-finite weights are rejected everywhere.
    let mut bad = *net.weights();
    bad.theta[1][0] = f64::NAN;
    assert_eq!(
        net.set_weights(bad),
        Err(SrwnnError::NonFiniteWeight { index: 2 + 8 + 2 })
    );
    assert_eq!(net, before);
    assert!(Srwnn::new(bad, SrwnnConfig::default()).is_err());
    let mut delta = W22::zeros();
    delta.w[0] = f64::INFINITY;
    assert!(net.apply_update(&delta, 1.0).is_err());
    assert!(net.apply_update(&W22::splat(f64::MAX), 10.0).is_err());
    assert_eq!(net, before);
    // Non-finite target and bad learning rates.
    let x = [0.1, 0.2];
    let lr = PerGroup::uniform(0.1);
    assert_eq!(
        net.train_step(&x, f64::NAN, &lr, GradientMode::Exact),
        Err(SrwnnError::NonFiniteTarget)
    );
    let bad_lr = PerGroup { d: -1.0, ..lr };
    assert_eq!(
        net.train_step(&x, 0.0, &bad_lr, GradientMode::Exact),
        Err(SrwnnError::InvalidConfig("lr.d"))
    );
    assert_eq!(net, before);
    // And the network still works afterwards.
    assert!(net.forward(&x).unwrap().is_finite());
}

#[test]
fn state_set_get_and_reset() {
    let mut net = mild::<2, 2>(61);
    for x in inputs::<2>(30, 1.0) {
        net.forward(&x).unwrap();
    }
    let s = *net.state();
    let y1 = net.peek(&[0.1, 0.1]).unwrap();
    net.reset();
    assert_eq!(*net.state(), SrwnnState::zeros());
    let y0 = net.peek(&[0.1, 0.1]).unwrap();
    assert_ne!(y0, y1);
    net.set_state(s).unwrap();
    assert_eq!(net.peek(&[0.1, 0.1]).unwrap(), y1);
    let mut bad = s;
    bad.memory[0][0] = 0.9;
    assert!(net.set_state(bad).is_err());
    bad.memory[0][0] = f64::NAN;
    assert!(net.set_state(bad).is_err());
}

#[test]
fn clamp_and_project() {
    let mut w = W22::splat(5.0);
    w.d = [[-5.0, 0.5], [5.0, -0.5]];
    let mut net = Srwnn::new(w, SrwnnConfig::default()).unwrap();
    let lim = PerGroup {
        a: 1.0,
        m: 2.0,
        d: 3.0,
        theta: 4.0,
        w: 0.5,
    };
    net.clamp_weights(&lim).unwrap();
    let c = net.weights();
    assert_eq!(c.a, [1.0; 2]);
    assert_eq!(c.m, [[2.0; 2]; 2]);
    assert_eq!(c.d, [[-3.0, 0.5], [3.0, -0.5]]);
    assert_eq!(c.theta, [[4.0; 2]; 2]);
    assert_eq!(c.w, [0.5; 2]);
    assert!(net.clamp_weights(&PerGroup { a: f64::NAN, ..lim }).is_err());
    assert!(net.clamp_weights(&PerGroup { w: 0.0, ..lim }).is_err());
    net.project_norm(1.0).unwrap();
    assert!(net.weight_norm() <= 1.0 + 1e-12);
    assert!(net.project_norm(-1.0).is_err());
}

/// Mean of e^2/2 over a sequence, from reset.
fn seq_loss<const NI: usize, const NW: usize>(
    net: &Srwnn<f64, NI, NW>,
    xs: &[[f64; NI]],
    ys: &[f64],
) -> f64 {
    let mut t = *net;
    t.reset();
    xs.iter()
        .zip(ys)
        .map(|(x, y)| {
            let e = y - t.forward(x).unwrap();
            0.5 * e * e
        })
        .sum::<f64>()
        / xs.len() as f64
}

#[test]
fn train_step_descends_and_matches_definition() {
    let mut net = mild::<2, 2>(71);
    let x = [0.3, -0.4];
    let lr = PerGroup {
        a: 0.1,
        m: 0.2,
        d: 0.3,
        theta: 0.4,
        w: 0.5,
    };
    let mut probe = net;
    let mut g = W22::zeros();
    let y = probe
        .forward_gradient(&x, GradientMode::Exact, &mut g)
        .unwrap();
    let e = net.train_step(&x, 1.0, &lr, GradientMode::Exact).unwrap();
    assert_eq!(e, 1.0 - y);
    let before = flat(probe.weights());
    let after = flat(net.weights());
    for i in 0..W22::LEN {
        let rate = lr.get(W22::slot(i).unwrap().group());
        let want = before[i] + rate * e * g.get(i).unwrap();
        assert!((after[i] - want).abs() < 1e-15);
    }
    assert_eq!(net.state(), probe.state());
}

#[test]
fn teacher_student_recovery_sgd_and_adam() {
    let teacher = mild::<2, 2>(81);
    let xs = inputs::<2>(600, 1.0);
    let mut t = teacher;
    let ys: Vec<f64> = xs.iter().map(|x| t.forward(x).unwrap()).collect();
    let mut w = *teacher.weights();
    for (i, v) in w.iter_mut().enumerate() {
        *v += 0.1 * if i % 2 == 0 { 1.0 } else { -1.0 };
    }
    let student0 = Srwnn::new(w, SrwnnConfig::default()).unwrap();
    let l0 = seq_loss(&student0, &xs, &ys);
    let mut s = student0;
    let lr = PerGroup::uniform(0.05);
    for _ in 0..100 {
        s.reset();
        for (x, y) in xs.iter().zip(&ys) {
            s.train_step(x, *y, &lr, GradientMode::Exact).unwrap();
        }
    }
    let l1 = seq_loss(&s, &xs, &ys);
    assert!(l1 < 1e-3 * l0, "sgd: loss {l0:e} -> {l1:e}");

    let mut s = student0;
    let mut opt = Adam::new(PerGroup::uniform(1e-4)).unwrap();
    for _ in 0..100 {
        s.reset();
        for (x, y) in xs.iter().zip(&ys) {
            s.train_step_with(x, *y, &mut opt, GradientMode::Exact)
                .unwrap();
        }
    }
    let l2 = seq_loss(&s, &xs, &ys);
    assert!(l2 < 1e-2 * l0, "adam: loss {l0:e} -> {l2:e}");

    let mut s = student0;
    let mut opt = Momentum::new(PerGroup::uniform(0.01), 0.9).unwrap();
    for _ in 0..100 {
        s.reset();
        for (x, y) in xs.iter().zip(&ys) {
            s.train_step_with(x, *y, &mut opt, GradientMode::Truncated)
                .unwrap();
        }
    }
    let l3 = seq_loss(&s, &xs, &ys);
    assert!(l3 < 1e-2 * l0, "momentum: loss {l0:e} -> {l3:e}");
}

#[test]
fn paper_weights_memory_oscillates() {
    // Documents the measured behaviour of eq. (58): with zero input the memory of wavelon
    // (1, 2) keeps oscillating instead of settling.
    let mut net = Srwnn::<f64, 2, 2>::paper();
    let mut lo: f64 = 1.0;
    let mut hi: f64 = -1.0;
    for n in 0..2000 {
        net.forward(&[0.0, 0.0]).unwrap();
        if n >= 1000 {
            let p = net.state().memory[0][1];
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    assert!(hi - lo > 0.5, "phi_12 range [{lo}, {hi}]");
}

#[test]
fn sensitivity_limit_bounds_exact_mode_and_counts_clips() {
    let cfg = SrwnnConfig {
        sensitivity_limit: 10.0,
        ..SrwnnConfig::default()
    };
    let mut net = Srwnn::new(*Srwnn::<f64, 2, 2>::paper().weights(), cfg).unwrap();
    let mut g = W22::zeros();
    for x in inputs::<2>(3000, 0.05) {
        net.forward_gradient(&x, GradientMode::Exact, &mut g)
            .unwrap();
        assert!(net
            .state()
            .sens
            .iter()
            .flatten()
            .flatten()
            .all(|v| v.abs() <= 10.0));
    }
    assert!(net.sensitivity_clips() > 0);
    net.reset();
    assert_eq!(net.sensitivity_clips(), 0);
}

#[test]
fn f32_exact_gradient_matches_fd_over_sequence() {
    let net: Srwnn<f32, 2, 2> = Srwnn::random(91);
    let xs: Vec<[f32; 2]> = inputs::<2>(60, 1.0)
        .iter()
        .map(|x| [x[0] as f32, x[1] as f32])
        .collect();
    let mut t = net;
    let mut g = Weights::zeros();
    for x in &xs {
        t.forward_gradient(x, GradientMode::Exact, &mut g).unwrap();
    }
    let last = |w: &Weights<f32, 2, 2>| {
        let mut s = Srwnn::new(*w, *net.config()).unwrap();
        let mut y = 0.0;
        for x in &xs {
            y = s.forward(x).unwrap();
        }
        y
    };
    let h = 1e-2f32;
    let scale = g.max_abs();
    for i in 0..Weights::<f32, 2, 2>::LEN {
        let (mut wp, mut wm) = (*net.weights(), *net.weights());
        *wp.get_mut(i).unwrap() += h;
        *wm.get_mut(i).unwrap() -= h;
        let want = (last(&wp) - last(&wm)) / (2.0 * h);
        let got = g.get(i).unwrap();
        assert!(
            (got - want).abs() <= 2e-3 * scale + 1e-2 * want.abs(),
            "index {i}: {got} vs {want}"
        );
    }
}

#[test]
fn vector_ops_match_the_flat_vector() {
    type W35 = Weights<f64, 3, 5>;
    let a = W35::random(1, &InitRanges::default());
    let b = W35::random(2, &InitRanges::default());
    let (fa, fb) = (flat(&a), flat(&b));
    let dot: f64 = fa.iter().zip(&fb).map(|(x, y)| x * y).sum();
    assert!((a.dot(&b) - dot).abs() < 1e-14);
    assert!((a.norm() - fa.iter().map(|x| x * x).sum::<f64>().sqrt()).abs() < 1e-14);
    let mut c = a;
    c.axpy(-0.5, &b);
    for (i, v) in c.iter().enumerate() {
        assert_eq!(v, fa[i] - 0.5 * fb[i]);
    }
    assert!(a.is_finite());
    let mut d = a;
    d.theta[4][2] = f64::NAN;
    assert!(!d.is_finite());
    assert_eq!(d.first_non_finite(), Some(3 + 30 + 14));
    // Finite entries whose sum overflows are still finite.
    let e = W35::splat(f64::MAX);
    assert!(e.is_finite());
    assert_eq!(e.first_non_finite(), None);
}

/// Max relative error of `f` against `reference` on `n + 1` evenly spaced points of `[lo, hi]`
/// plus `n` pseudo-random points (SplitMix64).
fn max_rel_err(
    lo: f64,
    hi: f64,
    n: usize,
    f: impl Fn(f64) -> f64,
    reference: impl Fn(f64) -> f64,
) -> f64 {
    let mut rng = SplitMix64::new(11);
    let mut worst: f64 = 0.0;
    for i in 0..=n {
        for x in [lo + (hi - lo) * i as f64 / n as f64, rng.uniform(lo, hi)] {
            let want = reference(x);
            let rel = ((f(x) - want) / want).abs();
            assert!(rel.is_finite(), "x = {x}");
            worst = worst.max(rel);
        }
    }
    worst
}

#[test]
fn exp_poly_accuracy_f64() {
    // The whole range of normal results, and the range the wavelet mostly sees (|z| < 6).
    let eps = f64::EPSILON; // 2.2e-16: 1 ulp at the bottom of a binade
    let wide = max_rel_err(-708.0, 0.0, 1_000_000, exp::exp_f64, f64::exp);
    let near = max_rel_err(-18.0, 0.0, 1_000_000, exp::exp_f64, f64::exp);
    let pos = max_rel_err(0.0, 709.0, 100_000, exp::exp_f64, f64::exp);
    std::println!("exp_f64 max rel err: [-708, 0] {wide:e}, [-18, 0] {near:e}, [0, 709] {pos:e}");
    assert!(wide <= 2.0 * eps && near <= 2.0 * eps && pos <= 2.0 * eps);
    // The generic entry point runs this kernel for f64.
    for x in [-700.0f64, -3.3, -0.5, -1e-9, 0.0, 2.5] {
        assert_eq!(exp_poly(x).to_bits(), exp::exp_f64(x).to_bits());
    }
    // Special values and the flushed ends.
    assert_eq!(exp::exp_f64(0.0), 1.0);
    assert!(exp::exp_f64(f64::NAN).is_nan());
    assert_eq!(exp::exp_f64(f64::NEG_INFINITY), 0.0);
    assert_eq!(exp::exp_f64(-1e300), 0.0);
    assert_eq!(exp::exp_f64(f64::INFINITY), f64::INFINITY);
    for i in 0..=1000 {
        let x = -708.0 - 40.0 * i as f64 / 1000.0;
        assert!((exp::exp_f64(x) - x.exp()).abs() <= 3.3e-308, "x = {x}");
    }
}

#[test]
fn exp_poly_accuracy_f32() {
    let eps = f32::EPSILON as f64; // 1.2e-7
    let f = |x: f64| exp::exp_f32(x as f32) as f64;
    // Reference: the f64 exp of the same f32 argument.
    let r = |x: f64| (x as f32 as f64).exp();
    let wide = max_rel_err(-87.0, 0.0, 1_000_000, f, r);
    let near = max_rel_err(-18.0, 0.0, 1_000_000, f, r);
    let pos = max_rel_err(0.0, 88.0, 100_000, f, r);
    std::println!("exp_f32 max rel err: [-87, 0] {wide:e}, [-18, 0] {near:e}, [0, 88] {pos:e}");
    assert!(wide <= 2.0 * eps && near <= 2.0 * eps && pos <= 2.0 * eps);
    for x in [-80.0f32, -3.3, -0.5, -1e-6, 0.0, 2.5] {
        assert_eq!(exp_poly(x).to_bits(), exp::exp_f32(x).to_bits());
    }
    assert_eq!(exp::exp_f32(0.0), 1.0);
    assert!(exp::exp_f32(f32::NAN).is_nan());
    assert_eq!(exp::exp_f32(f32::NEG_INFINITY), 0.0);
    assert_eq!(exp::exp_f32(-1e30), 0.0);
    assert_eq!(exp::exp_f32(f32::INFINITY), f32::INFINITY);
    for i in 0..=1000 {
        let x = -87.0 - 20.0 * i as f64 / 1000.0;
        assert!(
            (exp::exp_f32(x as f32) as f64 - x.exp()).abs() <= 1.2e-38,
            "x = {x}"
        );
    }
}
