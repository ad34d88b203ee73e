//! The firmware guide's program (`docs/firmware-guide.md` shows this file): the project's
//! tuned controller in a Cortex-M project of your own, using nothing but `slidercrank-control`.
//! `make firmware` builds it for both boards and runs it on the Cortex-M4F under QEMU.
//!
//! Your firmware reads the encoders and writes the actuator; here a stand-in plant (the
//! model's reduced equation, semi-implicit Euler) does both, so that the program runs anywhere.
#![no_std]
#![no_main]

use core::mem::size_of;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
// [guide:use]
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::model::SliderCrank;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::reference::SineReference;
use slidercrank_control::Vector4;

/// The observer and the tuned hybrid (5 x 8 SRWNN), in single precision.
type Controller = ObservedController<f32, Hybrid<f32, TUNED_NI, TUNED_NW>>;
// [guide:use-end]

/// Sample time, s (1 kHz).
const DT: f32 = 1e-3;

#[entry]
fn main() -> ! {
    // [guide:construct]
    // The configuration is validated once, here: `new` returns an error, never panics.
    // The controller and its observer are configured apart, each by its `tuned()`.
    let cfg = HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned();
    let observer = ObserverConfig::tuned();
    let mut ctrl: Controller = match Hybrid::new(cfg).and_then(|h| Controller::new(observer, h)) {
        Ok(c) => c,
        Err(_) => exit(false),
    };
    // The mechanism's geometry (for the reference's crank angle) and the reference,
    // a_d = 0.3 sin(2.5133 t) + 0.3 m.
    let mech = SliderCrank::<f32>::paper();
    let reference = SineReference::<f32>::paper();
    // [guide:construct-end]

    // Stand-in plant, started on the reference.
    let (mut theta, mut omega) = reference.initial_state(&mech);

    // [guide:reset]
    // At start-up: the observer starts from the measured positions, at rest.
    let q0 = mech.kinematics(theta).q;
    if ctrl.reset(&q0, &Vector4::zeros()).is_err() {
        exit(false);
    }
    // [guide:reset-end]

    let mut worst = 0.0f32;
    for k in 0..2000u32 {
        let t = k as f32 * DT;
        // [guide:step]
        // Every sample (your 1 kHz timer interrupt): measured positions
        // q = (theta1, theta2, theta3, a) in rad and m, the reference now, one update.
        // (Your encoders; here the stand-in plant.)
        let q = mech.kinematics(theta).q;
        let r = reference.sample(&mech, t);
        let (_estimate, out) = ctrl.update(&q, &r, DT);
        // out.force (N) is finite and within the 40 N limit, always; out.fault says
        // whether the inputs were bad (the last good force is then held). The force goes
        // to your actuator and is held until the next sample.
        let force = out.force;
        // [guide:step-end]
        if k >= 500 {
            worst = worst.max(libm_abs(out.e4));
        }
        let acc = mech.reduced_acceleration(theta, omega, force, 0.0);
        omega += acc * DT;
        theta += omega * DT;
    }
    hprintln!(
        "guide: state {} bytes, max |e4| after 0.5 s {} um",
        size_of::<Controller>(),
        (worst * 1e6) as u32
    );
    // The tuned hybrid tracks within 1 mm (the reproduction's bound) on this plant.
    exit(worst < 1e-3)
}

fn libm_abs(x: f32) -> f32 {
    if x < 0.0 {
        -x
    } else {
        x
    }
}

fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    #[allow(clippy::empty_loop)]
    loop {}
}

/// `panic = "abort"` stops the program; under semihosting, report and end the QEMU run.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    exit(false)
}
