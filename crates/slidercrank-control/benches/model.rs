//! Criterion benchmarks of the mechanism model in f64 and f32: mass matrix, constrained (KKT)
//! forward dynamics in four coordinates, and the reduced right-hand side the plant integrates.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;
use slidercrank_control::model::SliderCrank;
use slidercrank_control::{c, Real};

fn bench_model<T: Real>(cr: &mut Criterion, name: &str) {
    let mech = SliderCrank::<T>::paper();
    let th: T = c(0.7);
    let om: T = c(-2.5);
    let (q, qd) = mech.state_from_reduced(th, om);
    let tau = Vector4::new(T::zero(), T::zero(), T::zero(), c(5.0));
    let mut g = cr.benchmark_group(format!("model_{name}"));
    g.bench_function("mass_matrix", |b| {
        b.iter(|| mech.mass_matrix(black_box(&q)))
    });
    g.bench_function("coriolis", |b| {
        b.iter(|| mech.coriolis(black_box(&q), black_box(&qd)))
    });
    g.bench_function("forward_dynamics_kkt", |b| {
        b.iter(|| mech.forward_dynamics_kkt(black_box(&q), black_box(&qd), black_box(&tau)))
    });
    g.bench_function("reduced_rhs", |b| {
        b.iter(|| {
            mech.reduced_acceleration(black_box(th), black_box(om), black_box(c(5.0)), T::zero())
        })
    });
    // The plant's stage: the polynomial form from (sin, cos, sec) and one division.
    let (s, co) = th.sin_cos();
    let sec = mech.rod_secant(s);
    g.bench_function("reduced_rhs_sin_cos_sec", |b| {
        b.iter(|| {
            let r = mech.reduced_sin_cos_sec(black_box(s), black_box(co), black_box(sec));
            let f: T = c(5.0);
            (f * r.da - c::<T>(0.5) * r.dj * om * om - r.dv) / r.j
        })
    });
    g.bench_function("kinematics", |b| b.iter(|| mech.kinematics(black_box(th))));
    g.finish();
}

fn benches(cr: &mut Criterion) {
    bench_model::<f64>(cr, "f64");
    bench_model::<f32>(cr, "f32");
}

criterion_group!(model, benches);
criterion_main!(model);
