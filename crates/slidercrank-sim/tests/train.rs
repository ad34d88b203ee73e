//! Training loops and teacher data: teacher-student recovery, determinism, training on plant
//! data, error handling.

use slidercrank_control::srwnn::{GradientMode, LearningRates, Srwnn, SrwnnConfig};
use slidercrank_sim::train::{
    evaluate, extended_inputs, generate_teacher_runs, paper_inputs, predict, to_sequences, train,
    OptimizerKind, Scaling, Sequence, TeacherDataConfig, TrainConfig, TrainError,
};

fn signal(n: usize, seed: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.02;
            [
                (1.1 * t + seed).sin() + 0.3 * (3.7 * t).cos(),
                (0.7 * t + 2.0 * seed).cos(),
            ]
        })
        .collect()
}

fn teacher_data(teacher: &Srwnn<f64, 2, 3>, seqs: usize, len: usize) -> Vec<Sequence<2>> {
    (0..seqs)
        .map(|s| {
            let x = signal(len, s as f64);
            let y = predict(teacher, &x).unwrap();
            Sequence::new(x, y).unwrap()
        })
        .collect()
}

fn perturbed(net: &Srwnn<f64, 2, 3>, amount: f64) -> Srwnn<f64, 2, 3> {
    let mut w = *net.weights();
    for (i, v) in w.iter_mut().enumerate() {
        *v += amount * if (i * 7) % 3 == 0 { 1.0 } else { -1.0 };
    }
    Srwnn::new(w, SrwnnConfig::default()).unwrap()
}

#[test]
fn teacher_student_recovery() {
    let teacher = Srwnn::<f64, 2, 3>::random(5);
    let data = teacher_data(&teacher, 6, 300);
    let student0 = perturbed(&teacher, 0.15);
    let l0 = evaluate(&student0, &data).unwrap();
    for mode in [GradientMode::Exact, GradientMode::Truncated] {
        let mut s = student0;
        let cfg = TrainConfig {
            epochs: 150,
            lr: LearningRates::uniform(0.05),
            mode,
            ..TrainConfig::default()
        };
        let rep = train(&mut s, &data, &cfg, |_, _| true).unwrap();
        let l1 = evaluate(&s, &data).unwrap();
        println!(
            "{mode:?}: loss {l0:.3e} -> {l1:.3e} (online {:.3e})",
            rep.loss.last().unwrap()
        );
        // Stated bound: below 1e-5 absolute and 1e-3 of the start.
        assert!(l1 < 1e-5 && l1 < 1e-3 * l0, "{mode:?}: {l0:e} -> {l1:e}");
        assert_eq!(rep.loss.len(), 150);
        assert_eq!(rep.samples, 150 * 6 * 300);
    }
}

#[test]
fn same_seed_same_result_other_seed_other_order() {
    let teacher = Srwnn::<f64, 2, 3>::random(6);
    let data = teacher_data(&teacher, 5, 100);
    let run = |seed: u64, opt: OptimizerKind| {
        let mut s = perturbed(&teacher, 0.2);
        let cfg = TrainConfig {
            epochs: 10,
            seed,
            optimizer: opt,
            lr: LearningRates::uniform(0.01),
            ..TrainConfig::default()
        };
        let rep = train(&mut s, &data, &cfg, |_, _| true).unwrap();
        (rep.loss, *s.weights())
    };
    for opt in [
        OptimizerKind::Sgd,
        OptimizerKind::Momentum { beta: 0.9 },
        OptimizerKind::Adam {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        },
    ] {
        let a = run(1, opt);
        let b = run(1, opt);
        assert_eq!(a, b, "{opt:?}: same seed must give bit-identical results");
        let c = run(2, opt);
        assert_ne!(a.1, c.1, "{opt:?}: another seed shuffles differently");
    }
}

#[test]
fn callback_can_stop_and_sees_every_epoch() {
    let teacher = Srwnn::<f64, 2, 3>::random(7);
    let data = teacher_data(&teacher, 2, 50);
    let mut s = perturbed(&teacher, 0.1);
    let mut seen = Vec::new();
    let cfg = TrainConfig {
        epochs: 10,
        ..TrainConfig::default()
    };
    let rep = train(&mut s, &data, &cfg, |e, l| {
        seen.push((e, l));
        e < 3
    })
    .unwrap();
    assert!(rep.stopped_early);
    assert_eq!(rep.loss.len(), 4);
    assert_eq!(
        seen.iter().map(|p| p.0).collect::<Vec<_>>(),
        vec![0, 1, 2, 3]
    );
    assert_eq!(seen.iter().map(|p| p.1).collect::<Vec<_>>(), rep.loss);
}

