//! The panic-free proof: every controller of `slidercrank-control` (constructor, reset and
//! step, behind the observer, in f32 and f64), the model and the reference in a closed loop,
//! linked with a panic handler that calls a function no object file defines. Any panic path
//! that survives optimisation (a bounds check, an `unwrap`, an overflow check, a division by
//! a possibly zero integer, a `core::fmt` call that can fail) references the handler, and the
//! link fails with `undefined reference to slidercrank_panic_path_reached`.
//!
//! Run under QEMU it exits 0 if every force was finite.
#![no_std]
#![no_main]

use core::hint::black_box;

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use slidercrank_control::computed_torque::{
    FullComputedTorque, FullComputedTorqueConfig, SlaveRowComputedTorque,
    SlaveRowComputedTorqueConfig,
};
use slidercrank_control::control::{ConfigError, Controller};
use slidercrank_control::hybrid::{Hybrid, HybridConfig};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::pid::{Pid, PidConfig};
use slidercrank_control::smc::{Smc, SmcConfig};
use slidercrank_control::wnn::{WaiWnn, WaiWnnConfig};
use slidercrank_firmware::{firmware_config, observed, run, Bits};

/// A closed loop of `steps` samples behind the paper's observer; true if it ran and every
/// force was finite.
#[inline(never)]
fn looped<T: Bits, C: Controller<T>>(ctrl: Result<C, ConfigError>, steps: usize) -> bool {
    let Ok(ctrl) = ctrl else { return false };
    let Ok(mut oc) = ObservedController::new(ObserverConfig::paper(), ctrl) else {
        return false;
    };
    matches!(run(&mut oc, steps, |_| {}), Ok(s) if s.non_finite == 0)
}

/// Whether the tuned-size controller runs here: on the Cortex-M0 board (16 KB of RAM) its
/// construction, which moves the 6 KB (f32) or 12 KB (f64) state through the stack by value,
/// overflows the stack. It is linked either way (`black_box` keeps the optimiser from dropping
/// it), so the proof covers it.
fn tuned_fits() -> bool {
    black_box(cfg!(target_abi = "eabihf"))
}

/// The tuned hybrid's closed loop, the firmware's controller (out of line: its 6-12 KB
/// frame is used only here).
#[inline(never)]
fn tuned<T: Bits>(steps: usize) -> bool {
    matches!(
        observed(firmware_config::<T>()).and_then(|mut c| run(&mut c, steps, |_| {})),
        Ok(s) if s.non_finite == 0
    )
}

fn every_controller<T: Bits>(steps: usize) -> bool {
    let tuned_ok = !tuned_fits() || tuned::<T>(steps);
    looped(Smc::new(SmcConfig::<T>::paper()), steps)
        & looped(Pid::new(PidConfig::<T>::paper()), steps)
        & looped(
            SlaveRowComputedTorque::new(SlaveRowComputedTorqueConfig::<T>::paper()),
            steps,
        )
        & looped(
            FullComputedTorque::new(FullComputedTorqueConfig::<T>::paper()),
            steps,
        )
        & looped(WaiWnn::new(WaiWnnConfig::<T, 4>::paper()), steps)
        & looped(Hybrid::new(HybridConfig::<T, 2, 2>::paper()), steps)
        & tuned_ok
}

#[entry]
fn main() -> ! {
    let steps = black_box(50);
    let ok = every_controller::<f32>(steps);
    #[cfg(not(feature = "f32-only"))]
    let ok = ok & every_controller::<f64>(steps);
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        core::hint::spin_loop();
    }
}

extern "C" {
    /// Defined nowhere: referencing it makes the link fail.
    fn slidercrank_panic_path_reached() -> !;
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    // SAFETY: never executed in a binary that links; a reachable call leaves the symbol
    // undefined and the link fails, which is the point of this binary.
    unsafe { slidercrank_panic_path_reached() }
}
