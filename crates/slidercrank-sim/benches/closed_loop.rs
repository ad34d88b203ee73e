//! Benchmark of the closed loop: the paper's scenario, 10 s at 1 kHz, tuned hybrid SRWNN + SMC
//! with the tuned observer on the nominal plant (controller, observer and Dormand–Prince plant
//! between samples, the whole record preallocated). Also the paper-form computed torque and the
//! full computed torque for comparison. Target: the hybrid run under 20 ms.
//!
//! Run with `cargo bench -p slidercrank-sim --bench closed_loop`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use slidercrank_control::model::Params;
use slidercrank_sim::closed_loop::presets::{
    run_scenario, ControllerKind, ControllerSpec, Preset, Scenario,
};
use slidercrank_sim::closed_loop::ClosedLoopConfig;

fn scenario(kind: ControllerKind) -> Scenario {
    Scenario {
        label: kind.name().to_owned(),
        controller: ControllerSpec::new(kind, Preset::Tuned),
        nominal: Params::paper(),
        run: ClosedLoopConfig::paper(),
    }
}

fn closed_loop(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed_loop_10s_1kHz");
    g.sample_size(20);
    for kind in [
        ControllerKind::Hybrid,
        ControllerKind::ComputedTorque,
        ControllerKind::ComputedTorqueFull,
    ] {
        let s = scenario(kind);
        // The run must complete, or the timing means nothing.
        let run = run_scenario(&s).expect("scenario");
        assert!(run.status.is_completed(), "{}: {}", kind.name(), run.status);
        g.bench_function(kind.name(), |b| {
            b.iter(|| run_scenario(black_box(&s)).map(|r| r.len()))
        });
    }
    g.finish();
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);
