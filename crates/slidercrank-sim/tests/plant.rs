//! Physics checks of the plant: energy conservation and balance, dissipation, agreement of
//! the reduced plant with the four-coordinate KKT dynamics, constraint residuals, errors.

use nalgebra::Vector4;
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_sim::integrate::{DormandPrince, DormandPrinceConfig};
use slidercrank_sim::plant::{
    default_initial_state, open_loop, run_open_loop, run_open_loop_into, OpenLoopRun, Plant,
    PlantConfig, PlantError,
};

fn model() -> SliderCrank<f64> {
    SliderCrank::new(Params::paper()).unwrap()
}

/// A smooth, sign-changing force profile sampled at the ZOH instants.
fn force_profile(n: usize, dt: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            4.0 * (3.0 * t).sin() + 1.5 * (0.7 * t).cos() - 0.5
        })
        .collect()
}

#[test]
fn energy_conserved_without_force_or_friction() {
    let cfg = PlantConfig::with_tolerances(1e-11, 1e-13);
    // 20 s at 1 kHz zero-order hold with zero force ...
    let force = vec![0.0; 20_000];
    let run = open_loop(model(), cfg, &force, 1e-3, None, None).unwrap();
    let e0 = run.samples[0].energy;
    assert!(e0 > 0.1, "the default initial state moves: E0 = {e0}");
    let drift = run
        .signal(|s| (s.energy - e0).abs() / e0)
        .fold(0.0, f64::max);
    assert!(drift < 1e-9, "relative energy drift {drift:e}");
    // ... and the crank really turned through several dead centres (clockwise).
    assert!(run.samples[20_000].q[0] - run.samples[0].q[0] < -4.0 * std::f64::consts::PI);

    // The same 20 s in a single call.
    let mut plant = Plant::new(model(), cfg).unwrap();
    let e0 = plant.energy();
    plant.step(0.0, 20.0).unwrap();
    let rel = (plant.energy() - e0).abs() / e0;
    assert!(rel < 1e-9, "single-call drift {rel:e}");
    assert!((plant.time() - 20.0).abs() < 1e-14);
}

