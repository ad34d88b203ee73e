//! Bindings of a closed loop taken apart: the controller (`Controller`: observer + controller,
//! the composition the simulator runs) and the true plant (`Plant`), each stepped one sample
//! at a time from Python.
//!
//! Nothing is rebuilt here: the controller is the simulator's own composition
//! ([`build_controller`] of the preset layer, the one `simulate` runs), its force goes
//! through the runner's actuator rule ([`actuate`]), the plant is the runner's plant started
//! and stepped by the runner's functions ([`initial_plant`], [`step_plant`]), and every
//! setting is read and checked by the run's table ([`schema::RUN`]). A loop of the two in
//! Python therefore computes the numbers `simulate` records, bit for bit.

use std::sync::{Mutex, MutexGuard};

use nalgebra::Vector4;
use numpy::{AllowTypeChange, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};
use slidercrank_control::control::Fault;
use slidercrank_control::model::SliderCrank;
use slidercrank_control::reference::{upper_branch_sample, Reference, ReferenceSample};
use slidercrank_sim::closed_loop::presets::{
    build_controller, BoxedLoop, ControllerKind, ControllerSpec, Preset,
};
use slidercrank_sim::closed_loop::schema::{self, SettingError};
use slidercrank_sim::closed_loop::{
    actuate, fault_code, initial_plant, step_plant, ClosedLoopConfig, LoopController,
};
use slidercrank_sim::plant::Plant;

use crate::arrays::{read_array, shape_str, to_py1};
use crate::closed_loop::{parse_network, parse_overrides, run_value, shown};
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;
use crate::network::srwnn_of_weights;
use crate::reference::{extract_reference, with_reference};

/// Sets the run setting `name` of `cfg` from a Python value, checked by its entry of
/// [`schema::RUN`] (the error names it as `simulate` does).
fn apply_run(cfg: &mut ClosedLoopConfig, name: &str, v: &Bound<'_, PyAny>) -> Result<()> {
    let Some(setting) = schema::RUN.iter().find(|s| s.info.name == name) else {
        return Err(Error::value(name, "is not a run setting"));
    };
    let value = run_value(setting, v)?;
    let text = shown(&value);
    schema::apply_run(cfg, name, value).map_err(|e| match e {
        SettingError::Invalid(n, why) => Error::value(n, format!("{why}, got {text}")),
        SettingError::Unknown => Error::value(name, "is not a run setting"),
    })
}

/// Applies the keyword settings `kw` (`None`: the run's default) to a default run.
fn run_config(py: Python<'_>, kw: &[(&str, Option<f64>)]) -> Result<ClosedLoopConfig> {
    let mut cfg = ClosedLoopConfig::paper();
    for (name, v) in kw {
        if let Some(x) = v {
            apply_run(&mut cfg, name, pyo3::types::PyFloat::new(py, *x).as_any())?;
        }
    }
    Ok(cfg)
}

/// Four positions (or velocities) of a measurement: any sequence or array of 4 numbers;
/// NaN and infinities are allowed (a faulty sensor's reading, which the observer handles).
fn four(name: &str, obj: &Bound<'_, PyAny>) -> Result<Vector4<f64>> {
    if obj.is_none() || obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(Error::type_(
            name,
            format!("must be a sequence of 4 numbers, got {}", obj.repr()?),
        ));
    }
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|e: PyErr| Error::type_(name, format!("must be a sequence of 4 numbers ({e})")))?;
    if arr.shape() != [4] {
        return Err(Error::value(
            name,
            format!(
                "must hold 4 numbers (theta1, theta2, theta3, a), got shape {}",
                shape_str(arr.shape())
            ),
        ));
    }
    let v: Vec<f64> = arr.as_array().iter().copied().collect();
    Ok(Vector4::new(v[0], v[1], v[2], v[3]))
}

/// Four finite numbers, or a ValueError/TypeError naming `name`.
fn four_finite(name: &str, obj: &Bound<'_, PyAny>) -> Result<Vector4<f64>> {
    let (shape, v) = read_array(name, obj)?;
    if shape != [4] {
        return Err(Error::value(
            name,
            format!("must hold 4 numbers, got shape {}", shape_str(&shape)),
        ));
    }
    Ok(Vector4::new(v[0], v[1], v[2], v[3]))
}

/// The name of a fault as the record's code has it (see [`fault_code`]).
fn fault_name(f: Fault) -> &'static str {
    match f {
        Fault::None => "none",
        Fault::NonFiniteInput => "non_finite_input",
        Fault::NonFiniteOutput => "non_finite_output",
        Fault::MeasurementRejected => "measurement_rejected",
    }
}

