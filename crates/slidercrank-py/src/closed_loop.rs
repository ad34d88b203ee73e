//! Bindings of the closed-loop runner: one scenario or a batch run in parallel.
//!
//! A scenario is a dict of plain values (built by `python/slidercrank/simulate.py`, which is
//! the documented front): every key is checked here and an error names the key. The runs
//! happen with the GIL released (`py.detach`); a batch runs on rayon's thread pool.

use std::collections::HashMap;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use slidercrank_control::model::Params;
use slidercrank_sim::closed_loop::presets::{
    override_names, run_batch, ControllerKind, ControllerSpec, Preset, Scenario, OBSERVER_OVERRIDES,
};
use slidercrank_sim::closed_loop::{
    ClosedLoopConfig, ClosedLoopError, ClosedLoopRun, RunStatus, Sample, VelocitySource,
};
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

use crate::arrays::{finite, positive, read_array, rows4, rows_to_py, vec_to_py1};
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;

/// The keys a scenario dict may have.
const KEYS: &[&str] = &[
    "controller",
    "preset",
    "overrides",
    "t_final",
    "dt",
    "plant",
    "nominal",
    "noise_std",
    "quant_rad",
    "quant_m",
    "force_limit",
    "seed",
    "true_velocity",
    "theta0",
    "omega0",
    "observer_qd0",
    "window",
    "observer_after",
    "rtol",
    "atol",
    "label",
];

impl From<ClosedLoopError> for Error {
    fn from(e: ClosedLoopError) -> Self {
        let name = e.argument().unwrap_or("scenario");
        match e {
            ClosedLoopError::Config(owner, c) => {
                let arg = c.argument().unwrap_or(owner);
                Error::value(arg, format!("is invalid for {owner}: {c}"))
            }
            ClosedLoopError::Plant(p) => Error::value(name, format!("is invalid: {p}")),
            other => Error::value(name, format!("is invalid: {other}")),
        }
    }
}

fn get<'py>(d: &Bound<'py, PyDict>, key: &str) -> Result<Option<Bound<'py, PyAny>>> {
    Ok(d.get_item(key)?.filter(|v| !v.is_none()))
}

fn get_f64(d: &Bound<'_, PyDict>, key: &str) -> Result<Option<f64>> {
    match get(d, key)? {
        None => Ok(None),
        Some(v) => {
            let x: f64 = v
                .extract()
                .map_err(|_| Error::type_(key, format!("must be a number, got {v}")))?;
            Ok(Some(x))
        }
    }
}

fn get_str(d: &Bound<'_, PyDict>, key: &str, default: &str) -> Result<String> {
    match get(d, key)? {
        None => Ok(default.to_owned()),
        Some(v) => v
            .extract::<String>()
            .map_err(|_| Error::type_(key, format!("must be a string, got {v}"))),
    }
}

fn nonneg(name: &str, x: f64) -> Result<f64> {
    finite(name, x)?;
    if x < 0.0 {
        return Err(Error::value(name, format!("must be >= 0, got {x}")));
    }
    Ok(x)
}

fn four(name: &str, obj: &Bound<'_, PyAny>, scalar_ok: bool) -> Result<[f64; 4]> {
    let (shape, data) = read_array(name, obj)?;
    match (shape.as_slice(), data.as_slice()) {
        ([], [x]) if scalar_ok => Ok([*x; 4]),
        ([4], d) => Ok([d[0], d[1], d[2], d[3]]),
        _ => Err(Error::value(
            name,
            format!(
                "must be {}a sequence of 4 numbers, got shape {}",
                if scalar_ok { "a number or " } else { "" },
                crate::arrays::shape_str(&shape)
            ),
        )),
    }
}

