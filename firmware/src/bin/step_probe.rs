//! Per-step cost probe. For each controller configuration it runs a closed loop, each
//! controller step (observer + controller) in the out-of-line [`step_once`], followed at once
//! by a call of [`stack_used`]. In a QEMU trace of one instruction per block (`-singlestep -d
//! exec,nochain`), the instructions from an entry of `step_once` to the next entry of
//! `stack_used` are the step's, callees included, plus the return and the next call (a few
//! instructions); `check.sh` counts them. It also paints the stack below the caller before
//! each step and reports the deepest word a step overwrote.
//!
//! It prints, over semihosting, one `section NAME STEPS STATE_BYTES STACK_BYTES` line per
//! configuration, in the order the sections ran.
#![no_std]
#![no_main]

use core::hint::black_box;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use slidercrank_control::control::Controller;
use slidercrank_control::observed::ObservedController;
use slidercrank_firmware::{firmware_config, observed, paper_size_config, Bits, Plant};

/// One observer + controller step, kept out of line: its entry and the entry of
/// [`stack_used`] (called right after it returns) delimit a step in the instruction trace.
#[inline(never)]
fn step_once<T: Bits, C: Controller<T>>(
    ctrl: &mut ObservedController<T, C>,
    q: &nalgebra::Vector4<T>,
    r: &slidercrank_control::reference::ReferenceSample<T>,
    dt: T,
) -> T {
    ctrl.update(q, r, dt).1.force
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
        let force = step_once(ctrl, &q, &r, dt);
        peak = peak.max(stack_used(bottom, sp));
        plant.advance(black_box(force));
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
            hprintln!(
                "section {} {} {} {}",
                name,
                steps,
                core::mem::size_of_val(&c),
                stack
            );
        }
        Err(e) => hprintln!("section {} error {:?}", name, e),
    }
}

/// Reports a controller that does not fit, with its state size.
fn nofit<T: Bits>(name: &str) {
    let size =
        core::mem::size_of::<ObservedController<T, slidercrank_control::hybrid::Hybrid<T, 5, 8>>>();
    hprintln!("section {} nofit {}", name, size);
}

#[entry]
fn main() -> ! {
    // Fewer samples where a step is long (the trace grows with every instruction).
    let (n32, n64) = if cfg!(target_abi = "eabihf") {
        (50, 5)
    } else {
        (20, 3)
    };
    report("f32-hybrid-2x2", observed(paper_size_config::<f32>()), n32);
    // The tuned-size controllers do not fit the Cortex-M0 board's 16 KB of RAM: their
    // construction moves the 6 KB (f32) / 12 KB (f64) state through the stack by value.
    let fits = cfg!(target_abi = "eabihf");
    if fits {
        report(
            "f32-hybrid-5x8",
            observed(firmware_config::<f32>()),
            n32 / 4 + 1,
        );
        // The worst case of the adaptation: a projection radius so small that every active
        // step projects (the second pass over the weights runs).
        let mut projecting = firmware_config::<f32>();
        projecting.0.adaptation.radius = 1e-3;
        report(
            "f32-hybrid-5x8-projecting",
            observed(projecting),
            n32 / 4 + 1,
        );
    } else {
        nofit::<f32>("f32-hybrid-5x8");
    }
    #[cfg(not(feature = "f32-only"))]
    {
        report("f64-hybrid-2x2", observed(paper_size_config::<f64>()), n64);
        if fits {
            report("f64-hybrid-5x8", observed(firmware_config::<f64>()), 3);
        } else {
            nofit::<f64>("f64-hybrid-5x8");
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
