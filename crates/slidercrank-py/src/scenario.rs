//! `Scenario`: the settings of one closed-loop run, parsed and validated once and then frozen.
//!
//! An object of this class holds the parsed Rust scenario ([`Scenario`] and its
//! [`MetricsConfig`]), so a run, a batch or a memory check takes it as it is, without parsing
//! again. It also keeps the plain native spec it was parsed from (to pickle it: a Dask worker
//! rebuilds it from that) and the keywords it was given (`to_dict`, `replace`, `repr`).
//! `slidercrank.Scenario` is the documented front: a Python subclass whose constructor takes
//! `simulate`'s keywords and turns the Python-level objects among them (controller configs,
//! sensor faults) into the native spec.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use slidercrank_sim::closed_loop::presets::Scenario;
use slidercrank_sim::metrics::MetricsConfig;

use crate::closed_loop::scenario;
use crate::errors::{Error, Result};

/// One closed-loop run's settings, parsed and validated once (frozen).
///
/// `Scenario(spec, keywords=None)`: `spec` is the native spec (a dict of plain values: the
/// controller's kind, preset, overrides and network blob, the run settings of the schema, the
/// mechanisms, the reference, the sensor faults as tuples, the window, the label), checked
/// exactly as a run checks it; `keywords` is what the caller gave (kept for `to_dict`).
/// `==` compares the parsed scenarios.
#[pyclass(frozen, subclass, name = "Scenario", module = "slidercrank._native")]
pub(crate) struct PyScenario {
    spec: Py<PyDict>,
    keywords: Py<PyDict>,
    /// The parsed scenario.
    pub(crate) parsed: Scenario,
    /// Its metrics window.
    pub(crate) metrics: MetricsConfig,
}

#[pymethods]
impl PyScenario {
    #[new]
    #[pyo3(signature = (spec, keywords=None))]
    fn new(spec: &Bound<'_, PyDict>, keywords: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let spec = spec.copy()?;
        let (parsed, metrics) = scenario(&spec)?;
        let keywords = match keywords {
            Some(k) => k.copy()?,
            None => spec.copy()?,
        };
        Ok(Self {
            spec: spec.unbind(),
            keywords: keywords.unbind(),
            parsed,
            metrics,
        })
    }

    /// The keywords the scenario was made with (a new dict; the settings left at their
    /// defaults are not in it).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.keywords.bind(py).copy()
    }

    /// The native spec the scenario was parsed from (a new dict of plain values).
    fn _spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.spec.bind(py).copy()
    }

    /// The label carried into the result.
    #[getter]
    fn label(&self) -> &str {
        &self.parsed.label
    }

    /// The controller kind.
    #[getter]
    fn controller(&self) -> &'static str {
        self.parsed.controller.kind.name()
    }

    /// The controller's preset.
    #[getter]
    fn preset(&self) -> &'static str {
        self.parsed.controller.preset.name()
    }

    /// The duration of the run, s.
    #[getter]
    fn t_final(&self) -> f64 {
        self.parsed.run.t_final
    }

    /// The controller's sample time, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.parsed.run.dt
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        match other.cast::<PyScenario>() {
            Ok(o) => {
                let o = o.get();
                self.parsed == o.parsed && self.metrics == o.metrics
            }
            Err(_) => false,
        }
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mut parts = Vec::new();
        for (k, v) in self.keywords.bind(py).iter() {
            parts.push(format!("{}={}", k.str()?, v.repr()?));
        }
        Ok(format!("Scenario({})", parts.join(", ")))
    }
}

/// The parsed scenario of one item of a list given to a native run or check: a [`PyScenario`]
/// as it is, or a spec dict parsed now. `what` names the list in a type error.
pub(crate) fn parsed_item(
    item: &Bound<'_, PyAny>,
    what: &str,
) -> Result<(Scenario, MetricsConfig)> {
    if let Ok(s) = item.cast::<PyScenario>() {
        let s = s.get();
        return Ok((s.parsed.clone(), s.metrics));
    }
    let d = item
        .cast::<PyDict>()
        .map_err(|_| Error::type_(what, "must be a Scenario or a dict"))?;
    scenario(d)
}

/// The parsed scenarios of a list (see [`parsed_item`]); `on_error` turns the error of item
/// `i` into the one raised.
pub(crate) fn parsed_list<E>(
    list: &Bound<'_, PyList>,
    on_error: impl Fn(usize, Error) -> E,
) -> core::result::Result<Vec<(Scenario, MetricsConfig)>, E> {
    let mut out = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        out.push(parsed_item(&item, "scenario").map_err(|e| on_error(i, e))?);
    }
    Ok(out)
}

/// Adds the class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    Ok(())
}