fn mech(d: &Bound<'_, PyDict>, key: &str) -> Result<Option<Params<f64>>> {
    match get(d, key)? {
        None => Ok(None),
        Some(v) => {
            let m: PyRef<'_, PySliderCrank> = v
                .extract()
                .map_err(|_| Error::type_(key, format!("must be a SliderCrank, got {v}")))?;
            Ok(Some(*m.inner.params()))
        }
    }
}

/// Reads one scenario dict.
pub(crate) fn scenario(d: &Bound<'_, PyDict>) -> Result<(Scenario, MetricsConfig)> {
    for k in d.keys() {
        let k: String = k
            .extract()
            .map_err(|_| Error::type_("scenario", "keys must be strings"))?;
        if !KEYS.contains(&k.as_str()) {
            return Err(Error::value(&k, "is not a known argument"));
        }
    }
    let kind_name = get_str(d, "controller", "hybrid")?;
    let kind = ControllerKind::parse(&kind_name).map_err(|_| {
        let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        Error::value(
            "controller",
            format!("must be one of {}, got {kind_name:?}", names.join(", ")),
        )
    })?;
    let preset_name = get_str(d, "preset", "tuned")?;
    let preset = Preset::parse(&preset_name).map_err(|_| {
        Error::value(
            "preset",
            format!("must be 'paper' or 'tuned', got {preset_name:?}"),
        )
    })?;
    let mut overrides = Vec::new();
    if let Some(o) = get(d, "overrides")? {
        let o = o
            .cast_into::<PyDict>()
            .map_err(|_| Error::type_("overrides", "must be a dict of name: number"))?;
        for (k, v) in o.iter() {
            let k: String = k
                .extract()
                .map_err(|_| Error::type_("overrides", "keys must be strings"))?;
            let ok = match k.strip_prefix("observer.") {
                Some(rest) => OBSERVER_OVERRIDES.contains(&rest),
                None => override_names(kind).contains(&k.as_str()),
            };
            if !ok {
                return Err(Error::value(
                    &k,
                    format!(
                        "is not a setting of {} (known: {}; observer.{})",
                        kind.name(),
                        override_names(kind).join(", "),
                        OBSERVER_OVERRIDES.join(", observer.")
                    ),
                ));
            }
            let x: f64 = if let Ok(b) = v.extract::<bool>() {
                f64::from(u8::from(b))
            } else {
                v.extract()
                    .map_err(|_| Error::type_(&k, format!("must be a number, got {v}")))?
            };
            finite(&k, x)?;
            overrides.push((k, x));
        }
    }

    let mut run = ClosedLoopConfig::paper();
    if let Some(x) = get_f64(d, "t_final")? {
        run.t_final = positive("t_final", x)?;
    }
    if let Some(x) = get_f64(d, "dt")? {
        run.dt = positive("dt", x)?;
    }
    if run.dt > run.t_final {
        return Err(Error::value("dt", "must not exceed t_final"));
    }
    if run.t_final / run.dt > 5e7 {
        return Err(Error::value("t_final", "gives more than 5e7 samples"));
    }
    let plant = mech(d, "plant")?.unwrap_or_else(Params::paper);
    run.plant_params = plant;
    let nominal = mech(d, "nominal")?.unwrap_or_else(Params::paper);
    if let Some(v) = get(d, "noise_std")? {
        run.noise_std = four("noise_std", &v, true)?;
        for s in run.noise_std {
            nonneg("noise_std", s)?;
        }
    }
    if let Some(x) = get_f64(d, "quant_rad")? {
        run.quant_rad = nonneg("quant_rad", x)?;
    }
    if let Some(x) = get_f64(d, "quant_m")? {
        run.quant_m = nonneg("quant_m", x)?;
    }
    if let Some(x) = get_f64(d, "force_limit")? {
        if x.is_nan() {
            return Err(Error::value("force_limit", "must not be NaN"));
        }
        // +inf: no limit at all, also not the preset's own (None would keep that).
        run.force_limit = if x == f64::INFINITY {
            Some(x)
        } else {
            Some(positive("force_limit", x)?)
        };
    }
    if let Some(v) = get(d, "seed")? {
        run.seed = v.extract::<u64>().map_err(|_| {
            Error::type_("seed", format!("must be a non-negative integer, got {v}"))
        })?;
    }
    if let Some(v) = get(d, "true_velocity")? {
        let b: bool = v
            .extract()
            .map_err(|_| Error::type_("true_velocity", format!("must be a bool, got {v}")))?;
        run.velocity = if b {
            VelocitySource::True
        } else {
            VelocitySource::Observer
        };
    }
    let theta0 = get_f64(d, "theta0")?
        .map(|x| finite("theta0", x))
        .transpose()?;
    let omega0 = get_f64(d, "omega0")?
        .map(|x| finite("omega0", x))
        .transpose()?;
    if theta0.is_some() || omega0.is_some() {
        let model = slidercrank_control::model::SliderCrank::new(plant)?;
        let (th, om) = run.reference.initial_state(&model);
        run.initial_state = Some((theta0.unwrap_or(th), omega0.unwrap_or(om)));
    }
    if let Some(v) = get(d, "observer_qd0")? {
        run.observer_qd0 = four("observer_qd0", &v, false)?;
    }
    if let Some(x) = get_f64(d, "rtol")? {
        run.plant_config.rtol = positive("rtol", x)?;
    }
    if let Some(x) = get_f64(d, "atol")? {
        run.plant_config.atol = nonneg("atol", x)?;
    }
    let mut mcfg = MetricsConfig::default();
    if let Some(v) = get(d, "window")? {
        let (t0, t1): (f64, f64) = v.extract().map_err(|_| {
            Error::type_(
                "window",
                format!("must be a pair (t_start, t_end), got {v}"),
            )
        })?;
        nonneg("window", t0)?;
        finite("window", t1)?;
        if t1 <= t0 {
            return Err(Error::value("window", "must have t_end > t_start"));
        }
        mcfg.t_start = t0;
        mcfg.t_end = t1;
    }
    if let Some(x) = get_f64(d, "observer_after")? {
        mcfg.observer_after = nonneg("observer_after", x)?;
    }
    mcfg.peak_speed = run.reference.amplitude * run.reference.omega;
    let label = get_str(d, "label", "")?;
    run.validate()?;
    Ok((
        Scenario {
            label,
            controller: ControllerSpec {
                kind,
                preset,
                overrides,
            },
            nominal,
            run,
        },
        mcfg,
    ))
}

