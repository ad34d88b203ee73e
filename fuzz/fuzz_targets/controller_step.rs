//! Arbitrary bytes -> a stream of measurements, references and sample times (any f32 bit
//! patterns) for every controller behind the observer. A crash is a panic; an output that is
//! not finite or exceeds the force limit is reported as one too.
#![no_main]

use libfuzzer_sys::fuzz_target;
use nalgebra::Vector4;
use slidercrank_control::computed_torque::{
    FullComputedTorque, FullComputedTorqueConfig, SlaveRowComputedTorque,
    SlaveRowComputedTorqueConfig,
};
use slidercrank_control::control::{Controller, ForceLimit};
use slidercrank_control::hybrid::{Hybrid, HybridConfig};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::pid::{Pid, PidConfig};
use slidercrank_control::reference::ReferenceSample;
use slidercrank_control::smc::{Smc, SmcConfig};
use slidercrank_control::wnn::{WaiWnn, WaiWnnConfig};

const LIMIT: f32 = 40.0;

fn drive<C: Controller<f32>>(ctrl: C, data: &[u8]) {
    let mut oc = ObservedController::new(ObserverConfig::paper(), ctrl).expect("paper observer");
    // 12 floats per sample: q (4), the reference (7), dt.
    for chunk in data.chunks_exact(48) {
        let f: Vec<f32> = chunk
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let q = Vector4::new(f[0], f[1], f[2], f[3]);
        let r = ReferenceSample {
            t: f[4],
            a: f[5],
            da: f[6],
            dda: f[7],
            theta1: f[8],
            omega1: f[9],
            alpha1: f[10],
        };
        let (_, out) = oc.update(&q, &r, f[11]);
        assert!(out.force.is_finite() && out.force.abs() <= LIMIT, "{out:?}");
    }
}

fuzz_target!(|data: &[u8]| {
    let lim = ForceLimit::new(LIMIT).expect("positive");
    let Some((&which, data)) = data.split_first() else {
        return;
    };
    match which % 6 {
        0 => drive(
            Smc::new(SmcConfig {
                force_limit: lim,
                ..SmcConfig::tuned()
            })
            .unwrap(),
            data,
        ),
        1 => drive(
            Pid::new(PidConfig {
                force_limit: lim,
                ..PidConfig::tuned()
            })
            .unwrap(),
            data,
        ),
        2 => drive(
            SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig {
                force_limit: lim,
                ..SlaveRowComputedTorqueConfig::tuned()
            })
            .unwrap(),
            data,
        ),
        3 => drive(
            FullComputedTorque::new(FullComputedTorqueConfig {
                force_limit: lim,
                ..FullComputedTorqueConfig::tuned()
            })
            .unwrap(),
            data,
        ),
        4 => drive(
            WaiWnn::new(WaiWnnConfig::<f32, 4> {
                force_limit: lim,
                ..WaiWnnConfig::tuned()
            })
            .unwrap(),
            data,
        ),
        _ => {
            let mut cfg = HybridConfig::<f32, 2, 2>::paper();
            cfg.smc.force_limit = lim;
            drive(Hybrid::new(cfg).unwrap(), data)
        }
    }
});
