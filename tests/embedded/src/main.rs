//! A firmware-like consumer of `slidercrank-control`, linked for the host.
//!
//! `#![no_std]` and `#![no_main]`: there is no Rust runtime, no allocator and our own panic
//! handler. The C runtime calls `main` below (as a bare-metal reset handler would call firmware
//! code). If `slidercrank-control` (or anything it depends on) pulled in `std`, the
//! `#[panic_handler]` here would collide with std's (duplicate lang item `panic_impl`); if it
//! pulled in `alloc`, linking would fail for want of a `#[global_allocator]`.
//!
//! The program evaluates the model in `f32` and `f64` on inputs the optimizer cannot see
//! (`black_box`) and exits with status 0 only if every result is finite and the kinematics
//! satisfy the constraints, so the check also runs the code it linked.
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
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::Real;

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

/// Entry point called by the C runtime.
#[no_mangle]
pub extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    let ok64 = exercise::<f64>(black_box(1.0), black_box(-2.5), black_box(3.0), 1e-9);
    let ok32 = exercise::<f32>(black_box(1.0), black_box(-2.5), black_box(3.0), 1e-4);
    if ok64 && ok32 {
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
