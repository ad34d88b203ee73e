//! Disturbances of the true plant in the closed loop: the energy balance closes with every
//! term on, a logged disturbed closed loop replays through the open-loop plant to the same
//! motion, and bad disturbance tables are errors naming them.

use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::reference::PointToPoint;
use slidercrank_sim::closed_loop::presets::{
    run_scenario, ControllerKind, ControllerSpec, Preset, Scenario,
};
use slidercrank_sim::closed_loop::{ClosedLoopConfig, ClosedLoopError, Held, ReferenceSpec};
use slidercrank_sim::plant::{
    run_open_loop_disturbed_into, HeldInputs, OpenLoopRun, Plant, PlantConfig,
};

fn disturbed_config(t_final: f64) -> ClosedLoopConfig {
    let mut run = ClosedLoopConfig::paper();
    run.t_final = t_final;
    run.plant_config.friction_viscous = 0.02;
    run.plant_config.friction_coulomb = 0.05;
    let n = run.steps();
    run.load_torque = Held::PerSample(
        (0..n)
            .map(|k| 0.1 + 0.05 * (3.0 * k as f64 * run.dt).sin())
            .collect(),
    );
    run.disturbance_force = Held::PerSample(
        (0..n)
            .map(|k| if (k / 500) % 2 == 0 { 2.0 } else { -1.0 })
            .collect(),
    );
    run
}

fn scenario(run: ClosedLoopConfig) -> Scenario {
    Scenario {
        label: String::new(),
        controller: ControllerSpec::new(ControllerKind::Hybrid, Preset::Tuned),
        nominal: Params::paper(),
        run,
    }
}