fn status_str(s: &RunStatus) -> &'static str {
    match s {
        RunStatus::Completed => "completed",
        RunStatus::Diverged { .. } => "diverged",
        RunStatus::PlantFailed { .. } => "plant_failed",
    }
}

/// Converts a run (and its metrics) into a dict of NumPy arrays.
pub(crate) fn run_to_dict<'py>(
    py: Python<'py>,
    s: &Scenario,
    run: ClosedLoopRun,
    mcfg: &MetricsConfig,
) -> Result<Bound<'py, PyDict>> {
    let metrics = Metrics::of_run(&run, mcfg);
    let n = run.len();
    let d = PyDict::new(py);
    d.set_item("controller", s.controller.kind.name())?;
    d.set_item("preset", s.controller.preset.name())?;
    d.set_item("label", s.label.as_str())?;
    d.set_item("status", status_str(&run.status))?;
    d.set_item("message", run.status.to_string())?;
    d.set_item("completed", run.status.is_completed())?;
    d.set_item("dt", run.dt)?;
    let col = |f: fn(&Sample) -> f64| -> Vec<f64> { run.signal(f).collect() };
    d.set_item("t", vec_to_py1(py, col(|s| s.t)))?;
    d.set_item("q", rows_to_py(py, n, 4, rows4(&run.samples, |s| s.q))?)?;
    d.set_item("qd", rows_to_py(py, n, 4, rows4(&run.samples, |s| s.qd))?)?;
    d.set_item(
        "q_meas",
        rows_to_py(py, n, 4, rows4(&run.samples, |s| s.q_meas))?,
    )?;
    d.set_item(
        "q_hat",
        rows_to_py(py, n, 4, rows4(&run.samples, |s| s.q_hat))?,
    )?;
    d.set_item(
        "qd_hat",
        rows_to_py(py, n, 4, rows4(&run.samples, |s| s.qd_hat))?,
    )?;
    d.set_item("a_d", vec_to_py1(py, col(|s| s.a_d)))?;
    d.set_item("da_d", vec_to_py1(py, col(|s| s.da_d)))?;
    d.set_item("theta1_d", vec_to_py1(py, col(|s| s.theta1_d)))?;
    d.set_item("e4", vec_to_py1(py, col(|s| s.e4)))?;
    d.set_item("s4", vec_to_py1(py, col(|s| s.s4)))?;
    d.set_item("u_smc", vec_to_py1(py, col(|s| s.u_smc)))?;
    d.set_item("u_nn", vec_to_py1(py, col(|s| s.u_nn)))?;
    d.set_item("force", vec_to_py1(py, col(|s| s.force)))?;
    d.set_item("weight_norm", vec_to_py1(py, col(|s| s.weight_norm)))?;
    d.set_item(
        "saturated",
        vec_to_py1(py, col(|s| f64::from(u8::from(s.saturated)))),
    )?;
    d.set_item("fault", vec_to_py1(py, col(|s| f64::from(s.fault))))?;
    d.set_item("rhs_evals", run.stats.rhs_evals)?;
    let m = PyDict::new(py);
    for (k, v) in metrics.fields() {
        if k == "samples" || k == "faults" {
            m.set_item(k, v as u64)?;
        } else {
            m.set_item(k, v)?;
        }
    }
    m.set_item("window_start", mcfg.t_start)?;
    m.set_item("window_end", mcfg.t_end)?;
    d.set_item("metrics", m)?;
    Ok(d)
}

