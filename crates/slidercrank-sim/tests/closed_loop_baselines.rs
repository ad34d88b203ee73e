//! The baselines (computed torque in both forms, Wai's WNN, PID) in closed loop on the
//! simulator's plant with the plant's true velocities: bounds on the tracking error and the
//! force over the evaluation window `[2.5, 10] s` ([`Metrics`]).

mod common;

use common::{heavy, run_true_velocities, F32Controller};
use slidercrank_control::computed_torque::{
    FullComputedTorque, FullComputedTorqueConfig, SlaveRowComputedTorque,
    SlaveRowComputedTorqueConfig,
};
use slidercrank_control::control::ForceLimit;
use slidercrank_control::model::Params;
use slidercrank_control::pid::{Pid, PidConfig};
use slidercrank_control::wnn::{WaiWnn, WaiWnnConfig, WnnInputs};
use slidercrank_sim::metrics::Metrics;

type Wnn5 = WaiWnn<f64, 5>;

/// 10 s on the nominal plant, window `[2.5, 10] s`.
fn nominal<C: slidercrank_control::control::Controller<f64> + Send>(c: &mut C) -> Metrics {
    run_true_velocities(c, Params::paper(), 10.0, 2.5)
}

// ---- computed torque ----

/// With a perfect model and true velocities the full computed torque is the ideal
/// reference: what remains is the zero-order hold (the force is computed at the sample and
/// held for 1 ms while the inverse dynamics change) and the damping near the dead centres.
/// Measured: RMS e4 about 0.4 um, max about 1 um. Bounds: RMS 2 um, max 5 um (a tenth of
/// the 0.2 mm RMS target of the proposed controller would be 20 um); the force must stay
/// within 10% of the inverse dynamics' 22.6 N peak.
#[test]
fn full_ct_tracks_nominal_plant_f64() {
    let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
    let s = nominal(&mut ct);
    println!("full CT tuned, nominal: {s:?}");
    assert!(s.rms_e4 < 2e-6, "{s:?}");
    assert!(s.max_e4 < 5e-6, "{s:?}");
    assert!(s.max_force < 25.0, "{s:?}");
    assert!(s.max_theta1 < 1e-4, "{s:?}");
    assert_eq!(s.faults, 0);
}

/// The paper preset (10 rad/s) is slower but still follows closely on the nominal plant.
#[test]
fn full_ct_paper_preset_tracks() {
    let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::paper()).unwrap();
    let s = nominal(&mut ct);
    println!("full CT paper, nominal: {s:?}");
    assert!(s.rms_e4 < 1e-4 && s.max_e4 < 3e-4, "{s:?}");
    assert!(s.max_force < 30.0, "{s:?}");
}

/// With the true inertias 30% above the nominal ones the tuned full computed torque loses
/// accuracy (the feed-forward is 30% short) but stays far below the 0.5 mm RMS target.
#[test]
fn full_ct_with_heavier_plant() {
    let mut ct = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
    let s = run_true_velocities(&mut ct, heavy(), 10.0, 2.5);
    println!("full CT tuned, heavy: {s:?}");
    assert!(s.rms_e4 < 1e-4 && s.max_e4 < 2e-4, "{s:?}");
    assert!(s.max_force < 40.0, "{s:?}");
}

/// f32: the controller in single precision (plant in f64). The reference's crank angle is
/// unwrapped (up to about 26 rad over 10 s), so its f32 rounding (about 2e-6 rad, 1 um
/// at the slider) sets the floor.
#[test]
fn full_ct_tracks_f32() {
    let ct = FullComputedTorque::<f32>::new(FullComputedTorqueConfig::tuned()).unwrap();
    let s = nominal(&mut F32Controller::new(ct));
    println!("full CT tuned f32: {s:?}");
    assert!(s.rms_e4 < 2e-5 && s.max_e4 < 1e-4, "{s:?}");
    assert!(s.max_force < 25.0, "{s:?}");
}