#[test]
fn energy_balance_with_force_disturbance_load_and_friction() {
    let dt = 1e-3;
    let force = force_profile(5000, dt);
    // Force alone: change of energy = work of F1.
    let run = open_loop(model(), PlantConfig::default(), &force, dt, None, None).unwrap();
    let scale = run
        .signal(|s| s.work.abs())
        .fold(run.samples[0].energy, f64::max);
    for k in 0..run.len() {
        let bal = run.samples[k].energy - run.samples[0].energy - run.samples[k].work;
        assert!(bal.abs() < 1e-8 * scale, "k = {k}: imbalance {bal:e}");
        assert_eq!(run.samples[k].work_other, 0.0);
    }
    assert!(scale > 1.0, "the force must do noticeable work: {scale}");

    // Everything on: E - E0 = W_F1 + W_other.
    let cfg = PlantConfig {
        friction_viscous: 0.02,
        load_torque: 0.3,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(model(), cfg)
        .unwrap()
        .with_disturbance(|t: f64| 0.8 * (11.0 * t).sin());
    let run = run_open_loop(&mut plant, &force, dt).unwrap();
    for k in 0..run.len() {
        let bal = run.samples[k].energy
            - run.samples[0].energy
            - run.samples[k].work
            - run.samples[k].work_other;
        assert!(bal.abs() < 1e-8 * scale, "k = {k}: imbalance {bal:e}");
    }
    assert!(run.samples[5000].work_other.abs() > 1e-3);
}

#[test]
fn friction_dissipates_energy_monotonically() {
    let cfg = PlantConfig {
        friction_viscous: 0.05,
        ..PlantConfig::default()
    };
    let force = vec![0.0; 10_000];
    let run = open_loop(model(), cfg, &force, 1e-3, None, None).unwrap();
    for k in 1..run.len() {
        assert!(
            run.samples[k].energy <= run.samples[k - 1].energy,
            "energy rose at k = {k}: {} -> {}",
            run.samples[k - 1].energy,
            run.samples[k].energy
        );
        assert!(run.samples[k].work_other <= run.samples[k - 1].work_other);
    }
    let lost = run.samples[0].energy - run.samples[10_000].energy;
    assert!(lost > 0.05 * run.samples[0].energy, "lost {lost}");
    assert!((lost + run.samples[10_000].work_other).abs() < 1e-9 * run.samples[0].energy);
}

#[test]
fn reduced_plant_agrees_with_kkt_dynamics_along_the_trajectory() {
    let mech = model();
    let cfg = PlantConfig {
        friction_viscous: 0.03,
        load_torque: -0.2,
        ..PlantConfig::default()
    };
    let dist = |t: f64| 0.5 * (7.0 * t).cos();
    let mut plant = Plant::new(mech, cfg).unwrap().with_disturbance(dist);
    let dt = 1e-3;
    let force = force_profile(3000, dt);
    let mut worst = 0.0f64;
    for &f in &force {
        let (q, qd) = plant.state();
        // Four-coordinate constrained dynamics with the same generalized forces: the crank
        // torque (load and friction) on theta1, the slider force (input + disturbance) on a.
        let tau = Vector4::new(
            cfg.load_torque - cfg.friction_viscous * qd[0],
            0.0,
            0.0,
            f + dist(plant.time()),
        );
        let kkt = mech.forward_dynamics(&q, &qd, &tau).unwrap();
        let kin = mech.kinematics(plant.theta());
        let w = plant.omega();
        let reduced = kin.dq * plant.acceleration(f) + kin.ddq * (w * w);
        assert_eq!(reduced, plant.qdd(f));
        let diff = (kkt - reduced).amax();
        let scale = kkt.amax().max(1.0);
        worst = worst.max(diff / scale);
        plant.step(f, dt).unwrap();
    }
    assert!(worst < 1e-9, "worst relative difference {worst:e}");
}

#[test]
fn reported_positions_satisfy_the_constraints() {
    let mech = model();
    let dt = 1e-3;
    let force = force_profile(10_000, dt);
    let run = open_loop(mech, PlantConfig::default(), &force, dt, None, None).unwrap();
    let mut worst_pos = 0.0f64;
    let mut worst_vel = 0.0f64;
    for s in &run.samples {
        let q = Vector4::from(s.q);
        let qd = Vector4::from(s.qd);
        worst_pos = worst_pos.max(mech.constraints(&q).amax());
        worst_vel = worst_vel.max((mech.constraint_jacobian(&q) * qd).amax());
    }
    assert!(worst_pos < 1e-12, "position residual {worst_pos:e}");
    assert!(worst_vel < 1e-12, "velocity residual {worst_vel:e}");
}

#[test]
fn default_initial_state_matches_the_paper_reference() {
    let mech = model();
    let (theta0, omega0) = default_initial_state(&mech);
    assert!(theta0 > 0.0 && theta0 < std::f64::consts::PI);
    assert!(omega0 < 0.0);
    let run = open_loop(mech, PlantConfig::default(), &[0.0; 10], 1e-3, None, None).unwrap();
    assert!(
        (run.samples[0].q[3] - 0.3).abs() < 1e-12,
        "a(0) = {}",
        run.samples[0].q[3]
    );
    assert!(
        (run.samples[0].qd[3] - 0.3 * 2.5133).abs() < 1e-12,
        "da/dt(0) = {}",
        run.samples[0].qd[3]
    );
    assert_eq!(run.samples[0].q[0], theta0);
    assert_eq!(run.samples[0].qd[0], omega0);
    assert_eq!(run.len(), 11);
    assert_eq!(run.force.len(), 10);
    assert!((run.samples[10].t - 0.01).abs() < 1e-15);
    // Explicit initial state.
    let run = open_loop(
        mech,
        PlantConfig::default(),
        &[0.0; 3],
        1e-3,
        Some(1.0),
        Some(0.0),
    )
    .unwrap();
    assert_eq!((run.samples[0].q[0], run.samples[0].qd[0]), (1.0, 0.0));
}

#[test]
fn zoh_plant_matches_an_independent_integration() {
    // The plant reuses the end-of-sample derivative with the new force (affine update);
    // an independent integration that evaluates afresh each sample must agree to round-off.
    let mech = model();
    let dt = 1e-3;
    let force = force_profile(4000, dt);
    let mut plant = Plant::new(mech, PlantConfig::default()).unwrap();
    let (th0, om0) = default_initial_state(&mech);
    let mut dp = DormandPrince::new(DormandPrinceConfig::with_tolerances(1e-9, 1e-12)).unwrap();
    let mut y = [th0, om0];
    for (k, &f) in force.iter().enumerate() {
        plant.step(f, dt).unwrap();
        let mut sys = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            dy[0] = y[1];
            dy[1] = mech.reduced_acceleration(y[0], y[1], f, 0.0);
        };
        let t0 = k as f64 * dt;
        dp.integrate(&mut sys, t0, t0 + dt, &mut y).unwrap();
    }
    assert!(
        (plant.theta() - y[0]).abs() < 1e-8,
        "{} vs {}",
        plant.theta(),
        y[0]
    );
    assert!(
        (plant.omega() - y[1]).abs() < 1e-8,
        "{} vs {}",
        plant.omega(),
        y[1]
    );
    // Six evaluations per attempted step, plus the first sample's derivative and initial step.
    let s = plant.stats();
    assert_eq!(s.rhs_evals, 2 + 6 * (s.accepted + s.rejected), "{s:?}");
}

