//! The generated equal-effort constants (`tuned_gains.rs`) make valid configurations of every
//! controller and observer (a regenerated file out of range fails here).

use crate::computed_torque::{FullComputedTorqueConfig, SlaveRowComputedTorqueConfig};
use crate::hybrid::HybridConfig;
use crate::observer::{ObserverConfig, Switching};
use crate::pid::PidConfig;
use crate::smc::SmcConfig;
use crate::tuned_gains as g;
use crate::wnn::WaiWnnConfig;

fn observer(wn: f64, zeta: f64) -> ObserverConfig<f64> {
    ObserverConfig {
        k1: [wn * wn; 4],
        lp: [2.0 * zeta * wn; 4],
        ..ObserverConfig::tuned()
    }
}

fn smc(lambda: f64, ka: f64, kb: f64, layer: f64) -> SmcConfig<f64> {
    SmcConfig {
        lambda,
        ka,
        kb,
        switching: Switching::Saturation {
            boundary_layer: layer,
        },
        ..SmcConfig::tuned()
    }
}

#[test]
fn the_generated_constants_make_valid_configurations() {
    for (wn, zeta) in [
        (g::PID_OBSERVER_WN, g::PID_OBSERVER_ZETA),
        (g::WNN_OBSERVER_WN, g::WNN_OBSERVER_ZETA),
        (
            g::COMPUTED_TORQUE_OBSERVER_WN,
            g::COMPUTED_TORQUE_OBSERVER_ZETA,
        ),
        (
            g::COMPUTED_TORQUE_FULL_OBSERVER_WN,
            g::COMPUTED_TORQUE_FULL_OBSERVER_ZETA,
        ),
        (g::SMC_OBSERVER_WN, g::SMC_OBSERVER_ZETA),
        (g::HYBRID_OBSERVER_WN, g::HYBRID_OBSERVER_ZETA),
    ] {
        observer(wn, zeta).validate().unwrap();
    }
    PidConfig {
        kp: g::PID_KP,
        ki: g::PID_KI,
        kd: g::PID_KD,
        ..PidConfig::tuned()
    }
    .validate()
    .unwrap();
    let mut wnn = WaiWnnConfig::<f64, 5>::tuned();
    wnn.lambda = g::WNN_LAMBDA;
    wnn.eta_w = g::WNN_ETA_W;
    wnn.eta_m = g::WNN_ETA_M;
    wnn.eta_d = g::WNN_ETA_D;
    wnn.k_rb = g::WNN_K_RB;
    wnn.kd = g::WNN_KD;
    wnn.validate().unwrap();
    SlaveRowComputedTorqueConfig {
        kp: g::COMPUTED_TORQUE_KP,
        kv: g::COMPUTED_TORQUE_KV,
        ..SlaveRowComputedTorqueConfig::tuned()
    }
    .validate()
    .unwrap();
    FullComputedTorqueConfig {
        kp: g::COMPUTED_TORQUE_FULL_KP,
        kv: g::COMPUTED_TORQUE_FULL_KV,
        kp_crank: g::COMPUTED_TORQUE_FULL_KP_CRANK,
        kv_crank: g::COMPUTED_TORQUE_FULL_KV_CRANK,
        ..FullComputedTorqueConfig::tuned()
    }
    .validate()
    .unwrap();
    smc(g::SMC_LAMBDA, g::SMC_KA, g::SMC_KB, g::SMC_BOUNDARY_LAYER)
        .validate()
        .unwrap();
    let mut h = HybridConfig::<f64, 5, 8>::tuned();
    h.smc = smc(
        g::HYBRID_LAMBDA,
        g::HYBRID_KA,
        g::HYBRID_KB,
        g::HYBRID_BOUNDARY_LAYER,
    );
    h.output_scale = g::HYBRID_OUTPUT_SCALE;
    h.adaptation.rates.a = g::HYBRID_RATE_A;
    h.adaptation.rates.m = g::HYBRID_RATE_M;
    h.adaptation.rates.d = g::HYBRID_RATE_D;
    h.adaptation.rates.theta = g::HYBRID_RATE_THETA;
    h.adaptation.rates.w = g::HYBRID_RATE_W;
    h.adaptation.sigma = g::HYBRID_SIGMA;
    h.adaptation.e_modification = g::HYBRID_E_MODIFICATION;
    h.validate().unwrap();
}
