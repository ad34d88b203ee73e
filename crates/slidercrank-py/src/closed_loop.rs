//! Bindings of the closed-loop runner: one scenario or a batch run in parallel.
//!
//! A scenario is a dict of plain values (built by `python/slidercrank/simulate.py`, which is
//! the documented front): every key is checked here and an error names the key. The runs
//! happen with the GIL released (`py.detach`); a batch runs on rayon's thread pool.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyInt, PyList, PyString};
use slidercrank_control::model::Params;
use slidercrank_control::reference::Reference;
use slidercrank_sim::closed_loop::network::{check_hybrid_network, SrwnnWeights};
use slidercrank_sim::closed_loop::presets::{
    preset_values, run_batch_until, settings_of_kind, ControllerKind, ControllerSpec, Preset,
    Scenario,
};
use slidercrank_sim::closed_loop::schema::{
    self, Info, RunSetting, RunType, RunValue, SettingError, SettingType,
};
use slidercrank_sim::closed_loop::{
    Channel, ClosedLoopConfig, ClosedLoopError, ClosedLoopRun, FaultKind, Held, RunStatus, Sample,
    SensorFault,
};
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

use crate::arrays::{finite, read_array, rows_to_py, vec_to_py1};
use crate::batch::at_index;
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;
use crate::network::{srwnn_of_weights, weights_of_blob};
use crate::reference::extract_reference;
use crate::scenario::parsed_list;

/// The keys of a scenario dict that are not run settings: the controller, the mechanisms,
/// the reference, the faults, the metrics window and the label. Every other key is a run
/// setting of [`schema::RUN`].
const STRUCTURAL: &[&str] = &[
    "controller",
    "preset",
    "overrides",
    "network",
    "plant",
    "nominal",
    "reference",
    "sensor_faults",
    "window",
    "observer_after",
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
    get(d, key)?.map(|v| number(key, &v)).transpose()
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

/// A number as a run setting takes it: not a bool, not a string (a string would otherwise
/// pass through NumPy as a number).
fn number(name: &str, v: &Bound<'_, PyAny>) -> Result<f64> {
    let shown = v.repr()?;
    if v.is_instance_of::<PyString>() || v.is_instance_of::<PyBytes>() {
        // `'10'` is not `10`: say so.
        return Err(Error::type_(
            name,
            format!("must be a number, got the string {shown}"),
        ));
    }
    if v.is_instance_of::<PyBool>() {
        return Err(Error::type_(name, format!("must be a number, got {shown}")));
    }
    v.extract::<f64>()
        .map_err(|_| Error::type_(name, format!("must be a number, got {shown}")))
}

/// Reads the value of the run setting `s` from a Python object (its kind: [`RunType`]).
pub(crate) fn run_value(s: &RunSetting, v: &Bound<'_, PyAny>) -> Result<RunValue> {
    let name = s.info.name;
    let no_text = |v: &Bound<'_, PyAny>| -> Result<()> {
        if v.is_instance_of::<PyString>() || v.is_instance_of::<PyBytes>() {
            return Err(Error::type_(
                name,
                format!("must be a number, got the string {}", v.repr()?),
            ));
        }
        Ok(())
    };
    Ok(match s.ty {
        RunType::Float => RunValue::Float(number(name, v)?),
        RunType::Switch => {
            if !v.is_instance_of::<PyBool>() {
                return Err(Error::type_(
                    name,
                    format!("must be a bool, got {}", v.repr()?),
                ));
            }
            RunValue::Switch(v.extract()?)
        }
        RunType::Count => {
            if v.is_instance_of::<PyBool>() || !v.is_instance_of::<PyInt>() {
                return Err(Error::type_(
                    name,
                    format!(
                        "must be an integer in [0, 2**64 - 1] (= {}), got {}",
                        u64::MAX,
                        v.repr()?
                    ),
                ));
            }
            // A negative or too large integer is of the wrong type for a u64 setting.
            RunValue::Count(v.extract::<u64>().map_err(|_| {
                Error::type_(
                    name,
                    format!(
                        "must be an integer in [0, 2**64 - 1] (= {}), got {}",
                        u64::MAX,
                        v.repr().map(|r| r.to_string()).unwrap_or_default()
                    ),
                )
            })?)
        }
        RunType::FloatOrFour | RunType::Four => {
            no_text(v)?;
            let (shape, data) = read_array(name, v)?;
            match (shape.as_slice(), data.as_slice()) {
                ([], [x]) if s.ty == RunType::FloatOrFour => RunValue::Four([*x; 4]),
                ([4], d) => RunValue::Four([d[0], d[1], d[2], d[3]]),
                _ => {
                    return Err(Error::value(
                        name,
                        format!(
                            "must be {}a sequence of 4 numbers, got shape {}",
                            if s.ty == RunType::FloatOrFour {
                                "a number or "
                            } else {
                                ""
                            },
                            crate::arrays::shape_str(&shape)
                        ),
                    ))
                }
            }
        }
        RunType::Held => {
            no_text(v)?;
            let (shape, data) = read_array(name, v)?;
            match shape.as_slice() {
                [] => RunValue::Held(Held::Constant(data[0])),
                [_] => RunValue::Held(Held::PerSample(data)),
                _ => {
                    return Err(Error::value(
                        name,
                        format!(
                            "must be a number or one value per controller sample, got shape {}",
                            crate::arrays::shape_str(&shape)
                        ),
                    ))
                }
            }
        }
    })
}