#[test]
fn bad_input_is_an_error_and_keeps_the_state() {
    let mech = model();
    let mut plant = Plant::new(mech, PlantConfig::default()).unwrap();
    plant.step(1.0, 1e-3).unwrap();
    let before = (plant.time(), plant.theta(), plant.omega(), plant.work());
    assert_eq!(
        plant.step(f64::NAN, 1e-3),
        Err(PlantError::NonFinite("force"))
    );
    assert_eq!(
        plant.step(f64::INFINITY, 1e-3),
        Err(PlantError::NonFinite("force"))
    );
    assert_eq!(plant.step(1.0, 0.0), Err(PlantError::OutOfRange("dt")));
    assert_eq!(plant.step(1.0, -1e-3), Err(PlantError::OutOfRange("dt")));
    assert_eq!(plant.step(1.0, f64::NAN), Err(PlantError::NonFinite("dt")));
    assert_eq!(
        plant.set_state(f64::NAN, 0.0),
        Err(PlantError::NonFinite("theta1"))
    );
    assert_eq!(
        plant.set_state(0.0, f64::INFINITY),
        Err(PlantError::NonFinite("omega"))
    );
    assert_eq!(
        before,
        (plant.time(), plant.theta(), plant.omega(), plant.work())
    );

    // A disturbance that turns NaN: integration error, state from before the step.
    plant.set_disturbance(Some(Box::new(
        |t: f64| if t > 0.0015 { f64::NAN } else { 0.0 },
    )));
    let r = plant.step(1.0, 1e-3);
    assert!(matches!(r, Err(PlantError::Integrate(_))), "{r:?}");
    assert_eq!(
        before,
        (plant.time(), plant.theta(), plant.omega(), plant.work())
    );
    assert!(r.unwrap_err().to_string().contains("not finite"));

    let bad = |f: fn(&mut PlantConfig<f64>)| {
        let mut c = PlantConfig::default();
        f(&mut c);
        Plant::new(mech, c).err().and_then(|e| e.argument())
    };
    assert_eq!(bad(|c| c.friction_viscous = -1.0), Some("friction_viscous"));
    assert_eq!(bad(|c| c.load_torque = f64::NAN), Some("load_torque"));
    assert_eq!(bad(|c| c.rtol = 0.0), Some("rtol"));
    assert_eq!(bad(|c| c.atol = -1.0), Some("atol"));
    assert_eq!(bad(|c| c.max_steps = 0), Some("max_steps"));
    assert!(open_loop(
        mech,
        PlantConfig::default(),
        &[0.0, f64::NAN],
        1e-3,
        None,
        None
    )
    .is_err());
    assert!(open_loop(mech, PlantConfig::default(), &[0.0], 0.0, None, None).is_err());
}

