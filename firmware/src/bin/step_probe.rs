//! Per-step cost probe. For each controller configuration it runs a closed loop and calls
//! [`probe_begin`] just before and [`probe_end`] just after each controller step (observer +
//! controller). In a QEMU trace of one instruction per block (`-accel tcg,one-insn-per-tb=on
//! -d exec,nochain`), the instructions between the entries of the two markers are the step's,
//! callees included; `check.sh` counts them. It also paints the stack below the caller before
//! each step and reports the deepest word a step overwrote.
//!
//! It prints, over semihosting, one `section NAME STEPS STATE_BYTES STACK_BYTES` line per
//! configuration, in the order the sections ran.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use slidercrank_control::control::Controller;
use slidercrank_control::hybrid::ObservedController;
use slidercrank_firmware::{firmware_config, observed, tuned_size_config, Bits, Plant};

static MARK: AtomicU32 = AtomicU32::new(0);

/// Entered just before a step (distinct bodies, so that the two are never merged).
#[no_mangle]
#[inline(never)]
pub extern "C" fn probe_begin() {
    MARK.store(1, Ordering::Relaxed);
}

/// Entered just after a step.
#[no_mangle]
#[inline(never)]
pub extern "C" fn probe_end() {
    MARK.store(2, Ordering::Relaxed);
}

/// Bytes of stack painted below the caller's frame before each step.
const PAINT_BYTES: usize = 3 * 1024;
const PAINT: u32 = 0xA5C3_5A3C;

/// Fills the `PAINT_BYTES` below the current stack pointer with `PAINT`; returns their lowest
/// address.
#[inline(never)]
fn paint() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    // Stay clear of this function's own frame and anything it may push.
    let top = (sp - 64) & !3;
    let bottom = top - PAINT_BYTES;
    let mut a = bottom;
    while a < top {
        // SAFETY: [bottom, top) lies below the live stack (the stack grows down from the top
        // of RAM and the memory map leaves more than PAINT_BYTES below it, see the boards'
        // memory.x); nothing live is stored there, and the words are aligned.
        unsafe { core::ptr::write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
    bottom
}

/// The bytes between `sp_before` and the deepest painted word overwritten since `paint()`.
#[inline(never)]
fn stack_used(bottom: usize, sp_before: usize) -> usize {
    let mut a = bottom;
    // SAFETY: the same range `paint()` wrote (aligned, below the live stack).
    while a < sp_before && unsafe { core::ptr::read_volatile(a as *const u32) } == PAINT {
        a += 4;
    }
    sp_before - a
}

/// Runs `steps` samples of `ctrl`, each step between the markers; returns the stack peak of a
/// step, bytes.
#[inline(never)]
fn section<T: Bits, C: Controller<T>>(ctrl: &mut ObservedController<T, C>, steps: usize) -> usize {
    let mut plant = Plant::<T>::paper();
    let (q0, _) = plant.initial();
    if ctrl.reset(&q0, &nalgebra::Vector4::zeros()).is_err() {
        return usize::MAX;
    }
    let dt = plant.dt();
    let mut peak = 0;
    for _ in 0..steps {
        let q = black_box(plant.measurement());
        let r = black_box(plant.reference());
        let bottom = paint();
        let sp = cortex_m::register::msp::read() as usize;
        probe_begin();
        let (_, out) = ctrl.update(&q, &r, dt);
        probe_end();
        peak = peak.max(stack_used(bottom, sp));
        plant.advance(black_box(out.force));
    }
    peak
}

fn report<T: Bits, C: Controller<T>>(
    name: &str,
    ctrl: Result<ObservedController<T, C>, slidercrank_control::control::ConfigError>,
    steps: usize,
) {
    match ctrl {
        Ok(mut c) => {
            let stack = section(&mut c, steps);
            hprintln!("section {} {} {} {}", name, steps, core::mem::size_of_val(&c), stack);
        }
        Err(e) => hprintln!("section {} error {:?}", name, e),
    }
}

#[entry]
fn main() -> ! {
    // Calibration: the markers alone (subtracted by check.sh).
    for _ in 0..4 {
        probe_begin();
        probe_end();
    }
    hprintln!("section markers 4 0 0");
    report("f32-hybrid-2x2", observed(firmware_config::<f32>()), 200);
    match tuned_size_config::<f32>() {
        Some(cfg) => report("f32-hybrid-5x8", observed(cfg), 200),
        None => hprintln!("section f32-hybrid-5x8 error weights"),
    }
    #[cfg(not(feature = "f32-only"))]
    {
        report("f64-hybrid-2x2", observed(firmware_config::<f64>()), 20);
        match tuned_size_config::<f64>() {
            Some(cfg) => report("f64-hybrid-5x8", observed(cfg), 20),
            None => hprintln!("section f64-hybrid-5x8 error weights"),
        }
    }
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        core::hint::spin_loop();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        core::hint::spin_loop();
    }
}
