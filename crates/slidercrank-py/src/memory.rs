//! The memory a batch of closed-loop runs needs, checked as a whole before any run
//! (`simulate_many`, `sweep`): each run checks its own record, but a batch keeps every run's
//! record and arrays at once.

use pyo3::prelude::*;
use pyo3::types::PyList;
use slidercrank_sim::closed_loop::Sample;

use crate::errors::{Error, Result};
use crate::scenario::parsed_list;

/// Bytes one kept sample costs in this process: the record while the run lasts plus its 36
/// `f64` columns of arrays after (the same estimate as `closed_loop_batch`).
const KEPT_BYTES_PER_SAMPLE: usize = size_of::<Sample>() + 36 * size_of::<f64>();
/// Bytes one sample costs here when the run happens elsewhere (an executor's worker): the
/// arrays, twice (the transported copy and the result built from it).
const REMOTE_BYTES_PER_SAMPLE: usize = 2 * 36 * size_of::<f64>();

/// Raises `MemoryError` if keeping the runs of `scenarios` (groups of `group` runs held at once
/// when `group` is given, e.g. metrics-only chunks; every run otherwise) needs more memory than
/// this process may still take (`remote`: the runs happen on an executor's workers, only their
/// arrays come back). Returns the bytes needed. Bad scenarios raise as in a run.
#[pyfunction]
#[pyo3(signature = (scenarios, *, group=None, remote=false))]
fn closed_loop_batch_memory(
    scenarios: &Bound<'_, PyList>,
    group: Option<usize>,
    remote: bool,
) -> Result<usize> {
    let per_sample = if remote {
        REMOTE_BYTES_PER_SAMPLE
    } else {
        KEPT_BYTES_PER_SAMPLE
    };
    let sizes: Vec<usize> = parsed_list(scenarios, |_, e| e)?
        .iter()
        .map(|(s, _)| s.run.steps().saturating_mul(per_sample))
        .collect();
    let need = match group {
        Some(g) if g > 0 => sizes
            .chunks(g)
            .map(|c| c.iter().fold(0usize, |a, &b| a.saturating_add(b)))
            .max()
            .unwrap_or(0),
        _ => sizes.iter().fold(0usize, |a, &b| a.saturating_add(b)),
    };
    if let Some(avail) = slidercrank_sim::plant::available_memory() {
        if need as u64 > avail {
            return Err(Error::Memory(format!(
                "the batch of {} runs needs {:.2} GB of records and arrays at once, more than \
                 the {:.2} GB this process may still take (the memory left under its cgroup's \
                 limit or the machine's); run it in chunks with keep_results=False (sweep), \
                 on an executor, or with shorter runs",
                sizes.len(),
                need as f64 / 1e9,
                avail as f64 / 1e9
            )));
        }
    }
    Ok(need)
}

/// Adds this part's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(closed_loop_batch_memory, m)?)?;
    Ok(())
}
