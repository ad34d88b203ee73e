//! The firmware's computation on the host: prints the same lines as `closed-loop` does under
//! QEMU on the given target, so that `check.sh` can compare them byte for byte.
//!
//! `host [TARGET]`: TARGET (a target triple, default `thumbv7em-none-eabihf`) says which board's
//! program to mirror (the Cortex-M0 board runs the paper-size hybrid, see `tuned_fits`).
fn main() {
    let target = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "thumbv7em-none-eabihf".into());
    let fits = slidercrank_firmware::tuned_fits(&target);
    slidercrank_firmware::report(fits, |line| println!("{line}"));
}