#[test]
fn f32_plant_conserves_energy_and_agrees_with_kkt() {
    let mech = SliderCrank::<f32>::new(Params::paper()).unwrap();
    let cfg = PlantConfig::<f32>::with_tolerances(1e-6, 1e-7);
    let force = vec![0.0f32; 5000];
    let run = open_loop(mech, cfg, &force, 1e-3, None, None).unwrap();
    let e0 = run.samples[0].energy;
    let drift = run
        .signal(|s| (s.energy - e0).abs() / e0)
        .fold(0.0f32, f32::max);
    assert!(drift < 1e-4, "f32 relative drift {drift:e}");
    assert!(run.samples[5000].q[0] - run.samples[0].q[0] < -6.0);

    let mut plant = Plant::new(mech, cfg).unwrap();
    let mut worst = 0.0f32;
    for k in 0..1000 {
        let f = 3.0 * (k as f32 * 3e-3).sin();
        let (q, qd) = plant.state();
        let kkt = mech
            .forward_dynamics(&q, &qd, &Vector4::new(0.0, 0.0, 0.0, f))
            .unwrap();
        let diff = (kkt - plant.qdd(f)).amax() / kkt.amax().max(1.0);
        worst = worst.max(diff);
        plant.step(f, 1e-3).unwrap();
    }
    assert!(worst < 1e-4, "f32 worst relative difference {worst:e}");
    let bal = plant.energy() - run.samples[0].energy - plant.work();
    assert!(
        bal.abs() < 1e-4 * run.samples[0].energy.max(plant.work().abs()),
        "{bal:e}"
    );
}

#[test]
fn sample_times_do_not_accumulate_rounding() {
    // 0.001 is not a binary fraction: summing it 10 000 times drifts by ~1e-13 s, while the
    // runner steps to k dt itself.
    let dt = 1e-3;
    let run = open_loop(
        model(),
        PlantConfig::default(),
        &vec![1.0; 10_000],
        dt,
        None,
        None,
    )
    .unwrap();
    for (k, t) in run.signal(|s| s.t).enumerate() {
        assert_eq!(t, k as f64 * dt, "t[{k}]");
    }
    assert_eq!(run.samples[10_000].t, 10.0);

    // step_to: a target time that is not later than now is an error and keeps the state.
    let mut plant = Plant::new(model(), PlantConfig::default()).unwrap();
    plant.step_to(2.0, 0.25).unwrap();
    let before = (plant.time(), plant.theta(), plant.omega(), plant.work());
    assert_eq!(plant.step_to(1.0, 0.25), Err(PlantError::OutOfRange("t1")));
    assert_eq!(plant.step_to(1.0, 0.1), Err(PlantError::OutOfRange("t1")));
    assert_eq!(
        plant.step_to(1.0, f64::NAN),
        Err(PlantError::NonFinite("t1"))
    );
    assert_eq!(
        before,
        (plant.time(), plant.theta(), plant.omega(), plant.work())
    );
    assert_eq!(plant.time(), 0.25);
}

/// A run into reused arrays equals a fresh run, bit for bit, without reallocating; a rejected
/// argument leaves the arrays empty.
#[test]
fn run_into_reused_arrays_equals_a_fresh_run() {
    let dt = 1e-3;
    let (th, om) = default_initial_state(&model());
    let mut out = OpenLoopRun::default();
    let mut ptrs = None;
    for scale in [1.0, -2.0, 0.5] {
        let force: Vec<f64> = force_profile(3000, dt).iter().map(|f| scale * f).collect();
        let fresh = open_loop(model(), PlantConfig::default(), &force, dt, None, None).unwrap();
        let mut plant = Plant::new(model(), PlantConfig::default()).unwrap();
        plant.set_state(th, om).unwrap();
        run_open_loop_into(&mut plant, &force, dt, &mut out).unwrap();
        assert_eq!(out, fresh, "scale {scale}");
        let now = (out.samples.as_ptr(), out.force.as_ptr());
        if let Some(before) = ptrs {
            assert_eq!(now, before, "the arrays were reallocated");
        }
        ptrs = Some(now);
    }
    let mut plant = Plant::new(model(), PlantConfig::default()).unwrap();
    let err = run_open_loop_into(&mut plant, &[1.0, f64::NAN], dt, &mut out).unwrap_err();
    assert_eq!(err, PlantError::NonFinite("force"));
    assert!(out.is_empty() && out.force.is_empty());
    assert_eq!(plant.time(), 0.0, "nothing was integrated");
}