/// One sample of a `Controller`: the force to hold until the next sample and its parts, the
/// fault, the observer's estimate (all in SI units, the values `simulate` records).
///
/// Fields: `t` (s), `force`, `u_smc`, `u_nn` (N), `e4` (m), `s4` (m/s), `weight_norm`,
/// `saturated` (a limit clipped the force), `fault` (the record's code: 0 none, 1 non-finite
/// input, 2 non-finite output, 3 measurement rejected by the observer's gates),
/// `fault_name` (`"none"`, `"non_finite_input"`, `"non_finite_output"`,
/// `"measurement_rejected"`), `q_hat`, `qd_hat` (the observer's estimate, arrays of 4).
#[pyclass(name = "ControllerStep", module = "slidercrank._native", frozen)]
pub(crate) struct PyControllerStep {
    #[pyo3(get)]
    t: f64,
    #[pyo3(get)]
    force: f64,
    #[pyo3(get)]
    u_smc: f64,
    #[pyo3(get)]
    u_nn: f64,
    #[pyo3(get)]
    e4: f64,
    #[pyo3(get)]
    s4: f64,
    #[pyo3(get)]
    weight_norm: f64,
    #[pyo3(get)]
    saturated: bool,
    #[pyo3(get)]
    fault: u8,
    fault_name: &'static str,
    q_hat: [f64; 4],
    qd_hat: [f64; 4],
}

#[pymethods]
impl PyControllerStep {
    /// The fault's name (`"none"`, `"non_finite_input"`, `"non_finite_output"`,
    /// `"measurement_rejected"`).
    #[getter]
    fn fault_name(&self) -> &'static str {
        self.fault_name
    }

    /// The observer's position estimate (theta1, theta2, theta3, a), rad and m.
    #[getter]
    fn q_hat<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        to_py1(py, &self.q_hat)
    }

    /// The observer's velocity estimate, rad/s and m/s.
    #[getter]
    fn qd_hat<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        to_py1(py, &self.qd_hat)
    }

    fn __repr__(&self) -> String {
        format!(
            "ControllerStep(t={}, force={}, u_smc={}, u_nn={}, saturated={}, fault={:?})",
            self.t,
            self.force,
            self.u_smc,
            self.u_nn,
            if self.saturated { "True" } else { "False" },
            self.fault_name
        )
    }
}

/// What a `Controller` changes as it runs.
struct State {
    /// The composition (observer + controller).
    ctl: BoxedLoop,
    /// Whether the observer has been started (by `reset(q0)` or the first measurement).
    started: bool,
    /// The velocity estimate the observer starts from.
    qd0: Vector4<f64>,
    /// Samples since the last reset.
    k: u64,
    /// The force returned last (the actuator's hold for a non-finite output).
    last_force: f64,
}

/// The native controller behind `slidercrank.Controller` (which reads the controller spec
/// as `simulate` does and adds `as_iosys`): see that class for the documentation.
///
/// `Controller(kind, preset, overrides, network, dt=None, nominal=None, force_limit=None)`:
/// the kind and preset by name, the overrides a dict of settings (observer ones prefixed
/// `observer.`), the hybrid's network as an SRWNN weight blob or `None`.
#[pyclass(name = "Controller", module = "slidercrank._native", frozen, subclass)]
pub(crate) struct PyController {
    spec: ControllerSpec,
    nominal: SliderCrank<f64>,
    dt: f64,
    force_limit: Option<f64>,
    state: Mutex<State>,
}

