//! Bindings of the closed-loop runner: one scenario or a batch run in parallel.
//!
//! A scenario is a dict of plain values (built by `python/slidercrank/simulate.py`, which is
//! the documented front): every key is checked here and an error names the key. The runs
//! happen with the GIL released (`py.detach`); a batch runs on rayon's thread pool.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyList, PyString};
use slidercrank_control::model::Params;
use slidercrank_control::reference::Reference;
use slidercrank_sim::closed_loop::network::{check_hybrid_network, SrwnnWeights};
use slidercrank_sim::closed_loop::presets::{
    run_batch, ControllerKind, ControllerSpec, Preset, Scenario,
};
use slidercrank_sim::closed_loop::schema::{self, Setting, SettingType};
use slidercrank_sim::closed_loop::{
    ClosedLoopConfig, ClosedLoopError, ClosedLoopRun, Held, RunStatus, Sample, VelocitySource,
};
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

use crate::arrays::{finite, positive, read_array, rows_to_py, vec_to_py1};
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;
use crate::network::{srwnn_of_weights, weights_of_blob};
use crate::reference::extract_reference;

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
    "reference",
    "friction",
    "coulomb",
    "coulomb_band",
    "load_torque",
    "disturbance_force",
    "network",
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
            ClosedLoopError::Reference(r) => Error::value("reference", format!("is invalid: {r}")),
            ClosedLoopError::OutOfMemory(_) => Error::Memory(e.to_string()),
            ClosedLoopError::Length { .. }
            | ClosedLoopError::TooManySamples(_)
            | ClosedLoopError::NetworkInputs { .. }
            | ClosedLoopError::NetworkNodes { .. }
            | ClosedLoopError::NetworkLength { .. } => Error::Value(e.to_string()),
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

