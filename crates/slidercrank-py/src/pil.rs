//! Bindings of processor in the loop: one scenario whose controller runs on a target (the
//! firmware's `pil` binary under QEMU, a board on a serial port, or the same `f32` controller
//! in this process) while the closed-loop runner integrates the plant (`docs/pil.md`).
//!
//! The scenario dict is the one of `closed_loop_batch` (the same parser, so every run setting
//! works: references, disturbances, noise, sensor faults, `delay`). The target runs the
//! firmware's configuration, the tuned hybrid in `f32` behind the tuned observer; the host
//! expects the configuration the scenario describes and the handshake compares the two
//! hashes, so a scenario with another controller configuration is refused by a target built
//! from the tuned one (and would be accepted by a firmware built from it).
//!
//! `python/slidercrank/pil.py` is the documented front.

use std::sync::atomic::{AtomicBool, Ordering};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::model::Params;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::pil::config_hash;
use slidercrank_control::reference::ReferenceSample;
use slidercrank_sim::closed_loop::network::SrwnnWeights;
use slidercrank_sim::closed_loop::presets::{
    configure, ControllerKind, ControllerSpec, HybridPreset, Preset, Scenario,
};
use slidercrank_sim::closed_loop::{
    run_closed_loop_until, ClosedLoopRun, LoopController, LoopStep, VelocitySource,
};
use slidercrank_sim::nalgebra::Vector4;
use slidercrank_sim::pil::{
    spawn_qemu, LocalTarget, PilError, Qemu, SerialTarget, Target, TargetController,
};

use crate::closed_loop::{run_to_dict, scenario};
use crate::errors::{Error, Result};

pyo3::create_exception!(
    _native,
    TargetError,
    PyRuntimeError,
    "A processor-in-the-loop target failed: the link, the handshake (another protocol version \
     or controller configuration) or the target's replies."
);

/// The firmware's controller configuration: the tuned hybrid and observer in `f32`
/// (`firmware_config::<f32>()` of the firmware crate).
type FirmwareConfig = (HybridConfig<f32, TUNED_NI, TUNED_NW>, ObserverConfig<f32>);

fn firmware_config() -> FirmwareConfig {
    (HybridConfig::tuned(), ObserverConfig::tuned())
}

/// The configuration hash the host expects of the target for the scenario `s`, and the `f32`
/// configuration when it is the firmware's (the only one this host can build in `f32`).
/// A scenario whose controller is the firmware's (the tuned hybrid on the paper's mechanism,
/// with every setting at its tuned value) expects the firmware's hash; any other expects the
/// hash of its own description, which no firmware built from the tuned configuration has.
fn expected(s: &Scenario) -> Result<(u64, Option<FirmwareConfig>)> {
    if s.controller.kind == ControllerKind::Hybrid {
        let theirs = configure::<HybridPreset>(&s.controller, &s.nominal, s.run.force_limit)?;
        let tuned = ControllerSpec::new(ControllerKind::Hybrid, Preset::Tuned);
        let ours = configure::<HybridPreset>(&tuned, &Params::paper(), None)?;
        if theirs == ours {
            let fw = firmware_config();
            return Ok((config_hash(&fw), Some(fw)));
        }
        return Ok((config_hash(&theirs), None));
    }
    Ok((config_hash(&(&s.controller, &s.nominal)), None))
}

/// What a target's failure is called in a `TargetError`.
fn target_message(e: &PilError) -> String {
    match e {
        PilError::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            "the target did not answer (the link timed out or closed)".to_owned()
        }
        PilError::ConfigMismatch { .. } => format!(
            "the handshake's configuration hash differs: {e} (the target runs the firmware's \
             tuned f32 hybrid; run that controller, or build and flash a firmware from the \
             scenario's configuration)"
        ),
        other => other.to_string(),
    }
}

fn target_error(e: &PilError) -> Error {
    Error::Python(TargetError::new_err(target_message(e)))
}

/// The runner's view of a target: a [`TargetController`] that stops exchanging once `stop`
/// is set (Ctrl-C), so the rest of the run holds the last force without waiting on the link.
struct Stoppable<'a, T> {
    inner: TargetController<T>,
    stop: &'a AtomicBool,
}

impl<T: Target + Send> LoopController for Stoppable<'_, T> {
    fn has_observer(&self) -> bool {
        true
    }

    fn start(&mut self, q0: &Vector4<f64>, qd0: &Vector4<f64>) {
        self.inner.start(q0, qd0);
    }

    fn step(
        &mut self,
        q_measured: &Vector4<f64>,
        qd_true: Option<&Vector4<f64>>,
        reference: &ReferenceSample<f64>,
        dt: f64,
    ) -> LoopStep {
        if self.stop.load(Ordering::Relaxed) && self.inner.error.is_none() {
            self.inner.error = Some(PilError::Io(std::io::ErrorKind::Interrupted.into()));
        }
        self.inner.step(q_measured, qd_true, reference, dt)
    }

    fn network(&self) -> Option<SrwnnWeights> {
        None
    }
}

