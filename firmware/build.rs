//! Puts the board's `memory.x` where `cortex-m-rt`'s `link.x` finds it, and links with
//! `link.x`. The board follows the target: `thumbv7em-none-eabihf` -> `mps2-an386`
//! (Cortex-M4F), `thumbv6m-none-eabi` -> `microbit` (Cortex-M0); `SLIDERCRANK_BOARD` overrides.
use std::{env, fs, path::PathBuf};

fn main() {
    let target = env::var("TARGET").unwrap_or_default();
    println!("cargo:rerun-if-env-changed=SLIDERCRANK_BOARD");
    let board = match env::var("SLIDERCRANK_BOARD") {
        Ok(b) => b,
        Err(_) if target.starts_with("thumbv7em") => "mps2-an386".into(),
        Err(_) if target.starts_with("thumbv6m") => "microbit".into(),
        // The host build (`host` binary) needs no memory map.
        Err(_) => return,
    };
    let src = PathBuf::from(format!("boards/{board}/memory.x"));
    println!("cargo:rerun-if-changed={}", src.display());
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let text = fs::read(&src).unwrap_or_else(|e| panic!("no memory map {}: {e}", src.display()));
    fs::write(out.join("memory.x"), text).expect("OUT_DIR is writable");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
}
