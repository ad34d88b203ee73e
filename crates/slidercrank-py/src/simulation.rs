//! Bindings of the open-loop plant run (the closed-loop runs are in `closed_loop.rs`).
//!
//! Long runs release the GIL (`py.detach`) while Rust integrates: the inputs are copied into
//! Rust values first, the outputs are turned into NumPy arrays after.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use slidercrank_control::model::SliderCrank;
use slidercrank_sim::plant::{
    self, HeldInputs, OpenLoopRun, OpenLoopSample, Plant, PlantConfig, PlantError, MAX_SAMPLES,
};

use crate::arrays::{
    finite, positive, read_array, rows4, rows_to_py, shape_str, vec_to_py1, vector_dyn,
};
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;

// ---------------------------------------------------------------------------------------------
// Open loop
// ---------------------------------------------------------------------------------------------

/// `open_loop`'s default integrator step budget per sample (its signature's `max_steps`).
const OPEN_LOOP_MAX_STEPS: usize = 100_000;

/// A plant error of `open_loop`. One sample that needs more than the default `max_steps`
/// integrator steps is a `ValueError` naming what makes it long (a long `dt`, or a fast
/// `omega0`) and the limit; with a budget of the caller's, it is the integrator giving up
/// within that budget (`RuntimeError`), as documented.
fn too_many_steps(e: PlantError, dt: f64, omega0: Option<f64>) -> Error {
    use slidercrank_sim::integrate::IntegrateError;
    match e {
        PlantError::Integrate(IntegrateError::TooManySteps { t, max_steps })
            if max_steps == OPEN_LOOP_MAX_STEPS =>
        {
            let what = match omega0 {
                Some(w) if dt <= 1.0 => format!("omega0 = {w} rad/s is too fast"),
                _ => format!("dt = {dt} s is too long"),
            };
            Error::Value(format!(
                "{what} for one call: one sample needed more than max_steps = {max_steps} \
                 integrator steps (stopped at t = {t} s); use a shorter dt (more force \
                 samples), a smaller omega0, or a larger max_steps"
            ))
        }
        PlantError::Integrate(IntegrateError::TooManySteps { t, max_steps }) => {
            Error::Runtime(format!(
                "the integrator used up max_steps = {max_steps} steps in one sample (stopped at \
                 t = {t} s): raise max_steps, loosen rtol/atol or shorten dt"
            ))
        }
        other => other.into(),
    }
}

/// Open-loop run of the plant: `force[k]` (N) held for `dt` (s) each, from
/// `(theta0, omega0)` (default: the reference-consistent initial state of the spec).
///
/// Returns a dict of NumPy arrays, time-first: t (N+1,), q (N+1, 4), qd (N+1, 4),
/// theta (N+1,), omega (N+1,), force (N,), energy (N+1,), work (N+1,), work_other (N+1,),
/// and the integrator counts accepted, rejected, rhs_evals (ints).
#[pyfunction]
#[pyo3(signature = (force, dt, mech=None, theta0=None, omega0=None, rtol=1e-9, atol=1e-12,
    *, friction=0.0, load_torque=None, max_steps=100_000, coulomb=0.0, coulomb_band=None,
    disturbance_force=None))]
