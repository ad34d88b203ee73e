//! Offline training of the tuned hybrid controller's SRWNN (the documented generator of
//! `crates/slidercrank-control/src/hybrid/tuned_weights.rs`).
//!
//! ```text
//! cargo run --release -p slidercrank-sim --example train_hybrid -- [epochs] [--write]
//! ```
//!
//! Teacher data: the plant under the crank-space inverse dynamics + PD teacher of
//! `slidercrank_sim::train` along the paper's reference (nominal model, true inertia drawn in
//! 0.8–1.4 times nominal, small initial offsets, fixed seed). Inputs: the hybrid's
//! `InputSpec::extended()` (e4 in mm, de4 in cm/s, the normalized reference position,
//! velocity and acceleration), computed with the same function the controller uses; target:
//! the teacher's force divided by the output scale. Adam, exact gradients, fixed seeds. With
//! `--write` the weights are written as Rust constants.

use std::fmt::Write as _;

use nalgebra::Vector4;
use slidercrank_control::control::Measurement;
use slidercrank_control::hybrid::InputSpec;
use slidercrank_control::hybrid::{TUNED_NI, TUNED_NW, TUNED_OUTPUT_SCALE};
use slidercrank_control::reference::ReferenceSample;
use slidercrank_control::srwnn::{
    GradientMode, InitRanges, LearningRates, Srwnn, SrwnnConfig, Weights,
};
use slidercrank_sim::train::{
    evaluate, generate_teacher_runs, train, OptimizerKind, Sequence, TeacherDataConfig, TeacherRun,
    TrainConfig,
};

/// The network inputs of one teacher sample, through the controller's own input map.
fn inputs(spec: &InputSpec<f64, TUNED_NI>, s: &slidercrank_sim::train::TeacherSample) -> [f64; 5] {
    let m = Measurement {
        q: Vector4::new(s.theta, 0.0, 0.0, s.a),
        qd: Vector4::new(s.omega, 0.0, 0.0, s.da),
    };
    let r = ReferenceSample {
        t: s.t,
        a: s.a_d,
        da: s.da_d,
        dda: s.dda_d,
        ..Default::default()
    };
    spec.evaluate(&m, &r, s.e4, s.de4, 0.0)
}

fn sequences(runs: &[TeacherRun], spec: &InputSpec<f64, TUNED_NI>) -> Vec<Sequence<TUNED_NI>> {
    runs.iter()
        .map(|r| Sequence {
            x: r.samples.iter().map(|s| inputs(spec, s)).collect(),
            y: r.samples
                .iter()
                .map(|s| s.force / TUNED_OUTPUT_SCALE)
                .collect(),
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let epochs: usize = args.iter().find_map(|a| a.parse().ok()).unwrap_or(60);
    let write = args.iter().any(|a| a == "--write");
    let lr: f64 = std::env::var("LR")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3e-3);
    let spec = InputSpec::<f64, TUNED_NI>::extended();

    let data_cfg = TeacherDataConfig {
        runs: 6,
        t_final: 5.0,
        inertia_scale: (0.8, 1.4),
        theta0_offset: 0.0,
        omega0_offset: 0.0,
        seed: 4,
        ..TeacherDataConfig::default()
    };
    let t0 = std::time::Instant::now();
    let runs = generate_teacher_runs(&data_cfg).expect("teacher data");
    let data = sequences(&runs, &spec);
    let val_cfg = TeacherDataConfig {
        runs: 2,
        seed: 99,
        ..data_cfg
    };
    let val = sequences(
        &generate_teacher_runs(&val_cfg).expect("validation data"),
        &spec,
    );
    let t_data = t0.elapsed().as_secs_f64();

    let ranges = InitRanges {
        a: (-0.2, 0.2),
        m: (-1.0, 1.0),
        d: (1.0, 3.0),
        theta: (0.0, 0.0),
        w: (-0.5, 0.5),
    };
    let mut net =
        Srwnn::<f64, TUNED_NI, TUNED_NW>::new(Weights::random(7, &ranges), SrwnnConfig::default())
            .expect("network");
    let rms_y = {
        let (s, n) = data
            .iter()
            .flat_map(|q| q.y.iter())
            .fold((0.0, 0usize), |(s, n), y| (s + y * y, n + 1));
        (s / n as f64).sqrt()
    };
    let cfg = TrainConfig {
        epochs,
        lr: LearningRates {
            a: lr,
            m: lr,
            d: lr,
            theta: 0.0,
            w: lr,
        },
        optimizer: OptimizerKind::Adam {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        },
        mode: GradientMode::Truncated,
        seed: 1,
        ..TrainConfig::default()
    };
    let t1 = std::time::Instant::now();
    let report = train(&mut net, &data, &cfg, |e, l| {
        if e % 10 == 0 {
            eprintln!(
                "epoch {e:4}: rms fit error {:.3} N",
                (2.0 * l).sqrt() * TUNED_OUTPUT_SCALE
            );
        }
        true
    })
    .expect("training");
    let t_train = t1.elapsed().as_secs_f64();
    let val_loss = evaluate(&net, &val).expect("validation");
    println!(
        "data {:.2} s ({} samples), training {:.2} s ({} epochs, {} samples)",
        t_data,
        data.iter().map(|s| s.len()).sum::<usize>(),
        t_train,
        epochs,
        report.samples
    );
    println!(
        "rms teacher force {:.3} N; rms fit error: train {:.3} N, validation {:.3} N",
        rms_y * TUNED_OUTPUT_SCALE,
        (2.0 * report.loss.last().copied().unwrap_or(f64::NAN)).sqrt() * TUNED_OUTPUT_SCALE,
        (2.0 * val_loss).sqrt() * TUNED_OUTPUT_SCALE
    );
    if write {
        let w = net.weights();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "//! Offline-trained SRWNN weights of the tuned hybrid preset (generated, do not edit):\n\
             //! `cargo run --release -p slidercrank-sim --example train_hybrid -- {epochs} --write`.\n\
             //! Inputs `InputSpec::extended()`, output scale {TUNED_OUTPUT_SCALE} N; validation \
             RMS fit error {:.3} N.\n",
            (2.0 * val_loss).sqrt() * TUNED_OUTPUT_SCALE
        );
        let _ = writeln!(s, "use crate::srwnn::Weights;\n");
        let _ = writeln!(s, "/// The weights.");
        let _ = writeln!(
            s,
            "pub const TUNED_WEIGHTS: Weights<f64, {TUNED_NI}, {TUNED_NW}> = Weights {{"
        );
        let row = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(s, "    a: [{}],", row(&w.a));
        for (name, g) in [("m", &w.m), ("d", &w.d), ("theta", &w.theta)] {
            let _ = writeln!(s, "    {name}: [");
            for r in g.iter() {
                let _ = writeln!(s, "        [{}],", row(r));
            }
            let _ = writeln!(s, "    ],");
        }
        let _ = writeln!(s, "    w: [{}],", row(&w.w));
        let _ = writeln!(s, "}};");
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../slidercrank-control/src/hybrid/tuned_weights.rs"
        );
        std::fs::write(path, s).expect("write weights");
        println!("wrote {path}");
    }
}