/// The slider-row form is blind to the linkage: it tracks only through its feedback, so
/// its error is orders of magnitude above the full form's. Tuned (40 rad/s nominal):
/// measured RMS about 5.3 mm, max about 20 mm, peak force 39.7 N (it was tuned to 40 N).
/// Bounds: RMS 6 mm, max 25 mm, force 40 N.
#[test]
fn slave_row_ct_bounded_and_worse_than_full() {
    let mut ct = SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f64>::tuned()).unwrap();
    let s = nominal(&mut ct);
    println!("slave-row CT tuned: {s:?}");
    assert!(s.rms_e4 < 6e-3 && s.max_e4 < 2.5e-2, "{s:?}");
    assert!(s.max_force <= 40.0, "{s:?}");
    let mut full = FullComputedTorque::new(FullComputedTorqueConfig::<f64>::tuned()).unwrap();
    let f = nominal(&mut full);
    assert!(s.rms_e4 > 100.0 * f.rms_e4);
    // The paper preset (10 rad/s on 1 kg) stays bounded but is far off: RMS about 5 cm.
    let mut p = SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f64>::paper()).unwrap();
    let sp = nominal(&mut p);
    println!("slave-row CT paper: {sp:?}");
    assert!(sp.rms_e4 < 0.1 && sp.max_force < 30.0, "{sp:?}");
    assert!(sp.rms_e4 > s.rms_e4);
}

/// f32 variant of the slider-row form: same numbers as f64 to a few percent.
#[test]
fn slave_row_ct_f32() {
    let ct = SlaveRowComputedTorque::<f32>::new(SlaveRowComputedTorqueConfig::tuned()).unwrap();
    let s = nominal(&mut F32Controller::new(ct));
    let mut c64 =
        SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<f64>::tuned()).unwrap();
    let d = nominal(&mut c64);
    assert!((s.rms_e4 - d.rms_e4).abs() < 0.02 * d.rms_e4, "{s:?} {d:?}");
}

/// A tight force limit holds in closed loop and is reported (window: the whole run).
#[test]
fn computed_torque_force_limit_holds_in_closed_loop() {
    for lim in [5.0, 15.0] {
        let mut cfg = FullComputedTorqueConfig::<f64>::tuned();
        cfg.force_limit = ForceLimit::new(lim).unwrap();
        let mut ct = FullComputedTorque::new(cfg).unwrap();
        let s = run_true_velocities(&mut ct, Params::paper(), 10.0, 0.0);
        assert!(s.max_force <= lim && s.saturation_fraction > 0.0, "{s:?}");
        let mut cfg = SlaveRowComputedTorqueConfig::<f64>::tuned();
        cfg.force_limit = ForceLimit::new(lim).unwrap();
        let mut ct = SlaveRowComputedTorque::new(cfg).unwrap();
        let s = run_true_velocities(&mut ct, Params::paper(), 10.0, 0.0);
        assert!(s.max_force <= lim && s.saturation_fraction > 0.0, "{s:?}");
    }
}

// ---- Wai's WNN ----

/// Tuned WNN on the nominal plant with true velocities. Measured: RMS e4 about 2 um, max
/// about 13 um, peak force about 27 N. Bounds: RMS 10 um, max 50 um, force 40 N (the shared
/// tuning criterion), no fault, and the guards hold at the end.
#[test]
fn wnn_tuned_closed_loop_bounds_f64() {
    // Without the preset's 40 N limit: the start-up transient above it would freeze the
    // learning while clipped (measured with the limit: RMS 11 um, the reproduction's case).
    let cfg = WaiWnnConfig::<f64, 5> {
        force_limit: ForceLimit::none(),
        ..WaiWnnConfig::tuned()
    };
    let mut c = Wnn5::new(cfg).unwrap();
    let s = nominal(&mut c);
    println!(
        "wnn tuned: {s:?} |w| {:?} k_rb {}",
        c.weights().w,
        c.robust_gain()
    );
    assert!(s.rms_e4 < 1e-5 && s.max_e4 < 5e-5, "{s:?}");
    assert!(s.max_force <= 40.0, "{s:?}");
    assert_eq!(s.faults, 0);
    let w = c.weights();
    assert!(w.d.iter().flatten().all(|d| *d >= cfg.d_min));
    assert!(w.m.iter().flatten().all(|m| m.abs() <= cfg.m_max));
    assert!(w.w.iter().map(|v| v * v).sum::<f64>().sqrt() <= cfg.w_max * (1.0 + 1e-12));
    assert!(c.robust_gain() >= cfg.k_rb && c.robust_gain() <= cfg.k_rb_max);
}

