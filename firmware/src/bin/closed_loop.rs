//! The firmware example: the observer + hybrid controller in a 1 kHz loop against the
//! stand-in plant, reporting a hash of every force over semihosting (see the library's docs),
//! then exiting QEMU with status 0 (or 1 if a run failed).
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};

#[entry]
fn main() -> ! {
    let mut ok = true;
    slidercrank_firmware::report(|line| {
        ok &= matches!(&line.summary, Ok(s) if s.non_finite == 0);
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
