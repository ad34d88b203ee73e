//! Criterion benchmarks of the SRWNN: forward step, forward + gradient (truncated and exact)
//! and one full training step (forward, gradient, per-group update), for (N_i, N_w) = (2, 2)
//! and (5, 8), in f32 and f64. Inputs cycle through a precomputed table so the memory sees
//! realistic values (no data-dependent cost anyway).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use slidercrank_control::srwnn::{GradientMode, LearningRates, Srwnn, Weights};
use slidercrank_control::{c, Real};

fn table<T: Real, const NI: usize>() -> Vec<[T; NI]> {
    (0..1024)
        .map(|i| core::array::from_fn(|k| c::<T>((0.01 * i as f64 * (1.0 + 0.3 * k as f64)).sin())))
        .collect()
}

fn bench_size<T: Real, const NI: usize, const NW: usize>(cr: &mut Criterion, ty: &str) {
    let xs = table::<T, NI>();
    let net0 = Srwnn::<T, NI, NW>::random(1);
    let lr = LearningRates::uniform(c::<T>(1e-3));
    let mut g = cr.benchmark_group(format!("srwnn_{ty}_{NI}x{NW}"));
    let mut i = 0usize;
    let mut net = net0;
    g.bench_function("forward", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(net.forward(black_box(&xs[i])).ok())
        })
    });
    for (name, mode) in [
        ("gradient_truncated", GradientMode::Truncated),
        ("gradient_exact", GradientMode::Exact),
    ] {
        let mut net = net0;
        let mut grad = Weights::zeros();
        g.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) & 1023;
                let y = net
                    .forward_gradient(black_box(&xs[i]), mode, &mut grad)
                    .ok();
                black_box((y, &grad));
            })
        });
    }
    for (name, mode) in [
        ("train_step_truncated", GradientMode::Truncated),
        ("train_step_exact", GradientMode::Exact),
    ] {
        let mut net = net0;
        g.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) & 1023;
                // Target 0: the weights shrink slowly; reset now and then so they stay typical.
                if i == 0 {
                    net = net0;
                }
                black_box(net.train_step(black_box(&xs[i]), T::zero(), &lr, mode).ok())
            })
        });
    }
    g.finish();
}

fn benches(cr: &mut Criterion) {
    bench_size::<f64, 2, 2>(cr, "f64");
    bench_size::<f32, 2, 2>(cr, "f32");
    bench_size::<f64, 5, 8>(cr, "f64");
    bench_size::<f32, 5, 8>(cr, "f32");
}

criterion_group!(srwnn, benches);
criterion_main!(srwnn);