#[test]
fn bad_data_and_config_are_errors() {
    let mut s = Srwnn::<f64, 2, 3>::random(8);
    let cfg = TrainConfig::default();
    assert_eq!(
        train(&mut s, &[], &cfg, |_, _| true).unwrap_err(),
        TrainError::Empty
    );
    assert!(matches!(
        Sequence::new(vec![[0.0, 0.0]; 3], vec![0.0; 2]),
        Err(TrainError::LengthMismatch { .. })
    ));
    assert_eq!(
        Sequence::new(vec![[0.0, f64::NAN]; 3], vec![0.0; 3]).unwrap_err(),
        TrainError::NonFiniteData {
            sequence: 0,
            sample: 0
        }
    );
    let bad = vec![Sequence {
        x: vec![[0.0, 0.0]; 3],
        y: vec![0.0, f64::INFINITY, 0.0],
    }];
    let before = s;
    assert_eq!(
        train(&mut s, &bad, &cfg, |_, _| true).unwrap_err(),
        TrainError::NonFiniteData {
            sequence: 0,
            sample: 1
        }
    );
    assert_eq!(s, before);
    let good = vec![Sequence::new(vec![[0.1, 0.2]; 3], vec![0.0; 3]).unwrap()];
    let cfg_bad = TrainConfig {
        lr: LearningRates {
            m: f64::NAN,
            ..LearningRates::uniform(0.1)
        },
        ..cfg
    };
    assert_eq!(
        train(&mut s, &good, &cfg_bad, |_, _| true).unwrap_err(),
        TrainError::InvalidConfig("lr")
    );
    let cfg_bad = TrainConfig {
        optimizer: OptimizerKind::Momentum { beta: 1.0 },
        ..cfg
    };
    assert!(train(&mut s, &good, &cfg_bad, |_, _| true).is_err());
    // A huge epoch count is fine (no up-front allocation): stop it after one epoch.
    let cfg_long = TrainConfig {
        epochs: usize::MAX,
        ..cfg
    };
    let rep = train(&mut s, &good, &cfg_long, |_, _| false).unwrap();
    assert_eq!(rep.loss.len(), 1);
    // Data generation refuses absurd sizes and bad settings instead of allocating.
    for bad in [
        TeacherDataConfig {
            t_final: 1e9,
            ..TeacherDataConfig::default()
        },
        TeacherDataConfig {
            dt: 0.0,
            ..TeacherDataConfig::default()
        },
        TeacherDataConfig {
            runs: 0,
            ..TeacherDataConfig::default()
        },
        TeacherDataConfig {
            inertia_scale: (1.2, 0.8),
            ..TeacherDataConfig::default()
        },
    ] {
        assert!(matches!(
            generate_teacher_runs(&bad),
            Err(TrainError::InvalidConfig(_))
        ));
    }
}

fn plant_config() -> TeacherDataConfig {
    TeacherDataConfig {
        // 200 Hz keeps the debug-build test short; the teacher still tracks at this rate.
        runs: 4,
        t_final: 2.5,
        dt: 5e-3,
        ..TeacherDataConfig::default()
    }
}

#[test]
fn teacher_tracks_the_reference_on_the_nominal_plant() {
    let cfg = TeacherDataConfig {
        runs: 1,
        t_final: 5.0,
        inertia_scale: (1.0, 1.0),
        theta0_offset: 0.0,
        omega0_offset: 0.0,
        ..TeacherDataConfig::default()
    };
    let runs = generate_teacher_runs(&cfg).unwrap();
    let r = &runs[0];
    assert_eq!(r.samples.len(), 5000);
    let max_e4 = r.samples.iter().map(|s| s.e4.abs()).fold(0.0, f64::max);
    let max_f = r.samples.iter().map(|s| s.force.abs()).fold(0.0, f64::max);
    println!(
        "nominal: rms e4 {:.3e} m, max e4 {max_e4:.3e} m, max |F| {max_f:.2} N",
        r.rms_e4()
    );
    assert!(
        max_e4 < 1e-4,
        "teacher should track a perfect model closely"
    );
    assert!(max_f < 40.0);
}

