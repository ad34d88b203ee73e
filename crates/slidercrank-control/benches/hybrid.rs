//! Criterion benchmarks of one full hybrid controller step (observer update + SRWNN forward
//! with gradient + online weight update + sliding-mode law), in f64 and f32, for the paper's
//! network (2 inputs, 2 product nodes) and an extended one (5 inputs, 4 and 8 product nodes),
//! plus the observer's model term alone (null-space form vs the 7 x 7 KKT LU).
//!
//! The step runs on a recorded trajectory of the paper's reference (positions on the closed
//! chain with a small offset, so that `s4` is not zero and the adaptation really updates).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;
use slidercrank_control::control::Controller;
use slidercrank_control::hybrid::{Hybrid, HybridConfig, InputSpec};
use slidercrank_control::model::SliderCrank;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::{constrained_acceleration, Observer, ObserverConfig};
use slidercrank_control::reference::{ReferenceSample, SineReference};
use slidercrank_control::srwnn::{GradientMode, InitRanges, Srwnn, SrwnnConfig, Weights};
use slidercrank_control::{c, Real};

const N: usize = 2048;

fn trajectory<T: Real>() -> (Vec<Vector4<T>>, Vec<ReferenceSample<T>>) {
    let mech = SliderCrank::<T>::paper();
    let r = SineReference::<T>::paper();
    let mut qs = Vec::with_capacity(N);
    let mut rs = Vec::with_capacity(N);
    for k in 0..N {
        let s = r.sample(&mech, c::<T>(k as f64 * 1e-3));
        qs.push(mech.kinematics(s.theta1 + c(0.003)).q);
        rs.push(s);
    }
    (qs, rs)
}

fn run<T: Real, C: Controller<T>>(
    cr: &mut Criterion,
    group: &str,
    name: &str,
    mut oc: ObservedController<T, C>,
) {
    let (qs, rs) = trajectory::<T>();
    oc.reset(&qs[0], &Vector4::zeros()).unwrap();
    let dt = c::<T>(1e-3);
    let mut k = 0usize;
    let mut g = cr.benchmark_group(group);
    g.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % N;
            let (est, out) = oc.update(black_box(&qs[k]), black_box(&rs[k]), dt);
            black_box((est.qd_hat[3], out.force))
        })
    });
    g.finish();
}

fn weights<T: Real, const NI: usize, const NW: usize>() -> Weights<T, NI, NW> {
    let w = Weights::<f64, NI, NW>::random(3, &InitRanges::default());
    let mut out = Weights::<T, NI, NW>::zeros();
    for (o, v) in out.iter_mut().zip(w.iter()) {
        *o = c(v);
    }
    out
}

fn bench_type<T: Real>(cr: &mut Criterion, ty: &str) {
    let group = format!("hybrid_step_{ty}");
    // The paper preset (2x2 network, truncated gradient, paper observer).
    let cfg = HybridConfig::<T, 2, 2>::paper();
    let oc = ObservedController::new(ObserverConfig::paper(), Hybrid::new(cfg).unwrap()).unwrap();
    run(cr, &group, "paper_2x2_truncated", oc);
    // The tuned law on the extended inputs, 5x4 and 5x8, exact and truncated gradients.
    for mode in [GradientMode::Exact, GradientMode::Truncated] {
        let tag = match mode {
            GradientMode::Exact => "exact",
            GradientMode::Truncated => "truncated",
        };
        let mut cfg = HybridConfig::with_weights(weights::<T, 5, 4>(), InputSpec::extended());
        cfg.adaptation.gradient = mode;
        let oc =
            ObservedController::new(ObserverConfig::tuned(), Hybrid::new(cfg).unwrap()).unwrap();
        run(cr, &group, &format!("tuned_5x4_{tag}"), oc);
        let mut cfg = HybridConfig::with_weights(weights::<T, 5, 8>(), InputSpec::extended());
        cfg.adaptation.gradient = mode;
        let oc =
            ObservedController::new(ObserverConfig::tuned(), Hybrid::new(cfg).unwrap()).unwrap();
        run(cr, &group, &format!("tuned_5x8_{tag}"), oc);
    }
    // Adaptation off: observer + forward + SMC only.
    let mut cfg = HybridConfig::with_weights(weights::<T, 5, 4>(), InputSpec::extended());
    cfg.adaptation.enabled = false;
    let oc = ObservedController::new(ObserverConfig::tuned(), Hybrid::new(cfg).unwrap()).unwrap();
    run(cr, &group, "tuned_5x4_no_adaptation", oc);

    // Components: the tuned observer alone, the 5x4 network forward and forward + gradient.
    let (qs, _) = trajectory::<T>();
    let mut obs = Observer::new(ObserverConfig::<T>::tuned()).unwrap();
    obs.reset(&qs[0], &Vector4::zeros()).unwrap();
    let mut k = 0usize;
    let mut g = cr.benchmark_group(format!("components_{ty}"));
    g.bench_function("observer_tuned", |b| {
        b.iter(|| {
            k = (k + 1) % N;
            black_box(obs.update(black_box(&qs[k]), c(1.0), c(1e-3)).qd_hat[3])
        })
    });
    let mut net = Srwnn::new(weights::<T, 5, 4>(), SrwnnConfig::default()).unwrap();
    let x = [c::<T>(0.3), c(-0.2), c(0.5), c(0.1), c(-0.7)];
    g.bench_function("srwnn_5x4_forward", |b| {
        b.iter(|| black_box(net.forward(black_box(&x))))
    });
    let mut grad = Weights::zeros();
    for mode in [GradientMode::Exact, GradientMode::Truncated] {
        g.bench_function(format!("srwnn_5x4_gradient_{mode:?}"), |b| {
            b.iter(|| black_box(net.forward_gradient(black_box(&x), mode, &mut grad)))
        });
    }
    g.finish();

    // The observer's model term: null-space form vs the KKT LU of the model.
    let mech = SliderCrank::<T>::paper();
    let (q, qd) = mech.state_from_reduced(c(0.7), c(-2.5));
    let qd = qd + Vector4::new(c(0.01), c(-0.02), c(0.01), c(0.003));
    let tau = Vector4::new(T::zero(), T::zero(), T::zero(), c(5.0));
    let mut g = cr.benchmark_group(format!("observer_model_term_{ty}"));
    g.bench_function("null_space", |b| {
        b.iter(|| constrained_acceleration(&mech, black_box(&q), black_box(&qd), c(5.0)))
    });
    g.bench_function("kkt_lu", |b| {
        b.iter(|| mech.forward_dynamics_kkt(black_box(&q), black_box(&qd), black_box(&tau)))
    });
    g.finish();
}

fn benches(cr: &mut Criterion) {
    bench_type::<f64>(cr, "f64");
    bench_type::<f32>(cr, "f32");
}

criterion_group!(hybrid, benches);
criterion_main!(hybrid);
