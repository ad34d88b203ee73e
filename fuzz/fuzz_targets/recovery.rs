//! Arbitrary bytes -> one burst of bad slider or crank readings (any f32 bit patterns: NaN,
//! 1e30, zeros, a frozen value, ...) in an otherwise clean 1 kHz stream of the paper's
//! reference, fed to the tuned 5 x 8 hybrid and the tuned SMC behind the paper's observer.
//! Every output must be finite and within the limit. With `SLIDERCRANK_FUZZ_RECOVERY=1` the
//! target also requires re-acquisition: no fault 500 samples (0.5 s) after the burst (issue
//! 17: enable once the composition's recovery lands; today the hybrid stays in fault after one
//! reading of 9.18e35).
#![no_main]

use libfuzzer_sys::fuzz_target;
use slidercrank_control::control::{Controller, Fault, ForceLimit};
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::model::SliderCrank;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::reference::SineReference;
use slidercrank_control::smc::{Smc, SmcConfig};

const LIMIT: f32 = 40.0;
const STEPS: usize = 1500;

fn drive<C: Controller<f32>>(ctrl: C, data: &[u8]) {
    if data.len() < 8 {
        return;
    }
    let start = 200 + usize::from(u16::from_le_bytes([data[0], data[1]])) % 600;
    let len = 1 + usize::from(data[2]) % 200;
    let which = data[3] % 3; // 0: slider, 1: crank, 2: both
    let values: Vec<f32> = data[4..]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    if values.is_empty() {
        return;
    }
    let mech = SliderCrank::<f32>::paper();
    let sine = SineReference::<f32>::paper();
    let mut oc = ObservedController::new(ObserverConfig::paper(), ctrl).expect("paper observer");
    let q0 = mech.kinematics(sine.sample(&mech, 0.0).theta1).q;
    oc.reset(&q0, &nalgebra::Vector4::zeros()).expect("finite");
    let enforce = std::env::var_os("SLIDERCRANK_FUZZ_RECOVERY").is_some_and(|v| v == "1");
    for k in 0..STEPS {
        let r = sine.sample(&mech, k as f32 * 1e-3);
        let mut q = mech.kinematics(r.theta1).q;
        if (start..start + len).contains(&k) {
            let v = values[(k - start) % values.len()];
            if which != 1 {
                q[3] = v;
            }
            if which != 0 {
                q[0] = v;
            }
        }
        let (_, out) = oc.update(&q, &r, 1e-3);
        assert!(out.force.is_finite() && out.force.abs() <= LIMIT, "k = {k}: {out:?}");
        if enforce && k >= start + len + 500 {
            assert_eq!(out.fault, Fault::None, "still in fault at k = {k} (burst {start}+{len})");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, data)) = data.split_first() else { return };
    if which % 2 == 0 {
        let mut cfg = HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned();
        cfg.smc.force_limit = ForceLimit::new(LIMIT).expect("positive");
        drive(Hybrid::new(cfg).expect("tuned preset"), data);
    } else {
        let cfg = SmcConfig { force_limit: ForceLimit::new(LIMIT).expect("positive"), ..SmcConfig::tuned() };
        drive(Smc::new(cfg).expect("tuned preset"), data);
    }
});
