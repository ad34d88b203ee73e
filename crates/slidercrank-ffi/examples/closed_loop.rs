//! The C example's loop (`examples/c/closed_loop.c`) computed with the Rust API of
//! `slidercrank-control` directly; `check.sh` compares the two outputs byte for byte.
//! Run: `cargo run --release -p slidercrank-ffi --example closed_loop`.
use nalgebra::Vector4;
use slidercrank_control::control::Controller;
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::model::SliderCrank;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::reference::SineReference;
use slidercrank_control::smc::{Smc, SmcConfig};

const STEPS: usize = 2000;

fn fnv_word(mut h: u64, w: u32) -> u64 {
    for b in u64::from(w).to_le_bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Runs one observed controller over the stream; returns (hash, last force bits).
fn run<C: Controller<f32>>(mut ctrl: ObservedController<f32, C>) -> (u64, u32) {
    let mech = SliderCrank::<f32>::paper();
    let reference = SineReference::<f32>::paper();
    let dt = 0.001f32;
    let q0 = mech.kinematics(reference.sample(&mech, 0.0).theta1).q;
    ctrl.reset(&q0, &Vector4::zeros())
        .expect("finite initial state");
    let (mut h, mut last) = (0xcbf2_9ce4_8422_2325u64, 0u32);
    for k in 0..STEPS {
        // The C side passes the time in f64 as k * 1 ms; the ABI evaluates it in f32 (within
        // the first period, where no reduction happens).
        let t = (k as f64 * 0.001) as f32;
        let disturbance = 0.02f32 * ((k % 200) as f32 / 200.0 - 0.5);
        let r = reference.sample(&mech, t);
        let q = mech.kinematics(r.theta1 + disturbance).q;
        let (_, out) = ctrl.update(&q, &r, dt);
        assert_eq!(out.fault, slidercrank_control::control::Fault::None);
        h = fnv_word(h, out.force.to_bits());
        last = out.force.to_bits();
    }
    (h, last)
}

fn main() {
    let hybrid = ObservedController::new(
        ObserverConfig::paper(),
        Hybrid::new(HybridConfig::<f32, 2, 2>::paper()).expect("paper preset"),
    )
    .expect("paper observer");
    let smc = ObservedController::new(
        ObserverConfig::paper(),
        Smc::new(SmcConfig::<f32>::paper()).expect("paper preset"),
    )
    .expect("paper observer");
    let tuned = ObservedController::new(
        ObserverConfig::tuned(),
        Hybrid::new(HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned()).expect("tuned preset"),
    )
    .expect("tuned observer");
    for (name, (h, last)) in [
        ("hybrid", run(hybrid)),
        ("smc", run(smc)),
        ("tuned", run(tuned)),
    ] {
        println!("{name} hash={h:#018x} last={last:#010x}");
    }
}