#[allow(clippy::too_many_arguments)]
fn open_loop<'py>(
    py: Python<'py>,
    force: &Bound<'py, PyAny>,
    dt: f64,
    mech: Option<PyRef<'py, PySliderCrank>>,
    theta0: Option<f64>,
    omega0: Option<f64>,
    rtol: f64,
    atol: f64,
    friction: f64,
    load_torque: Option<&Bound<'py, PyAny>>,
    max_steps: usize,
    coulomb: f64,
    coulomb_band: Option<f64>,
    disturbance_force: Option<&Bound<'py, PyAny>>,
) -> Result<Bound<'py, PyDict>> {
    let force = vector_dyn("force", force, 1)?;
    if force.len() > MAX_SAMPLES {
        return Err(PlantError::TooManySamples(force.len()).into());
    }
    // A number for the whole run, or one value per force (held like it).
    let held = |name: &str, obj: Option<&Bound<'py, PyAny>>| -> Result<(f64, Option<Vec<f64>>)> {
        match obj {
            None => Ok((0.0, None)),
            Some(o) => {
                let (shape, data) = read_array(name, o)?;
                match shape.as_slice() {
                    [] => Ok((data[0], None)),
                    [n] if *n == force.len() => Ok((0.0, Some(data))),
                    _ => Err(Error::value(
                        name,
                        format!(
                            "must be a number or hold one value per force ({}), got shape {}",
                            force.len(),
                            shape_str(&shape)
                        ),
                    )),
                }
            }
        }
    };
    let (load_const, load_table) = held("load_torque", load_torque)?;
    let (dist_const, dist_table) = held("disturbance_force", disturbance_force)?;
    let dt = positive("dt", dt)?;
    let theta0 = theta0.map(|v| finite("theta0", v)).transpose()?;
    let omega0 = omega0.map(|v| finite("omega0", v)).transpose()?;
    positive("rtol", rtol)?;
    if !(atol.is_finite() && atol >= 0.0) {
        return Err(Error::value(
            "atol",
            format!("must be finite and >= 0, got {atol}"),
        ));
    }
    if !(friction.is_finite() && friction >= 0.0) {
        return Err(Error::value(
            "friction",
            format!("must be finite and >= 0, got {friction}"),
        ));
    }
    if !(coulomb.is_finite() && coulomb >= 0.0) {
        return Err(Error::value(
            "coulomb",
            format!("must be finite and >= 0, got {coulomb}"),
        ));
    }
    if max_steps == 0 {
        return Err(Error::value("max_steps", "must be at least 1"));
    }
    let model: SliderCrank<f64> = mech.map(|m| m.inner).unwrap_or_default();
    let mut config = PlantConfig::with_tolerances(rtol, atol);
    config.friction_viscous = friction;
    config.load_torque = load_const;
    config.friction_coulomb = coulomb;
    if let Some(b) = coulomb_band {
        config.coulomb_band = positive("coulomb_band", b)?;
    }
    config.max_steps = max_steps;

    let run = py
        .detach(|| -> core::result::Result<_, PlantError> {
            let mut plant = Plant::new(model, config)?;
            let (th, om) = plant::default_initial_state(&model);
            plant.set_state(theta0.unwrap_or(th), omega0.unwrap_or(om))?;
            plant.set_held_disturbance(dist_const)?;
            let inputs = HeldInputs {
                load_torque: load_table.as_deref(),
                disturbance_force: dist_table.as_deref(),
            };
            let mut out = OpenLoopRun::default();
            plant::run_open_loop_disturbed_into(&mut plant, &force, &inputs, dt, &mut out)?;
            Ok(out)
        })
        .map_err(|e| too_many_steps(e, dt, omega0))?;

    let n1 = run.len();
    let col = |f: fn(&OpenLoopSample<f64>) -> f64| -> Vec<f64> { run.signal(f).collect() };
    let d = PyDict::new(py);
    d.set_item("t", vec_to_py1(py, col(|s| s.t)))?;
    d.set_item("q", rows_to_py(py, n1, 4, rows4(&run.samples, |s| s.q))?)?;
    d.set_item("qd", rows_to_py(py, n1, 4, rows4(&run.samples, |s| s.qd))?)?;
    d.set_item("theta", vec_to_py1(py, col(|s| s.q[0])))?;
    d.set_item("omega", vec_to_py1(py, col(|s| s.qd[0])))?;
    d.set_item("energy", vec_to_py1(py, col(|s| s.energy)))?;
    d.set_item("work", vec_to_py1(py, col(|s| s.work)))?;
    d.set_item("work_other", vec_to_py1(py, col(|s| s.work_other)))?;
    d.set_item("force", vec_to_py1(py, run.force))?;
    d.set_item("accepted", run.stats.accepted)?;
    d.set_item("rejected", run.stats.rejected)?;
    d.set_item("rhs_evals", run.stats.rhs_evals)?;
    Ok(d)
}

/// The reference-consistent initial state `(theta0, omega0)` of the spec for a mechanism
/// (default: the paper's): a(0) = 0.3 m on the upper branch, da/dt(0) = 0.3 * 2.5133 m/s.
#[pyfunction]
#[pyo3(signature = (mech=None))]
fn default_initial_state(mech: Option<PyRef<'_, PySliderCrank>>) -> (f64, f64) {
    let model: SliderCrank<f64> = mech.map(|m| m.inner).unwrap_or_default();
    plant::default_initial_state(&model)
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(open_loop, m)?)?;
    m.add_function(wrap_pyfunction!(default_initial_state, m)?)?;
    Ok(())
}

#[cfg(test)]
mod tests;