#[test]
fn training_on_plant_data_lowers_the_loss() {
    let runs = generate_teacher_runs(&plant_config()).unwrap();
    for r in &runs {
        assert!(
            r.rms_e4() < 0.02,
            "teacher run diverged: rms e4 {}",
            r.rms_e4()
        );
    }
    let cfg = TrainConfig {
        epochs: 60,
        lr: LearningRates::uniform(1e-4),
        optimizer: OptimizerKind::Adam {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        },
        ..TrainConfig::default()
    };
    // Extended inputs (errors + reference), (5, 8) network, data scaled to unit RMS (so the
    // loss is e^2/2 in units of the RMS teacher force squared).
    let raw = to_sequences(&runs, extended_inputs);
    let sc = Scaling::from_rms(&raw);
    let data = sc.apply(&raw);
    let mut net = Srwnn::<f64, 5, 8>::random(1);
    let l0 = evaluate(&net, &data).unwrap();
    train(&mut net, &data, &cfg, |_, _| true).unwrap();
    let l1 = evaluate(&net, &data).unwrap();
    println!(
        "extended (5,8): loss {l0:.4} -> {l1:.4} (factor {:.1}), rms force error {:.3} N, rms force {:.3} N",
        l0 / l1,
        (2.0 * l1).sqrt() * sc.output,
        sc.output,
    );
    // Stated bound: a factor of at least 5 (measured about 10).
    assert!(l1 < l0 / 5.0, "extended: {l0} -> {l1}");

    // The paper's inputs (e4, de4) only: the errors carry almost no information about the
    // force the teacher applies, so the network cannot do much better than a constant.
    let raw2 = to_sequences(&runs, paper_inputs);
    let sc2 = Scaling::from_rms(&raw2);
    let data2 = sc2.apply(&raw2);
    let mut net2 = Srwnn::<f64, 2, 2>::random(1);
    let m0 = evaluate(&net2, &data2).unwrap();
    train(&mut net2, &data2, &cfg, |_, _| true).unwrap();
    let m1 = evaluate(&net2, &data2).unwrap();
    println!(
        "paper inputs (2,2): loss {m0:.4} -> {m1:.4} (factor {:.1}), rms force error {:.3} N",
        m0 / m1,
        (2.0 * m1).sqrt() * sc2.output
    );
    assert!(m1 <= m0, "training must not make it worse");
    // Same target and scale, so the losses compare directly.
    assert_eq!(sc.output, sc2.output);
    assert!(
        l1 < 0.5 * m1,
        "extended inputs must beat the paper's: {l1} vs {m1}"
    );
}

/// Plant data and training on it are reproducible: the same seeds give the same data, the
/// same loss history and the same weights, bit for bit; another data seed gives other data.
#[test]
fn same_seed_same_result_on_plant_data() {
    let cfg = TeacherDataConfig {
        runs: 3,
        t_final: 1.0,
        ..plant_config()
    };
    let runs = generate_teacher_runs(&cfg).unwrap();
    assert_eq!(runs, generate_teacher_runs(&cfg).unwrap());
    let other = generate_teacher_runs(&TeacherDataConfig {
        seed: cfg.seed + 1,
        ..cfg.clone()
    })
    .unwrap();
    assert_ne!(runs, other, "the seed must change the runs");

    let tcfg = TrainConfig {
        epochs: 5,
        lr: LearningRates::uniform(1e-3),
        shuffle: true,
        seed: 11,
        ..TrainConfig::default()
    };
    let raw = to_sequences(&runs, extended_inputs);
    let data = Scaling::from_rms(&raw).apply(&raw);
    let fit = || {
        let mut net = Srwnn::<f64, 5, 4>::random(2);
        let report = train(&mut net, &data, &tcfg, |_, _| true).unwrap();
        (report.loss, *net.weights())
    };
    let (loss_a, w_a) = fit();
    let (loss_b, w_b) = fit();
    assert_eq!(loss_a, loss_b);
    assert_eq!(w_a, w_b);
    assert!(loss_a.iter().all(|l| l.is_finite()) && loss_a.len() == 5);
    assert!(loss_a[4] < loss_a[0], "{loss_a:?}");
}