/// The online learning does the work: frozen at its initial weights (w = 0) the same
/// controller is only its robust and damping terms and is orders of magnitude worse.
#[test]
fn wnn_learning_is_what_tracks() {
    let mut on = Wnn5::new(WaiWnnConfig::tuned()).unwrap();
    let s_on = nominal(&mut on);
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.adapt = false;
    let mut off = Wnn5::new(cfg).unwrap();
    let s_off = nominal(&mut off);
    println!("wnn adapt on {s_on:?} off {s_off:?}");
    assert!(s_off.rms_e4 > 100.0 * s_on.rms_e4, "{s_on:?} {s_off:?}");
    assert_eq!(off.weights(), &cfg.init);
}

/// Paper preset and the (e4, de4) input variant stay bounded and track to well under a
/// millimetre; the 30% heavier plant too. Measured: paper preset RMS 98 um, peak force 42 N;
/// the (e4, de4) variant (same gains, scales swapped, not tuned) RMS 1.2 um but a peak force
/// of 109 N, which is why the tuned preset uses (s4, e4); 30% heavier plant: RMS 2.4 um,
/// 35 N here with true velocities (with the observer, in the reproduction, the peak rises to
/// about 51 N: reported, not tuned away).
#[test]
fn wnn_other_presets_and_inputs_bounded() {
    let mut p = Wnn5::new(WaiWnnConfig::paper()).unwrap();
    let s = nominal(&mut p);
    println!("wnn paper: {s:?}");
    assert!(s.rms_e4 < 3e-4 && s.max_force < 60.0, "{s:?}");
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.inputs = WnnInputs::ErrorRate;
    cfg.input_scale = [100.0, 10.0];
    let mut e = Wnn5::new(cfg).unwrap();
    let s = nominal(&mut e);
    println!("wnn (e4, de4): {s:?}");
    assert!(s.rms_e4 < 1e-4 && s.max_force < 150.0, "{s:?}");
    let mut h = Wnn5::new(WaiWnnConfig::tuned()).unwrap();
    let s = run_true_velocities(&mut h, heavy(), 10.0, 2.5);
    println!("wnn tuned heavy: {s:?}");
    assert!(s.rms_e4 < 2e-4 && s.max_force < 80.0, "{s:?}");
}

/// f32: the controller in single precision tracks like f64 (measured RMS 1.84 um against
/// 1.82 um in f64; bound 20 um).
#[test]
fn wnn_tuned_closed_loop_f32() {
    let c = WaiWnn::<f32, 5>::new(WaiWnnConfig::tuned()).unwrap();
    let s = nominal(&mut F32Controller::new(c));
    println!("wnn tuned f32: {s:?}");
    assert!(s.rms_e4 < 2e-5 && s.max_force <= 40.0, "{s:?}");
}

