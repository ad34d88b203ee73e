//! The burst matrix: every tuned controller behind the tuned observer, through a burst of
//! corrupt slider measurements (dropout, frozen sensor, zeros, spikes, NaN; 10, 50 and 200
//! samples) on the paper's scenario, recovers: `|e4|` is back under twice its pre-burst
//! maximum within 0.5 s after the last bad sample, and the record shows the fault interval.

use rayon::prelude::*;
use slidercrank_control::model::Params;
use slidercrank_sim::closed_loop::presets::{
    run_scenario, ControllerKind, ControllerSpec, Preset, Scenario,
};
use slidercrank_sim::closed_loop::{Channel, ClosedLoopConfig, FaultKind, SensorFault};
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

/// The burst starts here, s: the window before it spans a full period of the reference.
const START: f64 = 3.0;
/// What the run goes on for after the burst, s.
const AFTER: f64 = 1.0;
/// The recovery bound, s after the last bad sample.
const BOUND: f64 = 0.5;

struct Outcome {
    case: String,
    /// Time from the last bad sample until |e4| stays under twice the pre-burst maximum, s.
    recovery: f64,
    flagged: usize,
    faulted: usize,
    completed: bool,
}

fn burst(kind: ControllerKind, fault: FaultKind, samples: usize) -> Outcome {
    let dt = 1e-3;
    let duration = samples as f64 * dt;
    let mut run = ClosedLoopConfig::paper();
    run.t_final = START + duration + AFTER;
    // Starts half a sample early so that exactly `samples` sample times fall inside.
    run.sensor_faults = vec![SensorFault {
        kind: fault,
        channel: Channel::Slider,
        start: START - 0.5 * dt,
        duration,
    }];
    let s = Scenario {
        label: String::new(),
        controller: ControllerSpec::new(kind, Preset::Tuned),
        nominal: Params::paper(),
        run,
    };
    let rec = run_scenario(&s).expect("valid scenario");
    let case = format!("{} {} x{samples}", kind.name(), fault.name());
    let m = Metrics::of_run(&rec, &MetricsConfig::default());
    Outcome {
        case,
        recovery: m.recovery,
        flagged: m.sensor_faults,
        faulted: rec
            .samples
            .iter()
            .filter(|x| x.sensor_fault && x.fault != 0)
            .count(),
        completed: rec.status.is_completed(),
    }
}

#[test]
fn every_controller_recovers_from_every_burst() {
    let faults = [
        FaultKind::Dropout,
        FaultKind::Freeze,
        FaultKind::Zero,
        FaultKind::Spike(0.02),
        FaultKind::DropoutNan,
    ];
    let mut cases = Vec::new();
    for kind in ControllerKind::ALL {
        for f in faults {
            for n in [10, 50, 200] {
                cases.push((kind, f, n));
            }
        }
    }
    let out: Vec<Outcome> = cases.par_iter().map(|&(k, f, n)| burst(k, f, n)).collect();
    let mut failed = Vec::new();
    for (o, &(_, f, n)) in out.iter().zip(&cases) {
        println!(
            "{:<40} recovery {:>6.3} s, {} flagged, {} in fault",
            o.case, o.recovery, o.flagged, o.faulted
        );
        assert_eq!(o.flagged, n, "{}: the record shows the burst", o.case);
        // Values the gates see as implausible are flagged as faults on every sample; a
        // dropout (the last value held) or a freeze only once it has moved off the prediction.
        if matches!(
            f,
            FaultKind::Zero | FaultKind::DropoutNan | FaultKind::Spike(_)
        ) {
            assert_eq!(o.faulted, n, "{}: every bad sample in fault", o.case);
        }
        if !(o.completed && o.recovery <= BOUND) {
            failed.push(format!("{} ({:.3} s)", o.case, o.recovery));
        }
    }
    assert!(
        failed.is_empty(),
        "not recovered within {BOUND} s: {failed:?}"
    );
}

/// No false alarms: without sensor faults the gates reject nothing, on every tuned controller,
/// from the start (zero velocity estimate), with model mismatch, noise and encoders.
#[test]
fn the_gates_reject_no_good_measurement() {
    let mut cases = Vec::new();
    for kind in ControllerKind::ALL {
        for case in 0..5 {
            cases.push((kind, case));
        }
    }
    let bad: Vec<String> = cases
        .par_iter()
        .filter_map(|&(kind, case)| {
            let mut run = ClosedLoopConfig::paper();
            run.t_final = 4.0;
            match case {
                1 => run.plant_params = Params::paper().scaled_inertia(1.3),
                2 => run.noise_std = [0.0, 0.0, 0.0, 1e-5],
                3 => {
                    run.quant_rad = std::f64::consts::TAU / 4096.0;
                    run.quant_m = 1e-5;
                    run.noise_std = [0.0, 0.0, 0.0, 2e-5];
                }
                4 => {
                    run.plant_params = Params {
                        l2: Params::<f64>::paper().l2 * 1.05,
                        ..Params::paper()
                    }
                }
                _ => {}
            }
            let s = Scenario {
                label: String::new(),
                controller: ControllerSpec::new(kind, Preset::Tuned),
                nominal: Params::paper(),
                run,
            };
            let rec = run_scenario(&s).expect("valid scenario");
            let faults = rec.samples.iter().filter(|x| x.fault != 0).count();
            (faults > 0 || !rec.status.is_completed()).then(|| {
                format!(
                    "{} case {case}: {faults} faults, {}",
                    kind.name(),
                    rec.status
                )
            })
        })
        .collect();
    assert!(bad.is_empty(), "{bad:?}");
}