/// Runs the scenario's loop with `target` with the GIL released, answering Ctrl-C (which
/// also ends `qemu`, so that a read in flight returns); returns the run and the ticks.
fn run_on<T: Target + Send>(
    py: Python<'_>,
    target: T,
    s: &Scenario,
    qemu: Option<Qemu>,
) -> Result<(ClosedLoopRun, Vec<u32>)> {
    let mut cfg = s.run.clone();
    cfg.reference_params = Some(s.nominal);
    let stop = AtomicBool::new(false);
    let mut lp = Stoppable {
        inner: TargetController::new(target),
        stop: &stop,
    };
    let mut qemu = qemu;
    let mut raised: Option<PyErr> = None;
    let result = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope
                .spawn(|| run_closed_loop_until(&mut lp, &cfg, &|| stop.load(Ordering::Relaxed)));
            while !worker.is_finished() {
                std::thread::sleep(std::time::Duration::from_millis(50));
                if raised.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        raised = Some(e);
                        stop.store(true, Ordering::Relaxed);
                        qemu.take();
                    }
                }
            }
            worker.join()
        })
    });
    drop(qemu);
    if let Some(e) = raised {
        return Err(Error::Python(e));
    }
    let run =
        result.map_err(|_| Error::Runtime("a processor-in-the-loop run panicked".into()))??;
    if let Some(e) = &lp.inner.error {
        return Err(Error::Python(TargetError::new_err(format!(
            "at sample {} of {}: {}",
            lp.inner.ticks.len(),
            cfg.steps(),
            target_message(e)
        ))));
    }
    Ok((run, lp.inner.ticks))
}

/// Runs one closed-loop scenario (a dict as for `closed_loop_batch`) with its controller on a
/// target: `link` is `"qemu"` (the firmware ELF `elf` under QEMU, UART0 on the Unix socket
/// `socket`), `"fd"` (the byte stream of the open file descriptor `fd`, a serial port,
/// reopened through `/dev/fd`) or `"host"` (the firmware's `f32` controller in this process:
/// the reference a target run equals bit for bit). Returns the run's dict and the target's
/// cost of every step in SysTick ticks (0 for `"host"`). Raises `TargetError` when the link
/// or the handshake fails (the message says which), `ValueError` for `"host"` with a
/// controller other than the firmware's or for `true_velocity`.
#[pyfunction]
#[pyo3(signature = (scenario_dict, link, *, elf=None, socket=None, fd=None))]
fn pil_run<'py>(
    py: Python<'py>,
    scenario_dict: &Bound<'py, PyDict>,
    link: &str,
    elf: Option<std::path::PathBuf>,
    socket: Option<std::path::PathBuf>,
    fd: Option<i32>,
) -> Result<(Bound<'py, PyDict>, Vec<u32>)> {
    let (s, mcfg) = scenario(scenario_dict)?;
    if s.run.velocity == VelocitySource::True {
        return Err(Error::value(
            "true_velocity",
            "cannot be used with a target: the target runs its own observer on the measured \
             positions",
        ));
    }
    let (hash, fw) = expected(&s)?;
    let (run, ticks) = match link {
        "host" => {
            let Some((hybrid, observer)) = fw else {
                return Err(Error::value(
                    "controller",
                    "must be the firmware's (the tuned hybrid with its tuned settings on the \
                     paper's mechanism) for the host's f32 run",
                ));
            };
            let ctrl = ObservedController::new(
                observer,
                Hybrid::new(hybrid).map_err(|e| Error::Runtime(e.to_string()))?,
            )
            .map_err(|e| Error::Runtime(e.to_string()))?;
            run_on(py, LocalTarget { ctrl }, &s, None)?
        }
        "qemu" => {
            let (Some(elf), Some(sock)) = (elf, socket) else {
                return Err(Error::value("link", "'qemu' needs elf and socket"));
            };
            let (qemu, stream) = py
                .detach(|| spawn_qemu(&elf, &sock))
                .map_err(|e| target_error(&e))?;
            let target = py
                .detach(|| SerialTarget::connect(stream, hash))
                .map_err(|e| target_error(&e))?;
            let out = run_on(py, target, &s, Some(qemu));
            let _ = std::fs::remove_file(&sock);
            out?
        }
        "fd" => {
            let Some(fd) = fd else {
                return Err(Error::value("link", "'fd' needs fd"));
            };
            let file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .open(format!("/dev/fd/{fd}"))
                .map_err(|e| Error::value("fd", format!("{fd} cannot be opened: {e}")))?;
            let target = py
                .detach(|| SerialTarget::connect(file, hash))
                .map_err(|e| target_error(&e))?;
            run_on(py, target, &s, None)?
        }
        other => {
            return Err(Error::value(
                "link",
                format!("must be 'qemu', 'fd' or 'host', got {other:?}"),
            ))
        }
    };
    Ok((run_to_dict(py, &s, run, &mcfg)?, ticks))
}

/// The configuration hash of the firmware's controller (the one the `pil` binary reports in
/// its handshake).
#[pyfunction]
fn pil_firmware_hash() -> u64 {
    config_hash(&firmware_config())
}

/// Adds this part's functions and its exception to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("TargetError", m.py().get_type::<TargetError>())?;
    m.add_function(wrap_pyfunction!(pil_run, m)?)?;
    m.add_function(wrap_pyfunction!(pil_firmware_hash, m)?)?;
    Ok(())
}
