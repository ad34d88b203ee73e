//! The tuned hybrid in single precision, as firmware runs it, against the same controller in
//! double precision: the reproduction scenario (paper reference, 10 s at 1 kHz, metrics over
//! [2.5, 10] s, the tuned observer in the loop from a zero velocity estimate), on the nominal
//! plant and on the 1.3x heavy plant. The plant and the runner stay in f64 (they stand for
//! the mechanism); the f32 controller and observer get the measurements rounded to f32 and
//! their force is widened back, which is what an f32 firmware on a real plant sees.
//!
//! Target: the RMS tracking error e4 in f32 within 10% of the f64 one.

mod common;

use common::{heavy, run_observed, Observed};
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::model::Params;
use slidercrank_control::observer::ObserverConfig;

/// The closed-loop relative accuracy bound of the f32 controller, on RMS e4.
const F32_REL_BOUND: f64 = 0.10;

/// The reproduction's run length, s (the metrics window is the default [2.5, 10] s).
const T_FINAL_S: f64 = 10.0;

fn run_f64(plant: Params<f64>) -> Observed {
    let cfg = HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned();
    let mut ctl = Hybrid::new(cfg).expect("the tuned config is valid");
    run_observed(&mut ctl, ObserverConfig::tuned(), plant, T_FINAL_S)
}

fn run_f32(plant: Params<f64>) -> Observed {
    let cfg = HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned();
    let mut ctl = Hybrid::new(cfg).expect("the tuned config is valid in f32");
    run_observed(&mut ctl, ObserverConfig::tuned(), plant, T_FINAL_S)
}

fn check(name: &str, plant: Params<f64>) {
    let r64 = run_f64(plant);
    let r32 = run_f32(plant);
    assert!(r64.clean(), "{name} f64: {r64:?}");
    assert!(r32.clean(), "{name} f32: {r32:?}");
    let (e64, e32) = (r64.metrics.rms_e4, r32.metrics.rms_e4);
    let rel = (e32 - e64).abs() / e64;
    println!(
        "{name}: RMS e4 f64 {:.5} mm, f32 {:.5} mm, |f32 - f64| / f64 = {:.2}% (bound {:.0}%); \
         max |F| f64 {:.2} N, f32 {:.2} N",
        e64 * 1e3,
        e32 * 1e3,
        rel * 100.0,
        F32_REL_BOUND * 100.0,
        r64.metrics.max_force,
        r32.metrics.max_force,
    );
    assert!(e64.is_finite() && e64 > 0.0, "{name}: {r64:?}");
    assert!(
        rel <= F32_REL_BOUND,
        "{name}: the f32 tuned hybrid's RMS e4 {e32:e} m is {:.1}% off the f64 one {e64:e} m \
         (bound {:.0}%)",
        rel * 100.0,
        F32_REL_BOUND * 100.0
    );
    // Both under the tuned controller's 40 N limit.
    assert!(r32.metrics.max_force <= 40.0 && r64.metrics.max_force <= 40.0);
}

#[test]
fn tuned_hybrid_f32_within_10_percent_of_f64_nominal() {
    check("nominal", Params::paper());
}

#[test]
fn tuned_hybrid_f32_within_10_percent_of_f64_heavy() {
    check("heavy (1.3x)", heavy());
}
