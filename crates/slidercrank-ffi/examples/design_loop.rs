//! The C design example's loop (`examples/c/design_loop.c`, which builds the controller from
//! `design.h`'s `SC_DESIGN` through the C ABI) computed with the Rust API from the same
//! design's generated `design.rs` (the fixture `tests/design/design.rs`); `check.sh` compares
//! the two outputs byte for byte.
//! Run: `cargo run --release -p slidercrank-ffi --example design_loop`.
use slidercrank_control::control::Fault;
use slidercrank_control::hybrid::Hybrid;
use slidercrank_control::model::SliderCrank;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::reference::SineReference;

/// The design (its unused constants are allowed: a design file declares every setting).
#[allow(dead_code)]
mod designed {
    include!("../tests/design/design.rs");
}

const STEPS: usize = 2000;

fn fnv_word(mut h: u64, w: u32) -> u64 {
    for b in u64::from(w).to_le_bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn main() {
    let (hybrid, observer) = designed::design_config().expect("the fixture's design is valid");
    let mut ctrl =
        ObservedController::new(observer, Hybrid::new(hybrid).expect("hybrid")).expect("observer");
    // The measurement stream of closed_loop.rs: the paper's geometry (the fixture's too).
    let mech = SliderCrank::<f32>::paper();
    let reference = SineReference::<f32>::paper();
    let dt = 0.001f32;
    let q0 = mech.kinematics(reference.sample(&mech, 0.0).theta1).q;
    ctrl.reset(&q0, &nalgebra::Vector4::zeros())
        .expect("finite initial state");
    let (mut h, mut last, mut faults) = (0xcbf2_9ce4_8422_2325u64, 0u32, 0u32);
    for k in 0..STEPS {
        let t = (k as f64 * 0.001) as f32;
        let disturbance = 0.02f32 * ((k % 200) as f32 / 200.0 - 0.5);
        let r = reference.sample(&mech, t);
        let q = mech.kinematics(r.theta1 + disturbance).q;
        let (_, out) = ctrl.update(&q, &r, dt);
        // The C ABI's status of the step (the stream is no closed loop: the observer's gates
        // may reject a sample of it).
        let status: u32 = match out.fault {
            Fault::None => 0,
            Fault::NonFiniteInput => 6,
            Fault::NonFiniteOutput => 7,
            Fault::MeasurementRejected => 11,
        };
        faults += u32::from(status != 0);
        h = fnv_word(h, out.force.to_bits());
        h = fnv_word(h, status);
        last = out.force.to_bits();
    }
    println!("design hash={h:#018x} last={last:#010x} faults={faults}");
}