/// The guards: a tiny output-weight bound and a large dilation floor hold in closed loop.
#[test]
fn wnn_guards_hold() {
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.w_max = 5.0;
    cfg.d_min = 0.9;
    cfg.m_max = 1.0;
    cfg.eta_m = 1e3;
    cfg.eta_d = 1e3;
    let mut c = Wnn5::new(cfg).unwrap();
    let s = run_true_velocities(&mut c, Params::paper(), 5.0, 2.5);
    assert!(s.rms_e4.is_finite());
    let w = c.weights();
    let wn = w.w.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(wn <= 5.0 * (1.0 + 1e-12), "{wn}");
    assert!(w.d.iter().flatten().all(|d| *d >= 0.9));
    assert!(w.m.iter().flatten().all(|m| m.abs() <= 1.0));
}

/// Reset restores the initial weights and robust gain after a second of learning.
#[test]
fn wnn_reset_restores_initial_weights() {
    let cfg = WaiWnnConfig::<f64, 5>::tuned();
    let mut c = Wnn5::new(cfg).unwrap();
    run_true_velocities(&mut c, Params::paper(), 1.0, 0.0);
    assert_ne!(c.weights(), &cfg.init);
    use slidercrank_control::control::Controller;
    c.reset();
    assert_eq!(c.weights(), &cfg.init);
    assert_eq!(c.robust_gain(), cfg.k_rb);
}

#[test]
fn wnn_force_limit_holds_in_closed_loop() {
    let mut cfg = WaiWnnConfig::<f64, 5>::tuned();
    cfg.force_limit = ForceLimit::new(15.0).unwrap();
    let mut c = Wnn5::new(cfg).unwrap();
    let s = run_true_velocities(&mut c, Params::paper(), 10.0, 0.0);
    assert!(s.max_force <= 15.0 && s.saturation_fraction > 0.0, "{s:?}");
}

// ---- PID ----

/// Tuned PID on the nominal plant with true velocities. Measured: RMS e4 about 80 um, max
/// about 0.37 mm, peak force about 34 N. Bounds: RMS 0.15 mm, max 0.6 mm, force 40 N (the
/// shared tuning criterion).
#[test]
fn pid_tuned_closed_loop_bounds_f64() {
    let mut pid = Pid::new(PidConfig::<f64>::tuned()).unwrap();
    let s = nominal(&mut pid);
    println!("pid tuned: {s:?}");
    assert!(s.rms_e4 < 1.5e-4 && s.max_e4 < 6e-4, "{s:?}");
    assert!(s.max_force <= 40.0, "{s:?}");
    assert_eq!(s.faults, 0);
}

/// The same in f32 (controller in f32, plant in f64): within 5% of the f64 RMS.
#[test]
fn pid_tuned_closed_loop_f32() {
    let p32 = Pid::new(PidConfig::<f32>::tuned()).unwrap();
    let s = nominal(&mut F32Controller::new(p32));
    let mut p64 = Pid::new(PidConfig::<f64>::tuned()).unwrap();
    let d = nominal(&mut p64);
    assert!((s.rms_e4 - d.rms_e4).abs() < 0.05 * d.rms_e4, "{s:?} {d:?}");
    assert!(s.max_force <= 40.0);
}

/// The paper preset (a triple pole at 10 rad/s on the 1 kg slider mass) sees a mass at
/// least 3.5 times larger and is poorly damped: it stays bounded but tracks badly
/// (measured RMS about 6 cm, peak force about 95 N). The bounds only say "did not diverge".
#[test]
fn pid_paper_preset_bounded() {
    let mut pid = Pid::new(PidConfig::<f64>::paper()).unwrap();
    let s = nominal(&mut pid);
    println!("pid paper: {s:?}");
    assert!(s.rms_e4 < 0.1 && s.max_force < 150.0, "{s:?}");
}

#[test]
fn pid_force_limit_holds_in_closed_loop() {
    let mut cfg = PidConfig::<f64>::tuned();
    cfg.force_limit = ForceLimit::new(15.0).unwrap();
    let mut pid = Pid::new(cfg).unwrap();
    let s = run_true_velocities(&mut pid, Params::paper(), 10.0, 0.0);
    assert!(s.max_force <= 15.0 && s.saturation_fraction > 0.0, "{s:?}");
}
