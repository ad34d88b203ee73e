//! A design's controller on the board: the configuration of a `slidercrank design` run's
//! `design.rs` (the fixture's, included by the library: `slidercrank_firmware::designed`) in the
//! firmware's 1 kHz loop, reporting the hash of every force over semihosting; `check.sh`
//! compares it with `host design` (the host's f32 run of the same configuration) bit for bit.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};

#[entry]
fn main() -> ! {
    let line = slidercrank_firmware::design_run();
    hprintln!("{}", line);
    debug::exit(if line.summary.ok() {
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