/// The recorded measurement and the hybrid's inputs: without noise and observer they are the
/// true state through `InputSpec::evaluate`; noise and the observer change what is measured,
/// not the run (the teacher acts on the true state, the run conditions keep their seed).
#[test]
fn hybrid_inputs_are_the_controllers_view_of_the_run() {
    use nalgebra::Vector4;
    use slidercrank_control::control::Measurement;
    use slidercrank_control::hybrid::InputSpec;
    use slidercrank_control::observer::ObserverConfig;
    use slidercrank_sim::train::hybrid_inputs;

    let base = TeacherDataConfig {
        runs: 2,
        t_final: 2.0,
        ..TeacherDataConfig::default()
    };
    let spec = InputSpec::<f64, 5>::extended();
    let clean = generate_teacher_runs(&base).unwrap();
    for s in &clean[0].samples {
        assert_eq!(s.q_meas[3], s.a);
        assert_eq!(s.qd_hat[3], s.da);
        let m = Measurement {
            q: Vector4::new(s.theta, 0.0, 0.0, s.a),
            qd: Vector4::new(s.omega, 0.0, 0.0, s.da),
        };
        let want = spec.evaluate(&m, &s.reference, s.e4, s.de4, s.de4 + 20.0 * s.e4);
        assert_eq!(hybrid_inputs(&spec, 20.0, s), want);
    }
    let noisy_cfg = TeacherDataConfig {
        noise_std: [1e-4, 0.0, 0.0, 1e-5],
        observer: Some(ObserverConfig::tuned()),
        ..base.clone()
    };
    let noisy = generate_teacher_runs(&noisy_cfg).unwrap();
    for (a, b) in clean.iter().zip(&noisy) {
        assert_eq!(a.inertia_scale, b.inertia_scale);
        for (sa, sb) in a.samples.iter().zip(&b.samples) {
            // Same run: same true state and force; only the measurement differs.
            assert_eq!((sa.a, sa.theta, sa.force), (sb.a, sb.theta, sb.force));
        }
        let n = b.samples.len() as f64;
        let rms = |f: &dyn Fn(&slidercrank_sim::train::TeacherSample) -> f64| {
            (b.samples.iter().map(|s| f(s).powi(2)).sum::<f64>() / n).sqrt()
        };
        let pos = rms(&|s| s.q_meas[3] - s.a);
        let vel = rms(&|s| s.qd_hat[3] - s.da);
        let peak = b.samples.iter().map(|s| s.da.abs()).fold(0.0, f64::max);
        println!("slider noise rms {pos:.3e} m, observer velocity error rms {vel:.3e} m/s");
        assert!((pos / 1e-5 - 1.0).abs() < 0.1, "noise rms {pos}");
        // The observer's estimate, not the true velocity, and a useful one.
        assert!(vel > 0.0 && vel < 0.05 * peak, "velocity error {vel}");
    }
    let bad = TeacherDataConfig {
        noise_std: [0.0, 0.0, 0.0, -1.0],
        ..base
    };
    assert_eq!(
        generate_teacher_runs(&bad),
        Err(TrainError::InvalidConfig("noise_std"))
    );
}

/// One reference per run: each run follows its own reference (the recorded reference is that
/// reference's sample, the teacher tracks it), the run conditions (plant factor, offsets) do
/// not depend on the references, and a bad list is refused naming the reference.
#[test]
fn one_reference_per_run() {
    use slidercrank_control::reference::{PointToPoint, Reference, ReferenceError};
    use slidercrank_sim::closed_loop::ReferenceSpec;

    let mech = slidercrank_control::model::SliderCrank::<f64>::paper();
    let moves: Vec<ReferenceSpec> = [(0.1, 0.5), (0.45, 0.2), (0.3, 0.35)]
        .iter()
        .map(|&(a, b)| ReferenceSpec::PointToPoint(PointToPoint::new(a, b, 0.2, 1.0).unwrap()))
        .collect();
    let cfg = TeacherDataConfig {
        runs: 3,
        t_final: 1.5,
        dt: 2e-3,
        theta0_offset: 0.0,
        omega0_offset: 0.0,
        references: moves.clone(),
        ..TeacherDataConfig::default()
    };
    let runs = generate_teacher_runs(&cfg).unwrap();
    for (run, r) in runs.iter().zip(&moves) {
        for s in &run.samples {
            assert_eq!(s.reference, r.sample(&mech, s.t));
        }
        let last = run.samples.last().unwrap();
        // The move ends at 1.2 s: the slider is at the end point at rest by 1.5 s.
        let end = r.slider(10.0).0;
        assert!((last.a - end).abs() < 2e-3, "{} vs {end}", last.a);
        assert!(run.rms_e4() < 2e-3, "rms e4 {}", run.rms_e4());
    }
    // The same plants as with one reference for every run.
    let single = generate_teacher_runs(&TeacherDataConfig {
        references: vec![moves[0].clone()],
        ..cfg.clone()
    })
    .unwrap();
    for (a, b) in runs.iter().zip(&single) {
        assert_eq!(a.inertia_scale, b.inertia_scale);
    }
    assert_eq!(
        single[1].samples[10].reference,
        runs[0].samples[10].reference
    );
    // Two references for three runs.
    assert_eq!(
        generate_teacher_runs(&TeacherDataConfig {
            references: moves[..2].to_vec(),
            ..cfg.clone()
        }),
        Err(TrainError::InvalidConfig("references"))
    );
    // The second reference leaves the stroke [0, 0.6] m.
    let mut bad = moves.clone();
    bad[1] = ReferenceSpec::PointToPoint(PointToPoint::new(0.3, 0.7, 0.0, 1.0).unwrap());
    assert!(matches!(
        generate_teacher_runs(&TeacherDataConfig {
            references: bad,
            ..cfg
        }),
        Err(TrainError::Reference {
            index: 1,
            error: ReferenceError::LeavesStroke { .. }
        })
    ));
}