/// Runs closed-loop scenarios (a list of dicts, see `slidercrank.simulate`) in parallel with
/// the GIL released; returns one dict of NumPy arrays and metrics per scenario, in order.
/// A bad scenario raises before anything runs (`ValueError`/`TypeError` naming the key); a
/// failure inside a run (a preset that cannot be built) raises `ValueError` naming it.
#[pyfunction]
fn closed_loop_batch<'py>(
    py: Python<'py>,
    scenarios: &Bound<'py, PyList>,
) -> Result<Bound<'py, PyList>> {
    let mut parsed = Vec::with_capacity(scenarios.len());
    for (i, item) in scenarios.iter().enumerate() {
        let d = item
            .cast_into::<PyDict>()
            .map_err(|_| Error::type_("scenarios", format!("item {i} must be a dict")))?;
        parsed.push(scenario(&d)?);
    }
    let specs: Vec<Scenario> = parsed.iter().map(|(s, _)| s.clone()).collect();
    let results = py.detach(|| run_batch(&specs));
    let out = PyList::empty(py);
    for ((s, mcfg), r) in parsed.iter().zip(results) {
        let run = r?;
        out.append(run_to_dict(py, s, run, mcfg)?)?;
    }
    Ok(out)
}

/// The names of the controller kinds, presets and per-kind override names.
#[pyfunction]
fn closed_loop_options(py: Python<'_>) -> Result<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let kinds: HashMap<&str, Vec<&str>> = ControllerKind::ALL
        .iter()
        .map(|&k| (k.name(), override_names(k).to_vec()))
        .collect();
    d.set_item("controllers", kinds)?;
    d.set_item("presets", vec!["paper", "tuned"])?;
    d.set_item("observer", OBSERVER_OVERRIDES.to_vec())?;
    Ok(d)
}

/// Adds this part's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(closed_loop_batch, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_options, m)?)?;
    Ok(())
}
