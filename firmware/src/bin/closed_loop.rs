//! The firmware example: the observer + hybrid controller in a 1 kHz loop against the
//! stand-in plant, reporting a hash of every force over semihosting (see the library's docs),
//! then exiting QEMU with status 0 (or 1 if a run failed).
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use slidercrank_firmware::Outcome;

#[entry]
fn main() -> ! {
    let mut ok = true;
    // The Cortex-M0 board is too small for the tuned controller (see `tuned_fits`). A
    // compile-time constant, so that the branch not taken (and its stack frame) is not linked:
    // a run-time test here overflows the M0's stack even though it skips the tuned run.
    let tuned_fits = cfg!(target_abi = "eabihf");
    slidercrank_firmware::report(tuned_fits, |line| {
        ok &= line.summary.ok() || matches!(line.summary, Outcome::DoesNotFit);
        hprintln!("{}", line);
    });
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
    debug::exit(debug::EXIT_FAILURE);
    loop {
        core::hint::spin_loop();
    }
}