impl PyController {
    fn lock(&self) -> MutexGuard<'_, State> {
        // The state is committed whole at the end of each call: a poisoned lock (which no
        // panic can cause here) still holds a consistent one.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn build(&self) -> Result<BoxedLoop> {
        Ok(build_controller(
            &self.spec,
            self.nominal.params(),
            self.force_limit,
        )?)
    }

    /// The reference sample at `t` of `reference` (a reference object, sampled on the
    /// nominal model as the runner does, or a triple `(a_d, da_d, dda_d)`).
    fn reference_sample(
        &self,
        reference: &Bound<'_, PyAny>,
        t: Option<f64>,
        k: u64,
    ) -> Result<ReferenceSample<f64>> {
        let m = &self.nominal;
        let sampled = with_reference(reference, |spec| match t {
            None => Err(Error::type_(
                "t",
                "must be given (a number, s) with a reference object",
            )),
            Some(t) if !t.is_finite() => Err(Error::value("t", format!("must be finite, got {t}"))),
            Some(t) => {
                spec.validate(m)
                    .map_err(|e| Error::value("reference_sample", format!("is invalid: {e}")))?;
                Ok(spec.sample(m, t))
            }
        });
        if let Some(r) = sampled {
            return r;
        }
        if reference.is_instance_of::<PyString>() || reference.is_instance_of::<PyDict>() {
            return Err(Error::type_(
                "reference_sample",
                "must be a reference (Sine, PointToPoint, MultiSine, SampledReference) or a \
                 triple (a_d, da_d, dda_d)",
            ));
        }
        let (shape, v) = read_array("reference_sample", reference).map_err(|e| match e {
            Error::Type(_) => Error::type_(
                "reference_sample",
                "must be a reference (Sine, PointToPoint, MultiSine, SampledReference) or a \
                 triple (a_d, da_d, dda_d)",
            ),
            other => other,
        })?;
        if shape != [3] {
            return Err(Error::value(
                "reference_sample",
                format!(
                    "must be a triple (a_d, da_d, dda_d) in m, m/s, m/s^2, got shape {}",
                    shape_str(&shape)
                ),
            ));
        }
        let stroke = m.stroke();
        if !(v[0] > 0.0 && v[0] < stroke) {
            return Err(Error::value(
                "reference_sample",
                format!(
                    "a_d must lie strictly inside the nominal stroke (0, {stroke}) m, got {}",
                    v[0]
                ),
            ));
        }
        let t = match t {
            Some(t) if !t.is_finite() => {
                return Err(Error::value("t", format!("must be finite, got {t}")))
            }
            Some(t) => t,
            None => k as f64 * self.dt,
        };
        Ok(upper_branch_sample(m, t, v[0], v[1], v[2]))
    }
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (kind, preset, overrides, network=None, dt=None, nominal=None,
        force_limit=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        kind: &str,
        preset: &str,
        overrides: &Bound<'_, PyAny>,
        network: Option<&Bound<'_, PyAny>>,
        dt: Option<f64>,
        nominal: Option<PyRef<'_, PySliderCrank>>,
        force_limit: Option<f64>,
    ) -> Result<Self> {
        let kind = ControllerKind::parse(kind).map_err(|_| {
            let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
            Error::value(
                "controller",
                format!("must be one of {}, got {kind:?}", names.join(", ")),
            )
        })?;
        let preset = Preset::parse(preset).map_err(|_| {
            Error::value(
                "preset",
                format!("must be 'paper' or 'tuned', got {preset:?}"),
            )
        })?;
        let overrides = parse_overrides(kind, overrides)?;
        let network = match network.filter(|v| !v.is_none()) {
            Some(v) => Some(parse_network(kind, preset, v)?),
            None => None,
        };
        // dt and the limit are read and checked by the run's table, as for `simulate`.
        let run = run_config(py, &[("dt", dt), ("force_limit", force_limit)])?;
        let nominal = nominal.map(|m| m.inner).unwrap_or_default();
        let spec = ControllerSpec {
            kind,
            preset,
            overrides,
            network,
        };
        let ctl = build_controller(&spec, nominal.params(), run.force_limit)?;
        Ok(PyController {
            spec,
            nominal,
            dt: run.dt,
            force_limit: run.force_limit,
            state: Mutex::new(State {
                ctl,
                started: false,
                qd0: Vector4::zeros(),
                k: 0,
                last_force: 0.0,
            }),
        })
    }

    /// One sample: the measured positions `measurement` (theta1, theta2, theta3, a; rad and m;
    /// NaN or infinite readings are the observer's to handle), the reference and the time.
    /// Returns a `ControllerStep`. With `commit=False` a copy of the controller runs the
    /// sample and the controller is left as it was. See `slidercrank.Controller.step`.
    #[pyo3(signature = (measurement, reference_sample, t=None, *, qd=None, commit=true))]
    fn step(
        &self,
        measurement: &Bound<'_, PyAny>,
        reference_sample: &Bound<'_, PyAny>,
        t: Option<f64>,
        qd: Option<&Bound<'_, PyAny>>,
        commit: bool,
    ) -> Result<PyControllerStep> {
        let q = four("measurement", measurement)?;
        let qd = qd
            .filter(|v| !v.is_none())
            .map(|v| four_finite("qd", v))
            .transpose()?;
        let mut guard = self.lock();
        let st = &mut *guard;
        let r = self.reference_sample(reference_sample, t, st.k)?;
        if !st.started && !q.iter().all(|v| v.is_finite()) {
            return Err(Error::value(
                "measurement",
                "must be finite at the first sample after a reset (the observer starts \
                 there); call reset(q0) with a sane reading first",
            ));
        }
        let mut copy;
        let ctl: &mut dyn LoopController = if commit {
            st.ctl.as_mut()
        } else {
            copy = st.ctl.boxed_clone().ok_or_else(|| {
                Error::Runtime("this controller cannot be copied for commit=False".into())
            })?;
            copy.as_mut()
        };
        if !st.started {
            // As the runner: the observer starts at the first measurement.
            ctl.start(&q, &st.qd0);
        }
        let step = ctl.step(&q, qd.as_ref(), &r, self.dt);
        let limit = self.force_limit.unwrap_or(f64::INFINITY);
        let (force, saturated, fault) = actuate(&step.out, st.last_force, limit);
        if commit {
            st.started = true;
            st.last_force = force;
            st.k += 1;
        }
        let arr = |v: &Vector4<f64>| [v[0], v[1], v[2], v[3]];
        Ok(PyControllerStep {
            t: r.t,
            force,
            u_smc: step.out.u_smc,
            u_nn: step.out.u_nn,
            e4: step.out.e4,
            s4: step.out.s4,
            weight_norm: step.out.weight_norm,
            saturated,
            fault: fault_code(fault),
            fault_name: fault_name(fault),
            q_hat: arr(&step.q_hat),
            qd_hat: arr(&step.qd_hat),
        })
    }

    /// Restarts the controller as it was built (the hybrid's adapted weights are dropped) and
    /// its clock at `t = 0`. With `q0` (4 positions) the observer starts there with the
    /// velocity estimate `qd0` (default zeros); without it, at the next measurement.
    #[pyo3(signature = (q0=None, qd0=None))]
    fn reset(&self, q0: Option<&Bound<'_, PyAny>>, qd0: Option<&Bound<'_, PyAny>>) -> Result<()> {
        let q0 = q0
            .filter(|v| !v.is_none())
            .map(|v| four_finite("q0", v))
            .transpose()?;
        let qd0 = match qd0.filter(|v| !v.is_none()) {
            Some(v) => four_finite("qd0", v)?,
            None => Vector4::zeros(),
        };
        let mut ctl = self.build()?;
        if let Some(q0) = &q0 {
            ctl.start(q0, &qd0);
        }
        let mut st = self.lock();
        *st = State {
            ctl,
            started: q0.is_some(),
            qd0,
            k: 0,
            last_force: 0.0,
        };
        Ok(())
    }

    /// The controller's SRWNN now (the hybrid's adapted weights and configuration, memory
    /// reset), or `None` for a controller without one.
    fn network(&self, py: Python<'_>) -> Result<Option<Py<PyAny>>> {
        let w = self.lock().ctl.network();
        match w {
            Some(w) => Ok(Some(
                Bound::new(py, srwnn_of_weights(&w)?)?.into_any().unbind(),
            )),
            None => Ok(None),
        }
    }

    /// The controller sample time, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// The controller kind (`"hybrid"`, `"smc"`, ...).
    #[getter]
    fn kind(&self) -> &'static str {
        self.spec.kind.name()
    }

    /// The preset (`"paper"` or `"tuned"`).
    #[getter]
    fn preset(&self) -> &'static str {
        self.spec.preset.name()
    }

    /// The settings given on top of the preset (observer ones prefixed `observer.`; a switch
    /// as 0/1, a choice as its index).
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.spec.overrides {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The actuator limit given, N (`None`: the preset's own; `inf`: none).
    #[getter]
    fn force_limit(&self) -> Option<f64> {
        self.force_limit
    }

    /// The nominal model of the controller and its observer.
    #[getter]
    fn nominal(&self) -> PySliderCrank {
        PySliderCrank {
            inner: self.nominal,
        }
    }

    /// Samples stepped since the last reset (the next sample's time is `samples * dt`).
    #[getter]
    fn samples(&self) -> u64 {
        self.lock().k
    }

    fn __reduce__(&self) -> Result<()> {
        Err(Error::type_(
            "Controller",
            "cannot be pickled: its state (observer, adapted network, its memory) lives in \
             Rust; pickle its config (ctl.config) and build a new one",
        ))
    }
}

/// The true plant of a closed loop stepped one controller sample at a time, as the runner of
/// `simulate` integrates it (Dormand–Prince, with the step-size control and the last
/// derivative carried from sample to sample).
///
/// `Plant(plant=None, dt=None, *, reference=None, theta0=None, omega0=None, friction=0.0,
/// coulomb=0.0, coulomb_band=None, rtol=None, atol=None)`: the same arguments, defaults and
/// checks as `simulate`'s of those names (`plant` the true mechanism; the initial state on
/// `reference` at `t = 0` unless `theta0`/`omega0` are given).
///
/// `step(force, load_torque=0.0, disturbance_force=0.0)` holds them over one sample and
/// integrates to the next sample time `(k + 1) dt`; `q`, `qd` are the state in the paper's
/// coordinates, `t` the time, `samples` the samples stepped. On an integrator failure the
/// plant keeps its state (RuntimeError); a non-finite input is a ValueError naming it.
///
/// >>> import slidercrank as sc
/// >>> p = sc.Plant(dt=1e-3)
/// >>> p.step(0.0)
/// >>> p.samples, round(p.t, 6), p.q.shape
/// (1, 0.001, (4,))
#[pyclass(name = "Plant", module = "slidercrank._native", frozen)]
pub(crate) struct PyPlant {
    dt: f64,
    state: Mutex<(Plant<f64>, usize)>,
}

#[pymethods]
impl PyPlant {
    #[new]
    #[pyo3(signature = (plant=None, dt=None, *, reference=None, theta0=None, omega0=None,
        friction=0.0, coulomb=0.0, coulomb_band=None, rtol=None, atol=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        plant: Option<PyRef<'_, PySliderCrank>>,
        dt: Option<f64>,
        reference: Option<&Bound<'_, PyAny>>,
        theta0: Option<f64>,
        omega0: Option<f64>,
        friction: f64,
        coulomb: f64,
        coulomb_band: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> Result<Self> {
        let mut cfg = run_config(
            py,
            &[
                ("dt", dt),
                ("theta0", theta0),
                ("omega0", omega0),
                ("friction", Some(friction)),
                ("coulomb", Some(coulomb)),
                ("coulomb_band", coulomb_band),
                ("rtol", rtol),
                ("atol", atol),
            ],
        )?;
        let model = plant.map(|m| m.inner).unwrap_or_default();
        cfg.plant_params = *model.params();
        if let Some(r) = reference.filter(|v| !v.is_none()) {
            cfg.reference = extract_reference("reference", r)?;
        }
        cfg.reference
            .validate(&model)
            .map_err(|e| Error::value("reference", format!("is invalid: {e}")))?;
        let p = initial_plant(model, &cfg)?;
        Ok(PyPlant {
            dt: cfg.dt,
            state: Mutex::new((p, 0)),
        })
    }

    /// Holds `force` (N, on the slider), `load_torque` (N m, on the crank) and
    /// `disturbance_force` (N, on the slider) over one sample and integrates to the next
    /// sample time.
    #[pyo3(signature = (force, load_torque=0.0, disturbance_force=0.0))]
    fn step(&self, force: f64, load_torque: f64, disturbance_force: f64) -> Result<()> {
        for (name, v) in [
            ("force", force),
            ("load_torque", load_torque),
            ("disturbance_force", disturbance_force),
        ] {
            if !v.is_finite() {
                return Err(Error::value(name, format!("must be finite, got {v}")));
            }
        }
        let mut st = self.lock();
        let (plant, k) = &mut *st;
        step_plant(plant, *k, self.dt, force, load_torque, disturbance_force)?;
        *k += 1;
        Ok(())
    }

    /// The positions q = (theta1, theta2, theta3, a), rad and m.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let q = self.lock().0.q();
        to_py1(py, q.as_slice())
    }

    /// The velocities, rad/s and m/s.
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let qd = self.lock().0.qd();
        to_py1(py, qd.as_slice())
    }

    /// The time, s (`samples * dt`).
    #[getter]
    fn t(&self) -> f64 {
        self.lock().0.time()
    }

    /// The sample time, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// Samples stepped.
    #[getter]
    fn samples(&self) -> usize {
        self.lock().1
    }

    /// The true mechanism.
    #[getter]
    fn plant(&self) -> PySliderCrank {
        PySliderCrank {
            inner: *self.lock().0.model(),
        }
    }

    fn __repr__(&self) -> String {
        let st = self.lock();
        format!(
            "Plant(dt={}, samples={}, t={}, theta1={}, omega={})",
            self.dt,
            st.1,
            st.0.time(),
            st.0.theta(),
            st.0.omega()
        )
    }
}

impl PyPlant {
    fn lock(&self) -> MutexGuard<'_, (Plant<f64>, usize)> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Adds this part's classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyController>()?;
    m.add_class::<PyControllerStep>()?;
    m.add_class::<PyPlant>()?;
    Ok(())
}
