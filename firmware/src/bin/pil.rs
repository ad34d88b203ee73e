//! Processor in the loop: the firmware's controller (the tuned observer + hybrid, f32,
//! [`firmware_config`]) served over UART0 of the MPS2 board (CMSDK APB UART), one request
//! and one reply per sample, in the framed protocol of `slidercrank_control::pil`
//! (`docs/pil.md`). The host integrates the plant and sends the measured positions and the
//! reference; the board runs the step and replies with its output and the step's cost in
//! SysTick ticks (the core clock; under QEMU with `-icount shift=0` one instruction is one
//! nanosecond, so a tick of the 25 MHz clock is 40 instructions).
//!
//! The Cortex-M4F board only (the tuned controller does not fit the M0's RAM).
#![no_std]
#![no_main]

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use nalgebra::Vector4;
use slidercrank_control::pil::{
    config_hash, decode_frame, encode_frame, reference_from_fields, Reply, Request, MAX_FRAME,
    MAX_PAYLOAD, VERSION,
};
use slidercrank_firmware::{firmware_config, observed};

/// CMSDK APB UART0 of the MPS2 boards (AN385/AN386).
const UART0: usize = 0x4000_4000;
const DATA: usize = UART0;
const STATE: usize = UART0 + 0x04;
const CTRL: usize = UART0 + 0x08;
const INTSTATUS: usize = UART0 + 0x0C;
const BAUDDIV: usize = UART0 + 0x10;
const STATE_TX_FULL: u32 = 1;
const STATE_RX_FULL: u32 = 2;
/// CTRL: transmitter and receiver enabled, receive interrupt enabled.
const CTRL_TX_RX_RXINT: u32 = 0b1011;
/// NVIC set-enable and clear-pending registers; UART0's receive interrupt is IRQ 0.
const NVIC_ISER0: usize = 0xE000_E100;
const NVIC_ICPR0: usize = 0xE000_E280;

fn reg_read(addr: usize) -> u32 {
    // SAFETY: a memory-mapped UART register of the board (aligned, always readable).
    unsafe { core::ptr::read_volatile(addr as *const u32) }
}

fn reg_write(addr: usize, v: u32) {
    // SAFETY: as in `reg_read`; writing these registers has no effect on memory.
    unsafe { core::ptr::write_volatile(addr as *mut u32, v) }
}

/// UART0 on, its receive interrupt enabled in the NVIC but masked (PRIMASK): it only wakes
/// the core from `wfi`, no handler runs.
fn uart_init() {
    cortex_m::interrupt::disable();
    reg_write(BAUDDIV, 16);
    reg_write(CTRL, CTRL_TX_RX_RXINT);
    reg_write(NVIC_ISER0, 1);
}

/// The next received byte. Sleeps (`wfi`) while none is there rather than polling the UART:
/// under QEMU a polling core keeps the emulator from delivering the next byte for
/// milliseconds, a sleeping one gets it at once. A byte that arrives between the check and
/// the `wfi` leaves the interrupt pending, and `wfi` then returns at once.
fn getc() -> u8 {
    loop {
        if reg_read(STATE) & STATE_RX_FULL != 0 {
            return reg_read(DATA) as u8;
        }
        cortex_m::asm::wfi();
        reg_write(INTSTATUS, STATE_RX_FULL); // the receive interrupt's bit, write 1 to clear
        reg_write(NVIC_ICPR0, 1);
    }
}

fn putc(b: u8) {
    while reg_read(STATE) & STATE_TX_FULL != 0 {}
    reg_write(DATA, u32::from(b));
}

/// Reads one frame into `buf`; returns its length, or `None` on a length out of range (the
/// bytes of that frame are not consumed further: the host resynchronises by restarting).
fn read_frame(buf: &mut [u8; MAX_FRAME]) -> Option<usize> {
    buf[0] = getc();
    buf[1] = getc();
    let n = usize::from(u16::from_le_bytes([buf[0], buf[1]]));
    if n == 0 || n > MAX_PAYLOAD {
        return None;
    }
    for b in buf[2..n + 6].iter_mut() {
        *b = getc();
    }
    Some(n + 6)
}

fn send(reply: &Reply) {
    let mut buf = [0u8; MAX_FRAME];
    if let Ok(n) = encode_frame(&reply.payload(), &mut buf) {
        buf[..n].iter().for_each(|b| putc(*b));
    }
}

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| loop {});
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();
    uart_init();
    let cfg = firmware_config::<f32>();
    // The pair, controller and observer: a changed observer gain is refused too.
    let hash = config_hash(&cfg);
    let Ok(mut ctrl) = observed(cfg) else {
        debug::exit(debug::EXIT_FAILURE);
        loop {}
    };
    let mut buf = [0u8; MAX_FRAME];
    loop {
        let Some(n) = read_frame(&mut buf) else {
            send(&Reply::Error { code: 2 });
            continue;
        };
        let Ok(payload) = decode_frame(&buf[..n]) else {
            send(&Reply::Error { code: 1 });
            continue;
        };
        match Request::parse(payload) {
            Some(Request::Hello { .. }) => send(&Reply::Hello {
                version: VERSION,
                config_hash: hash,
            }),
            Some(Request::Reset { q0, qd0 }) => {
                let ok = ctrl.reset(&Vector4::from(q0), &Vector4::from(qd0)).is_ok();
                send(&Reply::Reset { ok });
            }
            Some(Request::Step { q, reference, dt }) => {
                let q = Vector4::from(q);
                let r = reference_from_fields(&reference);
                // SysTick counts down (24 bits, wraps within 0.67 s at 25 MHz).
                let t0 = cortex_m::peripheral::SYST::get_current();
                let (_, out) = ctrl.update(&q, &r, dt);
                let t1 = cortex_m::peripheral::SYST::get_current();
                let ticks = t0.wrapping_sub(t1) & 0x00FF_FFFF;
                send(&Reply::step(&out, ticks));
            }
            None => send(&Reply::Error { code: 3 }),
        }
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        core::hint::spin_loop();
    }
}
