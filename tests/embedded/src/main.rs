//! A firmware-like consumer of `slidercrank-control`, linked for the host.
//!
//! `#![no_std]` and `#![no_main]`: there is no Rust runtime, no allocator and our own panic
//! handler. The C runtime calls `main` below (as a bare-metal reset handler would call firmware
//! code). If `slidercrank-control` (or anything it depends on) pulled in `std`, the
//! `#[panic_handler]` here would collide with std's (duplicate lang item `panic_impl`); if it
//! pulled in `alloc`, linking would fail for want of a `#[global_allocator]`.
//!
//! The program evaluates the model in `f32` and `f64` on inputs the optimizer cannot see
//! (`black_box`), then runs every controller the way firmware would (observer in the loop,
//! fixed step, a crude explicit plant in place of the real one) for a few hundred samples. It
//! exits with status 0 only if every result is finite and the kinematics satisfy the
//! constraints, so the check also runs the code it linked.
#![no_std]
#![no_main]

// Self-tests of the check (check.sh builds these and expects the build to fail): linking `alloc`
// or `std` anywhere in the crate graph must break this build.
#[cfg(feature = "selftest-alloc")]
extern crate alloc;
#[cfg(feature = "selftest-std")]
extern crate std;

use core::hint::black_box;

use nalgebra::Vector4;
use slidercrank_control::computed_torque::{
    FullComputedTorque, FullComputedTorqueConfig, SlaveRowComputedTorque,
    SlaveRowComputedTorqueConfig,
};
use slidercrank_control::control::Controller;
use slidercrank_control::hybrid::HybridConfig;
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::pid::{Pid, PidConfig};
use slidercrank_control::reference::SineReference;
use slidercrank_control::smc::{Smc, SmcConfig};
use slidercrank_control::wnn::{WaiWnn, WaiWnnConfig};
use slidercrank_control::{c, hybrid::Hybrid, Real};

/// Evaluates every model function once; true if all results are finite and consistent.
fn exercise<T: Real>(theta1: T, omega: T, force: T, tol: T) -> bool {
    let Ok(mech) = SliderCrank::new(Params::<T>::paper()) else {
        return false;
    };
    let kin = mech.kinematics(theta1);
    let (q, qd) = (kin.q, kin.dq * omega);
    let d = mech.mass_matrix(&q);
    let c = mech.coriolis(&q, &qd);
    let g = mech.gravity_vector(&q);
    let a = mech.constraint_jacobian(&q);
    let tau = Vector4::new(T::zero(), T::zero(), T::zero(), force);
    let Ok(qdd) = mech.forward_dynamics(&q, &qd, &tau) else {
        return false;
    };
    let Ok(back) = mech.theta_from_slider(q[3], theta1 > T::zero()) else {
        return false;
    };
    let red = mech.reduced(theta1);
    let e = mech.energy(&q, &qd);
    let thetadd = mech.reduced_acceleration(theta1, omega, force, T::zero());
    // A consistency check that needs the real numbers, not just finiteness.
    let residual = mech.constraints(&q).norm() + (a * kin.dq).norm();
    let finite = d
        .iter()
        .chain(c.iter())
        .chain(g.iter())
        .chain(qdd.iter())
        .all(|v| v.is_finite())
        && back.is_finite()
        && red.j.is_finite()
        && e.is_finite()
        && thetadd.is_finite();
    finite && residual < tol && (back - theta1).abs() < tol
}

// The host's C library provides the process start-up (`_start` calls `main`) and `memcpy`/`memset`,
// which a bare-metal target would get from its own runtime. rustc links no default libraries
// for a `no_std` binary, so name it here. Nothing here provides an allocator.
#[link(name = "c")]
extern "C" {}

/// Runs `ctrl` behind the paper's observer for `steps` samples of 1 ms on the model itself
/// (semi-implicit Euler of the reduced equation as a stand-in plant); true if every force was
/// finite.
fn closed_loop<T: Real, C: Controller<T>>(ctrl: C, steps: usize) -> bool {
    let mech = SliderCrank::<T>::paper();
    let reference = SineReference::<T>::paper();
    let Ok(mut looped) = ObservedController::new(ObserverConfig::paper(), ctrl) else {
        return false;
    };
    let (mut theta, mut omega) = reference.initial_state(&mech);
    let (q0, _) = mech.state_from_reduced(theta, omega);
    if looped.reset(&q0, &Vector4::zeros()).is_err() {
        return false;
    }
    let dt: T = black_box(c(1e-3));
    let mut t = T::zero();
    for _ in 0..steps {
        let q = mech.kinematics(theta).q;
        let (_estimate, out) = looped.update(&q, &reference.sample(&mech, t), dt);
        if !out.force.is_finite() {
            return false;
        }
        omega += mech.reduced_acceleration(theta, omega, out.force, T::zero()) * dt;
        theta += omega * dt;
        t += dt;
    }
    theta.is_finite() && omega.is_finite()
}

/// Every controller of the crate, each behind the observer.
fn all_controllers<T: Real>(steps: usize) -> bool {
    let (Ok(smc), Ok(pid), Ok(ct), Ok(ct_full), Ok(wnn), Ok(hybrid)) = (
        Smc::new(SmcConfig::<T>::paper()),
        Pid::new(PidConfig::<T>::paper()),
        SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<T>::paper()),
        FullComputedTorque::new(FullComputedTorqueConfig::<T>::paper()),
        WaiWnn::new(WaiWnnConfig::<T, 4>::paper()),
        Hybrid::new(HybridConfig::<T, 2, 2>::paper()),
    ) else {
        return false;
    };
    closed_loop(smc, steps)
        & closed_loop(pid, steps)
        & closed_loop(ct, steps)
        & closed_loop(ct_full, steps)
        & closed_loop(wnn, steps)
        & closed_loop(hybrid, steps)
}

/// Entry point called by the C runtime.
#[no_mangle]
pub extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    let ok64 = exercise::<f64>(black_box(1.0), black_box(-2.5), black_box(3.0), 1e-9);
    let ok32 = exercise::<f32>(black_box(1.0), black_box(-2.5), black_box(3.0), 1e-4);
    let steps = black_box(500);
    let loops = all_controllers::<f64>(steps) & all_controllers::<f32>(steps);
    if ok64 && ok32 && loops {
        0
    } else {
        1
    }
}

/// Firmware has nowhere to report a panic: stop here (the release profile aborts on panic).
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
