//! One closed loop: the simulator drives the control crate's composition of observer and
//! controller (`ObservedController`, what the firmware and the C ABI run), so a scenario run
//! through the simulator and the same measurements fed to that composition by hand, as a
//! firmware's sample loop would, give the same forces bit for bit, in f64 and in f32, and
//! through sensor faults (NaN, absurd and zero readings) that drive the fault paths.

use nalgebra::Vector4;
use slidercrank_control::control::Controller;
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::reference::Reference;
use slidercrank_control::smc::{Smc, SmcConfig};
use slidercrank_control::Real;
use slidercrank_sim::closed_loop::presets::{
    run_scenario, ControllerKind, ControllerSpec, Preset, Scenario,
};
use slidercrank_sim::closed_loop::{
    run_closed_loop, Channel, ClosedLoopConfig, ClosedLoopRun, FaultKind, LoopController,
    NetworkOf, SensorFault,
};

/// The paper's scenario, 3 s, with a NaN dropout, one absurd reading and a zero burst.
fn faulty_run() -> ClosedLoopConfig {
    let mut cfg = ClosedLoopConfig::paper();
    cfg.t_final = 3.0;
    cfg.reference_params = Some(Params::paper());
    cfg.force_limit = Some(40.0);
    cfg.noise_std = [0.0, 0.0, 0.0, 1e-5];
    cfg.seed = 3;
    cfg.sensor_faults = vec![
        SensorFault {
            kind: FaultKind::DropoutNan,
            channel: Channel::Slider,
            start: 0.8,
            duration: 0.02,
        },
        SensorFault {
            kind: FaultKind::Stuck(1e30),
            channel: Channel::Slider,
            start: 1.4,
            duration: 0.001,
        },
        SensorFault {
            kind: FaultKind::Zero,
            channel: Channel::Both,
            start: 2.0,
            duration: 0.05,
        },
    ];
    cfg
}

/// Feeds the record's measurements and the run's reference to `oc` sample by sample (what a
/// firmware loop does) and checks each force against the record, bit for bit.
fn replay<T: Real, C: Controller<T>>(
    mut oc: ObservedController<T, C>,
    cfg: &ClosedLoopConfig,
    run: &ClosedLoopRun,
) -> usize {
    let down = |x: f64| nalgebra::convert::<f64, T>(x);
    let up = |x: T| nalgebra::try_convert::<T, f64>(x).unwrap();
    let nominal = SliderCrank::new(Params::paper()).unwrap();
    let q0 = Vector4::from(run.samples[0].q_meas).map(down);
    oc.reset(&q0, &Vector4::zeros()).unwrap();
    let mut faulted = 0;
    for (k, s) in run.samples.iter().enumerate() {
        let r = cfg.reference.sample(&nominal, s.t);
        let r = slidercrank_control::reference::ReferenceSample {
            t: down(r.t),
            a: down(r.a),
            da: down(r.da),
            dda: down(r.dda),
            theta1: down(r.theta1),
            omega1: down(r.omega1),
            alpha1: down(r.alpha1),
        };
        let (_, out) = oc.update(&Vector4::from(s.q_meas).map(down), &r, down(cfg.dt));
        assert_eq!(
            up(out.force).to_bits(),
            s.force.to_bits(),
            "sample {k} (t = {} s): composition {} N, simulator {} N",
            s.t,
            up(out.force),
            s.force
        );
        faulted += usize::from(s.fault != 0);
    }
    faulted
}

fn through_simulator<T: Real, C: Controller<T> + NetworkOf + Send + Clone>(
    oc: &ObservedController<T, C>,
    cfg: &ClosedLoopConfig,
) -> ClosedLoopRun {
    let mut sim = oc.clone();
    let run = run_closed_loop(&mut sim as &mut dyn LoopController, cfg).unwrap();
    assert!(run.status.is_completed(), "{}", run.status);
    assert_eq!(run.len(), 3000);
    run
}

#[test]
fn tuned_hybrid_f32_simulator_equals_firmware_composition() {
    let cfg = faulty_run();
    let oc = ObservedController::new(
        ObserverConfig::<f32>::tuned(),
        Hybrid::new(HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned()).unwrap(),
    )
    .unwrap();
    let run = through_simulator(&oc, &cfg);
    let faulted = replay(oc, &cfg, &run);
    // The NaN dropout (20 samples) is a fault of every sample it spans.
    assert!(faulted >= 20, "{faulted} faulted samples");
}

#[test]
fn tuned_smc_f64_simulator_equals_firmware_composition() {
    let cfg = faulty_run();
    let oc = ObservedController::new(
        ObserverConfig::<f64>::tuned(),
        Smc::new(SmcConfig::<f64>::tuned()).unwrap(),
    )
    .unwrap();
    let run = through_simulator(&oc, &cfg);
    assert!(replay(oc, &cfg, &run) >= 20);
}

/// The preset path (what Python's `simulate` runs) builds that same composition.
#[test]
fn tuned_hybrid_preset_f64_equals_firmware_composition() {
    let cfg = faulty_run();
    let s = Scenario {
        label: String::new(),
        controller: ControllerSpec::new(ControllerKind::Hybrid, Preset::Tuned),
        nominal: Params::paper(),
        run: cfg.clone(),
    };
    let run = run_scenario(&s).unwrap();
    assert!(run.status.is_completed(), "{}", run.status);
    let oc = ObservedController::new(
        ObserverConfig::<f64>::tuned(),
        Hybrid::new(HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned()).unwrap(),
    )
    .unwrap();
    assert!(replay(oc, &cfg, &run) >= 20);
}
