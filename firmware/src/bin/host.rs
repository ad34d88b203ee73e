//! The firmware's computation on the host: prints the same lines as `closed-loop` does under
//! QEMU on the given target, so that `check.sh` can compare them byte for byte.
//!
//! `host [TARGET]`: TARGET (a target triple, default `thumbv7em-none-eabihf`) says which board's
//! program to mirror (the Cortex-M0 board runs the paper-size hybrid, see `tuned_fits`);
//! `host design` prints what the `design` binary prints.
//!
//! It first checks that the firmware's controller and observer are `tuned()` themselves: in f32 the
//! firmware swaps in the compile-time rounded weights, which must equal what `tuned()`
//! computes. A mismatch (the tuned controller changed its weights) exits with status 2.
use slidercrank_control::hybrid::{HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::observer::ObserverConfig;
use slidercrank_firmware::firmware_config;

fn main() {
    let same32 = firmware_config::<f32>()
        == (
            HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned(),
            ObserverConfig::tuned(),
        );
    let same64 = firmware_config::<f64>()
        == (
            HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned(),
            ObserverConfig::tuned(),
        );
    if !(same32 && same64) {
        eprintln!(
            "host: firmware_config() differs from (HybridConfig::tuned(), ObserverConfig::tuned()) \
             (f32 same: {same32}, f64 same: {same64}): update the firmware's weight table"
        );
        std::process::exit(2);
    }
    let target = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "thumbv7em-none-eabihf".into());
    // `host design`: what the `design` binary prints (the design's controller, f32).
    if target == "design" {
        println!("{}", slidercrank_firmware::design_run());
        return;
    }
    let fits = slidercrank_firmware::tuned_fits(&target);
    slidercrank_firmware::report(fits, |line| println!("{line}"));
}