/// E - E0 = work of F1 + work of everything else (viscous and Coulomb friction, the held
/// load torque and disturbance force), sample by sample, with all of them changing.
#[test]
fn energy_balance_closes_with_every_disturbance() {
    let cfg = PlantConfig {
        friction_viscous: 0.02,
        friction_coulomb: 0.05,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(SliderCrank::paper(), cfg).unwrap();
    let n = 5000;
    let force: Vec<f64> = (0..n).map(|k| 3.0 * (0.01 * k as f64).sin()).collect();
    let load: Vec<f64> = (0..n).map(|k| 0.2 * (0.003 * k as f64).cos()).collect();
    let dist: Vec<f64> = (0..n)
        .map(|k| if k % 700 < 350 { 1.5 } else { -0.5 })
        .collect();
    let mut out = OpenLoopRun::default();
    let held = HeldInputs {
        load_torque: Some(&load),
        disturbance_force: Some(&dist),
    };
    run_open_loop_disturbed_into(&mut plant, &force, &held, 1e-3, &mut out).unwrap();
    let s = &out.samples;
    let scale = s.iter().map(|x| x.energy.abs()).fold(1e-3, f64::max);
    for k in 0..s.len() {
        let bal = s[k].energy - s[0].energy - s[k].work - s[k].work_other;
        assert!(bal.abs() < 1e-8 * scale, "k = {k}: imbalance {bal:e}");
    }
    // The other terms did work (the test is not vacuous).
    assert!(s[n].work_other.abs() > 1e-3, "{}", s[n].work_other);
    // Coulomb friction alone dissipates: with nothing else, energy falls monotonically.
    let cfg = PlantConfig {
        friction_coulomb: 0.05,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(SliderCrank::paper(), cfg).unwrap();
    let mut prev = plant.energy();
    for _ in 0..2000 {
        plant.step(0.0, 1e-3).unwrap();
        assert!(plant.energy() <= prev + 1e-12);
        prev = plant.energy();
    }
    assert!(plant.work_other() < -1e-3);
}

/// The record of a disturbed closed loop (forces, load torques, disturbance forces) replayed
/// through the open-loop plant from the same initial state gives the same motion.
#[test]
fn disturbed_closed_loop_replays_open_loop() {
    let run_cfg = disturbed_config(3.0);
    let run = run_scenario(&scenario(run_cfg.clone())).unwrap();
    assert!(run.status.is_completed(), "{}", run.status);
    let force: Vec<f64> = run.signal(|s| s.force).collect();
    let load: Vec<f64> = run.signal(|s| s.load_torque).collect();
    let dist: Vec<f64> = run.signal(|s| s.disturbance_force).collect();
    assert_eq!(Held::PerSample(load.clone()), run_cfg.load_torque);
    assert_eq!(Held::PerSample(dist.clone()), run_cfg.disturbance_force);
    let mut plant = Plant::new(SliderCrank::paper(), run_cfg.plant_config).unwrap();
    let s0 = &run.samples[0];
    plant.set_state(s0.q[0], s0.qd[0]).unwrap();
    let mut out = OpenLoopRun::default();
    let held = HeldInputs {
        load_torque: Some(&load),
        disturbance_force: Some(&dist),
    };
    run_open_loop_disturbed_into(&mut plant, &force, &held, run.dt, &mut out).unwrap();
    for (k, s) in run.samples.iter().enumerate() {
        for i in 0..4 {
            assert!(
                (out.samples[k].q[i] - s.q[i]).abs() < 1e-12,
                "q[{i}] at k = {k}"
            );
            assert!(
                (out.samples[k].qd[i] - s.qd[i]).abs() < 1e-10,
                "qd[{i}] at k = {k}"
            );
        }
    }
    // The disturbances changed the motion: the undisturbed replay differs.
    let mut plant = Plant::new(SliderCrank::paper(), PlantConfig::default()).unwrap();
    plant.set_state(s0.q[0], s0.qd[0]).unwrap();
    let free = slidercrank_sim::plant::run_open_loop(&mut plant, &force, run.dt).unwrap();
    let last = run.len() - 1;
    assert!((free.samples[last].q[3] - run.samples[last].q[3]).abs() > 1e-3);
}

/// The tuned hybrid still tracks the point-to-point move with every disturbance on (bounds,
/// not a trajectory), and stays within its 40 N limit.
#[test]
fn tuned_hybrid_tracks_under_disturbances() {
    let mut cfg = disturbed_config(4.0);
    cfg.reference = ReferenceSpec::PointToPoint(PointToPoint::new(0.1, 0.5, 0.5, 1.5).unwrap());
    let run = run_scenario(&scenario(cfg)).unwrap();
    assert!(run.status.is_completed(), "{}", run.status);
    let tail: Vec<f64> = run.samples[3000..].iter().map(|s| s.e4.abs()).collect();
    let max_tail = tail.iter().cloned().fold(0.0, f64::max);
    assert!(max_tail < 5e-3, "max |e4| after the move {max_tail}");
    assert!(run.samples.iter().all(|s| s.force.abs() <= 40.0 + 1e-12));
}

#[test]
fn bad_disturbance_tables_name_themselves() {
    let mut cfg = ClosedLoopConfig::paper();
    cfg.t_final = 1.0;
    cfg.load_torque = Held::PerSample(vec![0.0; 10]);
    assert!(matches!(
        cfg.validate(),
        Err(ClosedLoopError::Length {
            name: "load_torque",
            expected: 1000,
            got: 10
        })
    ));
    let mut cfg = ClosedLoopConfig::paper();
    cfg.disturbance_force = Held::Constant(f64::NAN);
    assert_eq!(
        cfg.validate(),
        Err(ClosedLoopError::Setting(
            "disturbance_force",
            "must be finite"
        ))
    );
    let mut cfg = ClosedLoopConfig::paper();
    cfg.plant_config.friction_coulomb = -1.0;
    assert_eq!(cfg.validate().unwrap_err().argument(), Some("coulomb"));
    // The paper's sine does not fit a 0.2 m crank: an error, not a completed run.
    let mut cfg = ClosedLoopConfig::paper();
    cfg.plant_params.l1 = 0.2;
    assert!(matches!(cfg.validate(), Err(ClosedLoopError::Reference(_))));
}