/// What a bad run value is called in a message: the number, or the array's shape.
pub(crate) fn shown(v: &RunValue) -> String {
    match v {
        RunValue::Float(x) => format!("{x}"),
        RunValue::Four(x) => format!("{x:?}"),
        RunValue::Held(Held::Constant(x)) => format!("{x}"),
        RunValue::Held(Held::PerSample(x)) => format!("an array of {} values", x.len()),
        RunValue::Count(n) => format!("{n}"),
        RunValue::Switch(b) => format!("{b}"),
    }
}

/// Reads one sensor fault: `(kind, channel, start, duration, value)`.
fn sensor_fault(i: usize, v: &Bound<'_, PyAny>) -> Result<SensorFault> {
    let name = format!("sensor_faults[{i}]");
    let (kind, channel, start, duration, value): (String, String, f64, f64, f64) =
        v.extract().map_err(|_| {
            Error::type_(
                &name,
                "must be a SensorFault (kind, channel, start, duration, value)",
            )
        })?;
    let kind = match kind.as_str() {
        "dropout" => FaultKind::Dropout,
        "dropout_nan" => FaultKind::DropoutNan,
        "freeze" => FaultKind::Freeze,
        "bias" => FaultKind::Bias(value),
        "drift" => FaultKind::Drift(value),
        "spike" => FaultKind::Spike(value),
        "zero" => FaultKind::Zero,
        "stuck" => FaultKind::Stuck(value),
        other => {
            return Err(Error::value(
                &name,
                format!(
                    "kind must be one of dropout, dropout_nan, freeze, bias, drift, spike, \
                     zero, stuck, got {other:?}"
                ),
            ))
        }
    };
    let channel = match channel.as_str() {
        "theta1" => Channel::Theta1,
        "a" => Channel::Slider,
        "both" => Channel::Both,
        other => {
            return Err(Error::value(
                &name,
                format!("channel must be 'theta1', 'a' or 'both', got {other:?}"),
            ))
        }
    };
    let f = SensorFault {
        kind,
        channel,
        start,
        duration,
    };
    f.validate()
        .map_err(|e| Error::value(&name, format!("is invalid: {e}")))?;
    Ok(f)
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
fn setting_value(key: &str, s: &Info, v: &Bound<'_, PyAny>) -> Result<f64> {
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
pub(crate) fn parse_overrides(
    kind: ControllerKind,
    o: &Bound<'_, PyAny>,
) -> Result<Vec<(String, f64)>> {
    let o = o
        .cast::<PyDict>()
        .map_err(|_| Error::type_("overrides", "must be a dict of name: value"))?;
    let mut out = Vec::with_capacity(o.len());
    for (k, v) in o.iter() {
        let k: String = k
            .extract()
            .map_err(|_| Error::type_("overrides", "keys must be strings"))?;
        let own = settings_of_kind(kind);
        let found = match k.strip_prefix("observer.") {
            Some(rest) => schema::find(schema::OBSERVER, rest).map(|s| &s.info),
            None => own.iter().copied().find(|i| i.name == k),
        };
        let Some(s) = found else {
            let (owner, names): (String, Vec<&str>) = match k.strip_prefix("observer.") {
                Some(_) => (
                    "the observer".to_owned(),
                    schema::infos(schema::OBSERVER).map(|s| s.name).collect(),
                ),
                None => (kind.name().to_owned(), own.iter().map(|s| s.name).collect()),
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
pub(crate) fn parse_network(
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
        if !STRUCTURAL.contains(&k.as_str()) && !schema::RUN.iter().any(|s| s.info.name == k) {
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
    // The run settings first, in the table's order (t_final before the tables whose length
    // it decides), each checked by its table entry.
    for setting in schema::RUN {
        let Some(v) = get(d, setting.info.name)? else {
            continue;
        };
        let value = run_value(setting, &v)?;
        let text = shown(&value);
        schema::apply_run(&mut run, setting.info.name, value).map_err(|e| match e {
            SettingError::Invalid(n, why) => Error::value(n, format!("{why}, got {text}")),
            SettingError::Unknown => Error::value(setting.info.name, "is not a run setting"),
        })?;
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
    if let Some(v) = get(d, "reference")? {
        run.reference = extract_reference("reference", &v)?;
    }
    if let Some(v) = get(d, "sensor_faults")? {
        let list = v
            .cast::<PyList>()
            .map_err(|_| Error::type_("sensor_faults", "must be a list of SensorFault"))?;
        for (i, f) in list.iter().enumerate() {
            run.sensor_faults.push(sensor_fault(i, &f)?);
        }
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
        RunStatus::Cancelled { .. } => "cancelled",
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
    d.set_item(
        "sensor_fault",
        vec_to_py1(py, col(|s| f64::from(u8::from(s.sensor_fault)))?),
    )?;
    d.set_item("rhs_evals", run.stats.rhs_evals)?;
    match &run.final_network {
        Some(w) => d.set_item("final_network", Bound::new(py, srwnn_of_weights(w)?)?)?,
        None => d.set_item("final_network", py.None())?,
    }
    let m = PyDict::new(py);
    for (k, v) in metrics.fields() {
        if k == "samples" || k == "faults" || k == "sensor_faults" {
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

/// Runs closed-loop scenarios (a list of `Scenario` objects, or of native spec dicts, see
/// `slidercrank.Scenario`) in parallel with the GIL released; returns one dict of NumPy
/// arrays and metrics per scenario, in order. A bad spec dict raises before anything runs
/// (`ValueError`/`TypeError` naming `scenarios[i]` and the key); a failure inside a run (a
/// preset that cannot be built) raises `ValueError` naming it.
#[pyfunction]
fn closed_loop_batch<'py>(
    py: Python<'py>,
    scenarios: &Bound<'py, PyList>,
) -> PyResult<Bound<'py, PyList>> {
    let parsed = parsed_list(scenarios, |i, e| at_index(py, i, e))?;
    // The whole batch is held at once: its records and, after, their arrays (37 columns of
    // f64 per sample). A batch beyond the machine's memory is a MemoryError before any run.
    let per_sample = size_of::<Sample>() + 37 * size_of::<f64>();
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
    let results = run_interruptible(py, &specs)?;
    let out = PyList::empty(py);
    for ((s, mcfg), r) in parsed.iter().zip(results) {
        let run = r.map_err(Error::from)?;
        out.append(run_to_dict(py, s, run, mcfg)?)?;
    }
    Ok(out)
}

/// Runs the batch with the GIL released, answering Ctrl-C: the runs go on a worker thread
/// while this (the main) thread checks Python's signals every 50 ms; a pending
/// `KeyboardInterrupt` (or any signal handler's exception) cancels every run within
/// [`CANCEL_CHECK_SAMPLES`](slidercrank_sim::closed_loop::CANCEL_CHECK_SAMPLES) samples and is
/// raised here, the results thrown away.
fn run_interruptible(
    py: Python<'_>,
    specs: &[Scenario],
) -> Result<Vec<core::result::Result<ClosedLoopRun, ClosedLoopError>>> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let cancel = AtomicBool::new(false);
    let mut raised: Option<PyErr> = None;
    let results = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| run_batch_until(specs, &|| cancel.load(Ordering::Relaxed)));
            while !worker.is_finished() {
                std::thread::sleep(std::time::Duration::from_millis(50));
                if raised.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        raised = Some(e);
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
            }
            worker.join()
        })
    });
    if let Some(e) = raised {
        return Err(Error::Python(e));
    }
    results.map_err(|_| Error::Runtime("a closed-loop run panicked".into()))
}

fn setting_dict<'py>(py: Python<'py>, s: &Info) -> Result<Bound<'py, PyDict>> {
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
    match s.search {
        Some(r) => d.set_item("search", (r.low, r.high, r.log))?,
        None => d.set_item("search", py.None())?,
    }
    Ok(d)
}

/// The schema of every setting, from the Rust tables: `{"controllers": {kind: [setting,
/// ...]}, "observer": [setting, ...], "run": [setting, ...], "presets": [...], "values":
/// {preset: {kind: {name: value}}}}`, each setting a dict `name`, `unit`, `doc`, `type`
/// (`float`, `bool`, `choice`), `choices` and `search` (`(low, high, log)` or `None`); a run
/// setting's `type` is its kind of value (`float`, `float_or_four`, `four`, `held`,
/// `count`, `switch`). `values` holds each preset's value of every setting (observer ones
/// prefixed `observer.`; a switch as 0/1, a choice as its index).
#[pyfunction]
fn closed_loop_schema(py: Python<'_>) -> Result<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let kinds = PyDict::new(py);
    for k in ControllerKind::ALL {
        let list = PyList::empty(py);
        for s in settings_of_kind(k) {
            list.append(setting_dict(py, s)?)?;
        }
        kinds.set_item(k.name(), list)?;
    }
    d.set_item("controllers", kinds)?;
    let obs = PyList::empty(py);
    for s in schema::infos(schema::OBSERVER) {
        obs.append(setting_dict(py, s)?)?;
    }
    d.set_item("observer", obs)?;
    let run = PyList::empty(py);
    for s in schema::RUN {
        let e = setting_dict(py, &s.info)?;
        let ty = match s.ty {
            RunType::Float => "float",
            RunType::FloatOrFour => "float_or_four",
            RunType::Four => "four",
            RunType::Held => "held",
            RunType::Count => "count",
            RunType::Switch => "switch",
        };
        e.set_item("type", ty)?;
        run.append(e)?;
    }
    d.set_item("run", run)?;
    d.set_item("presets", vec![Preset::Paper.name(), Preset::Tuned.name()])?;
    let values = PyDict::new(py);
    for p in [Preset::Paper, Preset::Tuned] {
        let per_kind = PyDict::new(py);
        for k in ControllerKind::ALL {
            let v = PyDict::new(py);
            for (n, x) in preset_values(k, p) {
                v.set_item(n, x)?;
            }
            per_kind.set_item(k.name(), v)?;
        }
        values.set_item(p.name(), per_kind)?;
    }
    d.set_item("values", values)?;
    Ok(d)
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

/// The defaults of a run, from Rust: every numeric run setting of [`schema::RUN`] that has a
/// default (`t_final`, `dt`, `rtol`, `atol`, `coulomb_band`, ...), `max_samples`, and the rule
/// of the metrics window (`window_rule`, text).
#[pyfunction]
fn closed_loop_defaults(py: Python<'_>) -> Result<Bound<'_, PyDict>> {
    let c = ClosedLoopConfig::paper();
    let d = PyDict::new(py);
    for s in schema::RUN {
        if let Some(RunValue::Float(x)) = (s.get)(&c) {
            d.set_item(s.info.name, x)?;
        }
    }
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
    m.add_function(wrap_pyfunction!(closed_loop_defaults, m)?)?;
    Ok(())
}
