//! Benchmarks of the open-loop plant: 10 s at 1 kHz zero-order hold. (The model's own
//! benchmarks, f64 and f32, are in `crates/slidercrank-control/benches/model.rs`.)
//!
//! Run with `cargo bench -p slidercrank-sim --bench plant`.
//!
//! Besides criterion's wall-clock time, the plant runs are also measured in on-CPU time of the
//! benchmark thread (the `*_cpu` entries, read from `/proc/thread-self/schedstat`, Linux only;
//! wall-clock elsewhere), which stays meaningful on a shared, loaded machine.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_sim::integrate::{rk4_step, DormandPrince, DormandPrinceConfig};
use slidercrank_sim::plant::{
    default_initial_state, open_loop, run_open_loop_into, OpenLoopRun, Plant, PlantConfig,
};

/// On-CPU time of the current thread in nanoseconds, if the kernel reports it.
fn on_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Runs `f` `iters` times and returns the thread's on-CPU time (wall-clock as a fallback).
fn cpu_time<R>(iters: u64, mut f: impl FnMut() -> R) -> Duration {
    let (c0, w0) = (on_cpu_ns(), Instant::now());
    for _ in 0..iters {
        black_box(f());
    }
    match (c0, on_cpu_ns()) {
        (Some(a), Some(b)) if b > a => Duration::from_nanos(b - a),
        _ => w0.elapsed(),
    }
}

fn plant_benches(c: &mut Criterion) {
    let mech = SliderCrank::<f64>::new(Params::paper()).unwrap();
    let dt = 1e-3;
    let n = 10_000;
    // A smooth force profile of the size the controllers produce (~20 N peak).
    let force: Vec<f64> = (0..n)
        .map(|k| 15.0 * (2.5133 * k as f64 * dt).sin() + 3.0)
        .collect();
    let mut g = c.benchmark_group("plant_10s_1kHz");
    g.sample_size(30);
    for (name, rtol, atol) in [("rtol1e-9", 1e-9, 1e-12), ("rtol1e-6", 1e-6, 1e-9)] {
        let cfg = PlantConfig::with_tolerances(rtol, atol);
        // Full open-loop run with its output arrays (as `open_loop` returns them).
        g.bench_function(format!("open_loop_{name}"), |b| {
            b.iter(|| open_loop(mech, cfg, black_box(&force), dt, None, None).unwrap())
        });
        g.bench_function(format!("open_loop_{name}_cpu"), |b| {
            b.iter_custom(|iters| {
                cpu_time(iters, || {
                    open_loop(mech, cfg, black_box(&force), dt, None, None).unwrap()
                })
            })
        });
        // The same run into the arrays of the previous one (no allocation, no page faults).
        let mut out = OpenLoopRun::default();
        let (th0, om0) = default_initial_state(&mech);
        g.bench_function(format!("open_loop_{name}_reused_arrays"), |b| {
            b.iter(|| {
                let mut p = Plant::new(mech, cfg).unwrap();
                p.set_state(th0, om0).unwrap();
                run_open_loop_into(&mut p, black_box(&force), dt, &mut out).unwrap();
                out.len()
            })
        });
        // Stepping only (what a closed-loop runner pays for the plant).
        g.bench_function(format!("steps_only_{name}"), |b| {
            b.iter(|| {
                let mut p = Plant::new(mech, cfg).unwrap();
                for &f in &force {
                    p.step(black_box(f), dt).unwrap();
                }
                p.theta()
            })
        });
    }
    let cfg = PlantConfig::default();
    g.bench_function("steps_only_rtol1e-9_cpu", |b| {
        b.iter_custom(|iters| {
            cpu_time(iters, || {
                let mut p = Plant::new(mech, cfg).unwrap();
                for &f in &force {
                    p.step(black_box(f), dt).unwrap();
                }
                p.theta()
            })
        })
    });
    // Fixed-step RK4 at the sample rate, for comparison (4 evaluations per sample).
    g.bench_function("rk4_fixed_1ms", |b| {
        let (th0, om0) = default_initial_state(&mech);
        b.iter(|| {
            let mut y = [th0, om0];
            for (k, &f) in force.iter().enumerate() {
                let mut sys = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
                    dy[0] = y[1];
                    dy[1] = mech.reduced_acceleration(y[0], y[1], f, 0.0);
                };
                rk4_step(&mut sys, k as f64 * dt, &mut y, dt);
            }
            y
        })
    });
    // The bare integrator on the 2-state reduced equation (no work states, fresh derivative
    // per sample), to separate the plant's bookkeeping from the integrator.
    g.bench_function("dopri_bare_2state_rtol1e-9", |b| {
        let (th0, om0) = default_initial_state(&mech);
        b.iter(|| {
            let mut dp =
                DormandPrince::new(DormandPrinceConfig::with_tolerances(1e-9, 1e-12)).unwrap();
            let mut y = [th0, om0];
            for (k, &f) in force.iter().enumerate() {
                let mut sys = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
                    dy[0] = y[1];
                    dy[1] = mech.reduced_acceleration(y[0], y[1], f, 0.0);
                };
                let t0 = k as f64 * dt;
                dp.integrate(&mut sys, t0, t0 + dt, &mut y).unwrap();
            }
            y
        })
    });
    g.finish();
}

criterion_group!(benches, plant_benches);
criterion_main!(benches);
