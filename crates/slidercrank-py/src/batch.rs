//! Batches of closed loops for `slidercrank.batch.simulate_many`: parallel runs on rayon's
//! threads with the GIL released, progress, Ctrl-C and per-scenario failures.
//!
//! The scenarios are read with the same parser as one run (`closed_loop::scenario`); a bad one
//! raises before anything runs, its message starting with `scenarios[i]`. The runs then happen
//! on a rayon pool while the calling thread, without the GIL most of the time, receives each
//! finished run over a channel and turns it into Python objects at once: that conversion
//! overlaps the remaining runs instead of trailing them all. Between receipts it checks
//! Python's signals (Ctrl-C) and reports progress. A run that fails (a setting rejected when
//! its controller is built, a panic caught at the boundary) becomes an exception object at its
//! position in the returned list, so the other runs are kept.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use rayon::prelude::*;
use slidercrank_sim::closed_loop::presets::{run_scenario, Scenario};
use slidercrank_sim::closed_loop::{ClosedLoopError, ClosedLoopRun};
use slidercrank_sim::metrics::MetricsConfig;

use crate::closed_loop::run_to_dict;
use crate::errors::Error;
use crate::scenario::parsed_list;

/// How long the calling thread waits for a run without looking at Python's signals.
const POLL: Duration = Duration::from_millis(50);

/// One finished run, or why it has none.
type Outcome = core::result::Result<ClosedLoopRun, Failure>;

enum Failure {
    Run(ClosedLoopError),
    Panic(String),
}

/// Prefixes an error's message with the scenario's position (`scenarios[7]: dt must be ...`),
/// keeping its kind (`ValueError`, `TypeError`, ...).
pub(crate) fn at_index(py: Python<'_>, index: usize, e: Error) -> PyErr {
    let err = PyErr::from(e);
    let msg = format!("scenarios[{index}]: {}", err.value(py));
    let ty = err.get_type(py);
    match ty.call1((msg.clone(),)) {
        Ok(v) => PyErr::from_value(v),
        Err(_) => PyRuntimeError::new_err(msg),
    }
}

/// Reads a list of scenarios (`Scenario` objects as they are, spec dicts parsed now); errors
/// name `scenarios[first_index + i]`.
fn parse_all(
    py: Python<'_>,
    scenarios: &Bound<'_, PyList>,
    first_index: usize,
) -> PyResult<Vec<(Scenario, MetricsConfig)>> {
    parsed_list(scenarios, |i, e| at_index(py, first_index + i, e))
}

fn run_one(s: &Scenario) -> Outcome {
    match catch_unwind(AssertUnwindSafe(|| run_scenario(s))) {
        Ok(Ok(run)) => Ok(run),
        Ok(Err(e)) => Err(Failure::Run(e)),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".to_owned());
            Err(Failure::Panic(what))
        }
    }
}

/// Checks scenarios (`Scenario` objects or spec dicts) as a batch run would, without running them: raises the first bad
/// one's error, its message starting with `scenarios[first_index + i]`.
#[pyfunction]
#[pyo3(signature = (scenarios, first_index=0))]
fn closed_loop_batch_check(
    py: Python<'_>,
    scenarios: &Bound<'_, PyList>,
    first_index: usize,
) -> PyResult<()> {
    parse_all(py, scenarios, first_index).map(|_| ())
}

/// Runs closed-loop scenarios in parallel and returns, in their order, one dict per run (see
/// `closed_loop_batch`) or, for a run that failed, the exception it raised.
///
/// `threads`: size of a rayon pool made for this call (`None`: rayon's global pool, all
/// cores unless `RAYON_NUM_THREADS` says otherwise). `progress`: called from the calling
/// thread as `progress(k)` with the number of runs finished since its last call. Ctrl-C (or
/// any exception a signal handler raises) stops the batch: no further run starts, the ones in
/// flight finish, nothing is returned and the exception propagates.
#[pyfunction]
#[pyo3(signature = (scenarios, *, threads=None, progress=None, first_index=0))]
fn closed_loop_batch_run<'py>(
    py: Python<'py>,
    scenarios: &Bound<'py, PyList>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    first_index: usize,
) -> PyResult<Bound<'py, PyList>> {
    let parsed = parse_all(py, scenarios, first_index)?;
    let pool = match threads {
        None => None,
        Some(0) => {
            return Err(Error::value("threads", "must be at least 1, got 0").into());
        }
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| PyRuntimeError::new_err(format!("threads: no thread pool ({e})")))?,
        ),
    };
    let n = parsed.len();
    let cancel = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<(usize, Outcome)>();
    let mut slots: Vec<Option<Py<PyAny>>> = (0..n).map(|_| None).collect();

    let outcome: PyResult<()> = std::thread::scope(|scope| {
        let (parsed, cancel) = (&parsed, &cancel);
        let work = move || {
            (0..n).into_par_iter().for_each_with(tx, |tx, i| {
                if cancel.load(Ordering::Relaxed) {
                    return;
                }
                // The receiver is gone only when the caller stopped listening (an error).
                let _ = tx.send((i, run_one(&parsed[i].0)));
            });
        };
        let worker = match &pool {
            Some(p) => scope.spawn(move || p.install(work)),
            None => scope.spawn(work),
        };
        let mut rx = rx;
        let mut received = 0usize;
        let mut status: PyResult<()> = Ok(());
        while received < n {
            // Wait without the GIL, so the runs (and other Python threads) proceed.
            // (The receiver moves in and out: it may be used from one thread at a time.)
            let (back, got) = py.detach(move || {
                let got = rx.recv_timeout(POLL);
                (rx, got)
            });
            rx = back;
            let mut fresh = 0usize;
            let mut next = match got {
                Ok(item) => Some(item),
                Err(mpsc::RecvTimeoutError::Timeout) => None,
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            while let Some((i, out)) = next {
                received += 1;
                fresh += 1;
                if status.is_ok() {
                    let (s, mcfg) = &parsed[i];
                    let obj = match out {
                        Ok(run) => run_to_dict(py, s, run, mcfg).map(|d| d.into_any().unbind()),
                        Err(Failure::Run(e)) => {
                            Ok(PyErr::from(Error::from(e)).into_value(py).into_any())
                        }
                        Err(Failure::Panic(what)) => Ok(PyRuntimeError::new_err(format!(
                            "the run panicked (a bug, please report it): {what}"
                        ))
                        .into_value(py)
                        .into_any()),
                    };
                    match obj {
                        Ok(o) => slots[i] = Some(o),
                        Err(e) => status = Err(e.into()),
                    }
                }
                next = rx.try_recv().ok();
            }
            if status.is_ok() {
                status = py.check_signals();
            }
            if status.is_ok() && fresh > 0 {
                if let Some(cb) = &progress {
                    status = cb.call1((fresh,)).map(|_| ());
                }
            }
            if status.is_err() {
                // Stop: no new run starts; the loop drains the ones in flight.
                cancel.store(true, Ordering::Relaxed);
                break;
            }
        }
        // Wait for the workers (they only finish the runs already started).
        drop(rx);
        py.detach(move || {
            let _ = worker.join();
        });
        status
    });
    outcome?;
    let out = PyList::empty(py);
    for (i, slot) in slots.into_iter().enumerate() {
        match slot {
            Some(o) => out.append(o)?,
            None => {
                return Err(PyRuntimeError::new_err(format!(
                    "scenarios[{}]: the batch ended without its result",
                    first_index + i
                )))
            }
        }
    }
    Ok(out)
}

/// Adds this part's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(closed_loop_batch_run, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_batch_check, m)?)?;
    Ok(())
}
