//! The sliding-mode controller and the hybrid SRWNN + SMC controller in closed loop on the
//! simulator's plant, with the sliding-mode observer's velocity estimate in the loop (from a
//! zero initial estimate, as in the paper's scenario).

mod common;

use common::{heavy, random_weights, run_observed};
use slidercrank_control::hybrid::{Hybrid, HybridConfig, InputSpec};
use slidercrank_control::model::Params;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::smc::{Smc, SmcConfig};
use slidercrank_control::srwnn::Weights;

type H5 = Hybrid<f64, 5, 4>;

#[test]
fn tuned_smc_tracks_in_closed_loop_with_the_observer() {
    let mut smc = Smc::new(SmcConfig::tuned()).unwrap();
    let r = run_observed(
        &mut smc,
        ObserverConfig::<f64>::tuned(),
        Params::paper(),
        6.0,
    );
    println!("tuned SMC: {r:?}");
    assert!(r.clean(), "{r:?}");
    let m = r.metrics;
    // Without feed-forward the SMC alone needs an error to produce the force: bounded, not
    // small (the hybrid adds the network's feed-forward).
    assert!(m.rms_e4 < 5e-3 && m.max_e4 < 2e-2, "{m:?}");
    assert!(m.max_force <= 40.0);
    assert!(m.observer_rms_v < 0.01 * 0.754, "{m:?}");
}

#[test]
fn tuned_smc_f32() {
    let mut smc = Smc::new(SmcConfig::<f32>::tuned()).unwrap();
    let r = run_observed(
        &mut smc,
        ObserverConfig::<f32>::tuned(),
        Params::paper(),
        4.0,
    );
    assert!(r.clean(), "{r:?}");
    assert!(r.metrics.rms_e4 < 5e-3, "{r:?}");
}

#[test]
fn paper_preset_hybrid_closed_loop_is_finite() {
    let cfg = HybridConfig::<f64, 2, 2>::paper();
    let mut ctl = Hybrid::new(cfg).unwrap();
    // The paper's preset does not track (it diverges within the 10 s, see the reproduction);
    // the runner stops it at |e4| = 0.5 m. What must hold: every output was finite and
    // fault-free up to there, and the error is large (documented, not hidden): ka = kb =
    // 0.01 N and a PD-like network of gains 0.2 and 3.5 cannot produce the ~20 N the
    // reference needs.
    let r = run_observed(&mut ctl, ObserverConfig::paper(), Params::paper(), 10.0);
    println!("paper hybrid: {r:?}");
    assert_eq!(r.metrics.faults, 0, "{r:?}");
    assert!(
        r.metrics.samples > 0 && r.metrics.max_force.is_finite(),
        "{r:?}"
    );
    assert!(!r.completed || r.metrics.rms_e4 > 0.05, "{r:?}");
}

#[test]
fn online_adaptation_lowers_the_tracking_error() {
    // From small random offline weights (an untrained network), adaptation must do better
    // than the same controller with adaptation off, on the nominal and on a 30% heavier plant.
    for plant in [Params::paper(), heavy()] {
        let cfg = HybridConfig::with_weights(random_weights(11), InputSpec::extended());
        let mut on = H5::new(cfg).unwrap();
        let mut off_cfg = cfg;
        off_cfg.adaptation.enabled = false;
        let mut off = H5::new(off_cfg).unwrap();
        let r_on = run_observed(&mut on, ObserverConfig::tuned(), plant, 10.0);
        let r_off = run_observed(&mut off, ObserverConfig::tuned(), plant, 10.0);
        println!("adaptation on {r_on:?}\n  off {r_off:?}");
        assert!(r_on.clean() && r_off.clean());
        let (m_on, m_off) = (r_on.metrics, r_off.metrics);
        // Measured with the tuned law (e-modification, no freeze): on/off = 0.01 on the
        // nominal plant, 0.13 on the heavier one.
        assert!(
            m_on.rms_e4 < 0.3 * m_off.rms_e4,
            "on {m_on:?} off {m_off:?}"
        );
        assert!(m_on.max_force <= 40.0);
    }
}

#[test]
fn hybrid_f32_closed_loop() {
    let w: Weights<f64, 5, 4> = random_weights(11);
    let mut flat = [0.0f64; Weights::<f64, 5, 4>::LEN];
    w.copy_to_slice(&mut flat).unwrap();
    let flat32: Vec<f32> = flat.iter().map(|v| *v as f32).collect();
    let w32 = Weights::<f32, 5, 4>::from_slice(&flat32).unwrap();
    let cfg = HybridConfig::with_weights(w32, InputSpec::extended());
    let mut ctl = Hybrid::new(cfg).unwrap();
    let r = run_observed(&mut ctl, ObserverConfig::tuned(), Params::paper(), 4.0);
    println!("f32 hybrid: {r:?}");
    assert!(r.clean(), "{r:?}");
    // Measured: 0.0052 mm RMS over 2.5-4 s.
    assert!(
        r.metrics.rms_e4 < 1e-4 && r.metrics.max_force <= 40.0,
        "{r:?}"
    );
}