/// A held signal: a number for the whole run or one value per controller sample.
fn held(name: &str, obj: &Bound<'_, PyAny>, steps: usize) -> Result<Held> {
    let (shape, data) = read_array(name, obj)?;
    match shape.as_slice() {
        [] => Ok(Held::Constant(data[0])),
        [n] if *n == steps => Ok(Held::PerSample(data)),
        _ => Err(Error::value(
            name,
            format!(
                "must be a number or hold one value per controller sample ({steps}), got shape {}",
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

/// How a setting is named in messages: `observer wn`, `kb`.
fn spelled(key: &str) -> String {
    match key.strip_prefix("observer.") {
        Some(rest) => format!("observer {rest}"),
        None => key.to_owned(),
    }
}

/// Reads one setting's value by its schema type; errors name the setting.
fn setting_value(key: &str, s: &Setting, v: &Bound<'_, PyAny>) -> Result<f64> {
    let name = spelled(key);
    let is_bool = v.is_instance_of::<PyBool>() || v.get_type().name()? == "bool_";
    let x = match s.ty {
        SettingType::Bool => {
            if !is_bool {
                return Err(Error::type_(
                    &name,
                    format!("must be a bool, got {}", v.repr()?),
                ));
            }
            f64::from(u8::from(v.extract::<bool>()?))
        }
        SettingType::Float => {
            if is_bool || v.is_instance_of::<PyString>() {
                return Err(Error::type_(
                    &name,
                    format!("must be a number, got {}", v.repr()?),
                ));
            }
            let shown = v.repr()?;
            v.extract::<f64>()
                .map_err(|_| Error::type_(&name, format!("must be a number, got {shown}")))?
        }
        SettingType::Choice(choices) => {
            let choice: String = v.extract().map_err(|_| {
                Error::type_(
                    &name,
                    format!("must be one of {}, got {}", choices.join(", "), v),
                )
            })?;
            match choices.iter().position(|c| *c == choice) {
                Some(i) => i as f64,
                None => {
                    return Err(Error::value(
                        &name,
                        format!("must be one of {}, got {choice:?}", choices.join(", ")),
                    ))
                }
            }
        }
    };
    s.check(x)
        .map_err(|why| Error::value(&name, format!("{why}, got {x}")))?;
    Ok(x)
}

/// Reads a dict of settings of `kind` (observer ones prefixed `observer.`) against the schema:
/// an unknown name is a ValueError listing the valid ones, a wrong type a TypeError and a value
/// out of range a ValueError, each naming the setting as spelled.
fn parse_overrides(kind: ControllerKind, o: &Bound<'_, PyAny>) -> Result<Vec<(String, f64)>> {
    let o = o
        .cast::<PyDict>()
        .map_err(|_| Error::type_("overrides", "must be a dict of name: value"))?;
    let mut out = Vec::with_capacity(o.len());
    for (k, v) in o.iter() {
        let k: String = k
            .extract()
            .map_err(|_| Error::type_("overrides", "keys must be strings"))?;
        let Some(s) = schema::find(kind, &k) else {
            let (owner, names): (String, Vec<&str>) = match k.strip_prefix("observer.") {
                Some(_) => (
                    "the observer".to_owned(),
                    schema::OBSERVER_SETTINGS.iter().map(|s| s.name).collect(),
                ),
                None => (
                    kind.name().to_owned(),
                    schema::settings(kind).iter().map(|s| s.name).collect(),
                ),
            };
            return Err(Error::value(
                &spelled(&k),
                format!("is not a setting of {owner} (valid: {})", names.join(", ")),
            ));
        };
        out.push((k.clone(), setting_value(&k, s, &v)?));
    }
    Ok(out)
}

/// Reads the hybrid's network (the bytes of `SRWNN.to_bytes`) and checks it against the
/// controller: only the hybrid has one, and its sizes must fit the preset's input spec.
fn parse_network(
    kind: ControllerKind,
    preset: Preset,
    v: &Bound<'_, PyAny>,
) -> Result<SrwnnWeights> {
    let bytes = v.cast::<PyBytes>().map_err(|_| {
        Error::type_(
            "network",
            format!(
                "must be an SRWNN's weight blob (bytes), got {}",
                v.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ),
        )
    })?;
    if kind != ControllerKind::Hybrid {
        return Err(Error::value(
            "network",
            format!(
                "is a setting of the hybrid controller only, not of {}",
                kind.name()
            ),
        ));
    }
    let net = weights_of_blob("network", bytes.as_bytes())?;
    check_hybrid_network(preset, &net)?;
    Ok(net)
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
    let overrides = match get(d, "overrides")? {
        Some(o) => parse_overrides(kind, &o)?,
        None => Vec::new(),
    };
    let network = match get(d, "network")? {
        Some(v) => Some(parse_network(kind, preset, &v)?),
        None => None,
    };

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
    if run.t_final / run.dt > slidercrank_sim::closed_loop::MAX_SAMPLES as f64 {
        return Err(ClosedLoopError::TooManySamples(run.steps()).into());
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
    if let Some(v) = get(d, "reference")? {
        run.reference = extract_reference("reference", &v)?;
    }
    if let Some(x) = get_f64(d, "friction")? {
        run.plant_config.friction_viscous = nonneg("friction", x)?;
    }
    if let Some(x) = get_f64(d, "coulomb")? {
        run.plant_config.friction_coulomb = nonneg("coulomb", x)?;
    }
    if let Some(x) = get_f64(d, "coulomb_band")? {
        run.plant_config.coulomb_band = positive("coulomb_band", x)?;
    }
    let steps = run.steps();
    if let Some(v) = get(d, "load_torque")? {
        run.load_torque = held("load_torque", &v, steps)?;
    }
    if let Some(v) = get(d, "disturbance_force")? {
        run.disturbance_force = held("disturbance_force", &v, steps)?;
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
    let mut mcfg = MetricsConfig::for_run(run.t_final, run.reference.peak_speed());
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
    let label = get_str(d, "label", "")?;
    run.validate()?;
    Ok((
        Scenario {
            label,
            controller: ControllerSpec {
                kind,
                preset,
                overrides,
                network,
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
    // The columns are reserved fallibly: a record that fit may still leave no room for its
    // arrays, which is a MemoryError, not an abort.
    let reserve = |len: usize| -> Result<Vec<f64>> {
        let mut v = Vec::new();
        v.try_reserve_exact(len).map_err(|_| {
            Error::Memory(format!(
                "the arrays of a run of {n} samples could not be allocated"
            ))
        })?;
        Ok(v)
    };
    let col = |f: fn(&Sample) -> f64| -> Result<Vec<f64>> {
        let mut v = reserve(n)?;
        v.extend(run.samples.iter().map(f));
        Ok(v)
    };
    let rows = |f: fn(&Sample) -> [f64; 4]| -> Result<Vec<f64>> {
        let mut v = reserve(4 * n)?;
        v.extend(run.samples.iter().flat_map(f));
        Ok(v)
    };
    let d = PyDict::new(py);
    d.set_item("controller", s.controller.kind.name())?;
    d.set_item("preset", s.controller.preset.name())?;
    d.set_item("label", s.label.as_str())?;
    d.set_item("status", status_str(&run.status))?;
    d.set_item("message", run.status.to_string())?;
    d.set_item("completed", run.status.is_completed())?;
    d.set_item("dt", run.dt)?;
    d.set_item("t", vec_to_py1(py, col(|s| s.t)?))?;
    d.set_item("q", rows_to_py(py, n, 4, rows(|s| s.q)?)?)?;
    d.set_item("qd", rows_to_py(py, n, 4, rows(|s| s.qd)?)?)?;
    d.set_item("q_meas", rows_to_py(py, n, 4, rows(|s| s.q_meas)?)?)?;
    d.set_item("q_hat", rows_to_py(py, n, 4, rows(|s| s.q_hat)?)?)?;
    d.set_item("qd_hat", rows_to_py(py, n, 4, rows(|s| s.qd_hat)?)?)?;
    d.set_item("a_d", vec_to_py1(py, col(|s| s.a_d)?))?;
    d.set_item("da_d", vec_to_py1(py, col(|s| s.da_d)?))?;
    d.set_item("theta1_d", vec_to_py1(py, col(|s| s.theta1_d)?))?;
    d.set_item("e4", vec_to_py1(py, col(|s| s.e4)?))?;
    d.set_item("s4", vec_to_py1(py, col(|s| s.s4)?))?;
    d.set_item("u_smc", vec_to_py1(py, col(|s| s.u_smc)?))?;
    d.set_item("u_nn", vec_to_py1(py, col(|s| s.u_nn)?))?;
    d.set_item("force", vec_to_py1(py, col(|s| s.force)?))?;
    d.set_item("load_torque", vec_to_py1(py, col(|s| s.load_torque)?))?;
    d.set_item(
        "disturbance_force",
        vec_to_py1(py, col(|s| s.disturbance_force)?),
    )?;
    d.set_item("weight_norm", vec_to_py1(py, col(|s| s.weight_norm)?))?;
    d.set_item(
        "saturated",
        vec_to_py1(py, col(|s| f64::from(u8::from(s.saturated)))?),
    )?;
    d.set_item("fault", vec_to_py1(py, col(|s| f64::from(s.fault))?))?;
    d.set_item("rhs_evals", run.stats.rhs_evals)?;
    match &run.final_network {
        Some(w) => d.set_item("final_network", Bound::new(py, srwnn_of_weights(w)?)?)?,
        None => d.set_item("final_network", py.None())?,
    }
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
    // The whole batch is held at once: its records and, after, their arrays (36 columns of
    // f64 per sample). A batch beyond the machine's memory is a MemoryError before any run.
    let per_sample = size_of::<Sample>() + 36 * size_of::<f64>();
    let bytes = parsed
        .iter()
        .map(|(s, _)| s.run.steps().saturating_mul(per_sample))
        .fold(0usize, usize::saturating_add);
    slidercrank_sim::plant::check_memory(bytes).map_err(|b| {
        Error::Memory(format!(
            "the runs need {:.2} GB of record and arrays, more than this machine can give",
            b as f64 / 1e9
        ))
    })?;
    let specs: Vec<Scenario> = parsed.iter().map(|(s, _)| s.clone()).collect();
    let results = py.detach(|| run_batch(&specs));
    let out = PyList::empty(py);
    for ((s, mcfg), r) in parsed.iter().zip(results) {
        let run = r?;
        out.append(run_to_dict(py, s, run, mcfg)?)?;
    }
    Ok(out)
}

fn setting_dict<'py>(py: Python<'py>, s: &Setting) -> Result<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", s.name)?;
    d.set_item("unit", s.unit)?;
    d.set_item("doc", s.doc)?;
    let (ty, choices): (&str, Vec<&str>) = match s.ty {
        SettingType::Float => ("float", Vec::new()),
        SettingType::Bool => ("bool", Vec::new()),
        SettingType::Choice(c) => ("choice", c.to_vec()),
    };
    d.set_item("type", ty)?;
    d.set_item("choices", choices)?;
    // The tuner's search range (`slidercrank.tune`): (low, high, log) or None.
    d.set_item("search", s.search.map(|r| (r.low, r.high, r.log)))?;
    Ok(d)
}

/// The schema of every setting, from the Rust tables: `{"controllers": {kind: [setting,
/// ...]}, "observer": [setting, ...], "presets": [...]}`, each setting a dict `name`, `unit`,
/// `doc`, `type` (`float`, `bool`, `choice`), `choices` and `search` (the tuner's range
/// `(low, high, log)`, or None).
#[pyfunction]
fn closed_loop_schema(py: Python<'_>) -> Result<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let kinds = PyDict::new(py);
    for k in ControllerKind::ALL {
        let list = PyList::empty(py);
        for s in schema::settings(k) {
            list.append(setting_dict(py, s)?)?;
        }
        kinds.set_item(k.name(), list)?;
    }
    d.set_item("controllers", kinds)?;
    let obs = PyList::empty(py);
    for s in schema::OBSERVER_SETTINGS {
        obs.append(setting_dict(py, s)?)?;
    }
    d.set_item("observer", obs)?;
    d.set_item("presets", vec![Preset::Paper.name(), Preset::Tuned.name()])?;
    Ok(d)
}

/// Parses one scenario dict exactly as a run would, without running it: raises the
/// ValueError/TypeError the run would raise (the front calls it so that a bad argument is
/// reported before any work).
#[pyfunction]
fn closed_loop_parse(scenario_dict: &Bound<'_, PyDict>) -> Result<()> {
    scenario(scenario_dict)?;
    Ok(())
}

/// Checks a dict of settings of the controller `kind` (observer ones prefixed `observer.`)
/// exactly as a run would; raises ValueError/TypeError naming the setting. `network` (the
/// bytes of `SRWNN.to_bytes`) is checked too: against the input spec of `preset` when one is
/// given, else only as a blob (the preset, and so the input spec, is known at run time).
#[pyfunction]
#[pyo3(signature = (kind, settings, *, preset=None, network=None))]
fn closed_loop_check(
    kind: &str,
    settings: &Bound<'_, PyAny>,
    preset: Option<&str>,
    network: Option<&Bound<'_, PyAny>>,
) -> Result<()> {
    let kind = ControllerKind::parse(kind).map_err(|_| {
        let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        Error::value(
            "controller",
            format!("must be one of {}, got {kind:?}", names.join(", ")),
        )
    })?;
    parse_overrides(kind, settings)?;
    let preset = preset
        .map(|p| {
            Preset::parse(p).map_err(|_| {
                Error::value("preset", format!("must be 'paper' or 'tuned', got {p:?}"))
            })
        })
        .transpose()?;
    if let Some(v) = network.filter(|v| !v.is_none()) {
        match preset {
            Some(p) => {
                parse_network(kind, p, v)?;
            }
            None => {
                // Without a preset: everything but the input count (both presets are tried).
                let ok = [Preset::Tuned, Preset::Paper]
                    .into_iter()
                    .map(|p| parse_network(kind, p, v))
                    .find(|r| r.is_ok());
                if ok.is_none() {
                    parse_network(kind, Preset::Tuned, v)?;
                }
            }
        }
    }
    Ok(())
}

/// The defaults of a run, from Rust: `t_final`, `dt` (s), `rtol`, `atol`, `coulomb_band`
/// (rad/s), `max_samples`, and the rule of the metrics window (`window_rule`, text).
#[pyfunction]
fn closed_loop_defaults(py: Python<'_>) -> Result<Bound<'_, PyDict>> {
    let c = ClosedLoopConfig::paper();
    let d = PyDict::new(py);
    d.set_item("t_final", c.t_final)?;
    d.set_item("dt", c.dt)?;
    d.set_item("rtol", c.plant_config.rtol)?;
    d.set_item("atol", c.plant_config.atol)?;
    d.set_item("coulomb_band", c.plant_config.coulomb_band)?;
    d.set_item("max_samples", slidercrank_sim::closed_loop::MAX_SAMPLES)?;
    let w = MetricsConfig::for_run(c.t_final, 1.0);
    d.set_item("window", (w.t_start, w.t_end))?;
    d.set_item("observer_after", w.observer_after)?;
    d.set_item(
        "window_rule",
        "(min(2.5, t_final / 4), t_final); observer error after min(0.5, t_final / 20)",
    )?;
    Ok(d)
}

/// Adds this part's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(closed_loop_batch, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_schema, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_check, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_parse, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_defaults, m)?)?;
    Ok(())
}
