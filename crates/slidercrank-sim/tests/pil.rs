//! Processor in the loop: the firmware's `pil` binary under QEMU (Cortex-M4F, MPS2-AN386)
//! controls the simulated plant over the emulated UART, and its forces equal the host's f32
//! run bit for bit.
//!
//! Needs the firmware binary and QEMU: `firmware/check.sh` builds the binary and runs this
//! test with `SLIDERCRANK_PIL_ELF` set to it (so it runs in `make test`); without the
//! variable they print why they did not run and pass.

use std::path::PathBuf;
use std::time::Instant;

use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::pil::config_hash;
use slidercrank_sim::closed_loop::{run_closed_loop, ClosedLoopConfig, Unobserved, VelocitySource};
use slidercrank_sim::pil::{
    spawn_qemu, LocalTarget, PilError, SerialTarget, TargetController, QEMU_INSTRUCTIONS_PER_TICK,
};

type Cfg = HybridConfig<f32, TUNED_NI, TUNED_NW>;

/// The run's length, s: `SLIDERCRANK_PIL_SECONDS` (default 10).
fn seconds() -> f64 {
    std::env::var("SLIDERCRANK_PIL_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0)
}

/// The scenario: the paper's reference at 1 kHz; the plant's true velocities passed to the
/// controller are ignored by the target (it runs its own observer).
fn scenario() -> ClosedLoopConfig {
    let mut cfg = ClosedLoopConfig::paper();
    cfg.t_final = seconds();
    cfg.velocity = VelocitySource::True;
    cfg
}

fn local() -> TargetController<LocalTarget<Hybrid<f32, TUNED_NI, TUNED_NW>>> {
    let cfg = Cfg::tuned();
    let ctrl = ObservedController::new(ObserverConfig::tuned(), Hybrid::new(cfg).unwrap()).unwrap();
    TargetController::new(LocalTarget { ctrl })
}

fn elf() -> Option<PathBuf> {
    match std::env::var_os("SLIDERCRANK_PIL_ELF") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            println!("SLIDERCRANK_PIL_ELF not set: QEMU test not run (firmware/check.sh runs it)");
            None
        }
    }
}

fn socket(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "slidercrank-pil-{}-{name}.sock",
        std::process::id()
    ))
}

#[test]
fn pil_forces_equal_the_host_f32_run_bit_for_bit() {
    let Some(elf) = elf() else { return };
    let cfg = scenario();
    let t0 = Instant::now();
    let mut host = local();
    let host_run = run_closed_loop(&mut Unobserved(&mut host), &cfg).unwrap();
    let t_host = t0.elapsed();
    assert!(host_run.status.is_completed(), "{}", host_run.status);

    let sock = socket("equal");
    let t0 = Instant::now();
    let (_qemu, stream) = spawn_qemu(&elf, &sock).unwrap();
    let target = SerialTarget::connect(
        stream,
        config_hash(&(Cfg::tuned(), ObserverConfig::<f32>::tuned())),
    )
    .unwrap();
    let mut pil = TargetController::new(target);
    let pil_run = run_closed_loop(&mut Unobserved(&mut pil), &cfg).unwrap();
    let t_pil = t0.elapsed();
    let _ = std::fs::remove_file(&sock);
    assert!(pil.error.is_none(), "{:?}", pil.error);
    assert!(pil_run.status.is_completed(), "{}", pil_run.status);
    let n = (cfg.t_final / cfg.dt).round() as usize;
    assert_eq!(pil_run.len(), n);
    assert_eq!(pil_run.len(), host_run.len());
    let mut differ = 0;
    for (k, (a, b)) in pil_run.samples.iter().zip(&host_run.samples).enumerate() {
        if a.force.to_bits() != b.force.to_bits() {
            if differ < 5 {
                println!("sample {k}: PIL {} host {}", a.force, b.force);
            }
            differ += 1;
        }
    }
    assert_eq!(differ, 0, "{differ} forces differ");
    let mut ticks = pil.ticks.clone();
    assert_eq!(ticks.len(), n);
    ticks.sort_unstable();
    let k = QEMU_INSTRUCTIONS_PER_TICK;
    println!(
        "PIL {} s at 1 kHz: {:.1} s wall (host f32 run {:.2} s); step cost under QEMU \
         (-icount shift=0, {k} instructions a tick): min {} median {} max {} instructions",
        cfg.t_final,
        t_pil.as_secs_f64(),
        t_host.as_secs_f64(),
        ticks[0] * k,
        ticks[ticks.len() / 2] * k,
        ticks[ticks.len() - 1] * k,
    );
    // Every step is counted (no zero: the count covers the whole step).
    assert!(ticks[0] > 0);
}

#[test]
fn pil_handshake_refuses_another_configuration() {
    let Some(elf) = elf() else { return };
    let mut changed = Cfg::tuned();
    changed.smc.kb += 1.0;
    let sock = socket("refuse");
    let (_qemu, stream) = spawn_qemu(&elf, &sock).unwrap();
    let r = SerialTarget::connect(
        stream,
        config_hash(&(changed, ObserverConfig::<f32>::tuned())),
    );
    let _ = std::fs::remove_file(&sock);
    match r {
        Err(PilError::ConfigMismatch { host, target }) => {
            assert_eq!(
                host,
                config_hash(&(changed, ObserverConfig::<f32>::tuned()))
            );
            assert_eq!(
                target,
                config_hash(&(Cfg::tuned(), ObserverConfig::<f32>::tuned()))
            );
        }
        Err(e) => panic!("expected a configuration mismatch, got {e}"),
        Ok(_) => panic!("a changed gain was accepted"),
    }
}

/// The runner's own f32 composition and a [`TargetController`] on the same f32 controller
/// driven as a `LoopController` (what Python's `Target.host()` runs) give the same forces bit
/// for bit, with the runner's observer start (`observer_qd0`), noise and a delay: the target
/// path is the simulator's f32 controller, only moved behind the protocol's interface.
#[test]
fn target_loop_equals_the_runners_f32_composition() {
    let mut cfg = ClosedLoopConfig::paper();
    cfg.t_final = 1.0;
    cfg.noise_std = [1e-5, 1e-5, 1e-5, 1e-6];
    cfg.delay = 1;
    cfg.observer_qd0 = [0.1, 0.0, 0.0, 0.01];
    let mut own =
        ObservedController::new(ObserverConfig::tuned(), Hybrid::new(Cfg::tuned()).unwrap())
            .unwrap();
    let a = run_closed_loop(&mut own, &cfg).unwrap();
    let mut target = local();
    let b = run_closed_loop(&mut target, &cfg).unwrap();
    assert!(a.status.is_completed() && b.status.is_completed());
    assert!(target.error.is_none());
    assert_eq!(a.len(), 1000);
    assert_eq!(target.ticks.len(), 1000);
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(x.force.to_bits(), y.force.to_bits(), "t = {}", x.t);
        assert!(y.q_hat[0].is_nan(), "the target reports no estimate");
    }
    // The forces are not trivially equal: the controller acts.
    assert!(a.samples.iter().any(|s| s.force.abs() > 1.0));
}
