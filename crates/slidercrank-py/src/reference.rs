//! Bindings of the slider references: `Sine`, `PointToPoint`, `MultiSine`, `SampledReference`.
//!
//! Each wraps a [`ReferenceSpec`] of the simulator; the parameters are checked by the Rust
//! constructors (the error names the parameter), the fit to a mechanism's stroke by
//! [`Reference::validate`] when the reference is sampled or used in a run.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use slidercrank_control::model::SliderCrank;
use slidercrank_control::reference::{PointToPoint, Reference, ReferenceError, SineReference};
use slidercrank_sim::closed_loop::{ReferenceSpec, MULTISINE_MAX};

use crate::arrays::{read_array, shape_str, vec_to_py1, vector_dyn};
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;

impl From<ReferenceError> for Error {
    fn from(e: ReferenceError) -> Self {
        Error::Value(e.to_string())
    }
}

fn mech_of(mech: Option<PyRef<'_, PySliderCrank>>) -> SliderCrank<f64> {
    mech.map(|m| m.inner).unwrap_or_default()
}

/// The reference sample arrays at the times `t` on `mech`.
fn sample_dict<'py>(
    py: Python<'py>,
    spec: &ReferenceSpec,
    t: &Bound<'py, PyAny>,
    mech: Option<PyRef<'py, PySliderCrank>>,
) -> Result<Bound<'py, PyDict>> {
    let (shape, ts) = read_array("t", t)?;
    if shape.len() > 1 {
        return Err(Error::value(
            "t",
            format!("must be a number or 1-D, got shape {}", shape_str(&shape)),
        ));
    }
    let m = mech_of(mech);
    spec.validate(&m)?;
    let samples: Vec<_> = ts.iter().map(|&t| spec.sample(&m, t)).collect();
    let d = PyDict::new(py);
    let col = |f: fn(&slidercrank_control::reference::ReferenceSample<f64>) -> f64| {
        samples.iter().map(f).collect::<Vec<f64>>()
    };
    d.set_item("t", vec_to_py1(py, ts.clone()))?;
    d.set_item("a", vec_to_py1(py, col(|s| s.a)))?;
    d.set_item("da", vec_to_py1(py, col(|s| s.da)))?;
    d.set_item("dda", vec_to_py1(py, col(|s| s.dda)))?;
    d.set_item("theta1", vec_to_py1(py, col(|s| s.theta1)))?;
    d.set_item("omega1", vec_to_py1(py, col(|s| s.omega1)))?;
    d.set_item("alpha1", vec_to_py1(py, col(|s| s.alpha1)))?;
    Ok(d)
}

/// The methods every reference class shares.
macro_rules! reference_methods {
    ($ty:ident, { $($own:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($own)*

            /// Samples the reference at the times `t` (s, a number or 1-D) on `mech` (default:
            /// the paper's): a dict of arrays `t`, `a` (m), `da` (m/s), `dda` (m/s^2),
            /// `theta1` (rad), `omega1` (rad/s), `alpha1` (rad/s^2). ValueError if the
            /// reference does not fit the mechanism's stroke.
            #[pyo3(signature = (t, mech=None))]
            fn sample<'py>(
                &self,
                py: Python<'py>,
                t: &Bound<'py, PyAny>,
                mech: Option<PyRef<'py, PySliderCrank>>,
            ) -> Result<Bound<'py, PyDict>> {
                sample_dict(py, &self.spec, t, mech)
            }

            /// Checks the reference against `mech` (default: the paper's); ValueError naming
            /// the reference if it leaves the stroke.
            #[pyo3(signature = (mech=None))]
            fn validate(&self, mech: Option<PyRef<'_, PySliderCrank>>) -> Result<()> {
                Ok(self.spec.validate(&mech_of(mech))?)
            }

            /// The reference-consistent initial state `(theta1, omega1)` (rad, rad/s) on `mech`.
            #[pyo3(signature = (mech=None))]
            fn initial_state(&self, mech: Option<PyRef<'_, PySliderCrank>>) -> Result<(f64, f64)> {
                let m = mech_of(mech);
                self.spec.validate(&m)?;
                Ok(self.spec.initial_state(&m))
            }

            /// Upper bound of the slider reference speed, m/s.
            #[getter]
            fn peak_speed(&self) -> f64 {
                self.spec.peak_speed()
            }

            fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
                match other.cast::<$ty>() {
                    Ok(o) => o.get().spec == self.spec,
                    Err(_) => false,
                }
            }

            fn __repr__(&self) -> String {
                self.repr()
            }
        }
    };
}

/// `a_d(t) = offset + amplitude sin(omega t)` (m; the default is the paper's).
#[pyclass(name = "Sine", module = "slidercrank._native", frozen)]
#[derive(Clone)]
pub(crate) struct PySine {
    pub(crate) spec: ReferenceSpec,
    inner: SineReference<f64>,
}

reference_methods!(PySine, {
    /// `offset` (m), `amplitude` (m, >= 0), `omega` (rad/s, > 0).
    #[new]
    #[pyo3(signature = (offset=0.3, amplitude=0.3, omega=2.5133))]
    fn new(offset: f64, amplitude: f64, omega: f64) -> Result<Self> {
        let inner = SineReference::new(offset, amplitude, omega)?;
        Ok(PySine {
            spec: ReferenceSpec::Sine(inner),
            inner,
        })
    }
    /// Mean slider position, m.
    #[getter]
    fn offset(&self) -> f64 {
        self.inner.offset
    }
    /// Amplitude, m.
    #[getter]
    fn amplitude(&self) -> f64 {
        self.inner.amplitude
    }
    /// Angular frequency, rad/s.
    #[getter]
    fn omega(&self) -> f64 {
        self.inner.omega
    }
    /// Pickling (process pools, Dask): the constructor's arguments.
    fn __getnewargs__(&self) -> (f64, f64, f64) {
        (self.inner.offset, self.inner.amplitude, self.inner.omega)
    }
});

impl PySine {
    fn repr(&self) -> String {
        let r = &self.inner;
        format!(
            "Sine(offset={:?}, amplitude={:?}, omega={:?})",
            r.offset, r.amplitude, r.omega
        )
    }
}

/// A rest-to-rest minimum-jerk (quintic) move from `start` to `end` (m), beginning at
/// `t_start` over `duration` (s).
#[pyclass(name = "PointToPoint", module = "slidercrank._native", frozen)]
#[derive(Clone)]
pub(crate) struct PyPointToPoint {
    pub(crate) spec: ReferenceSpec,
    inner: PointToPoint<f64>,
}

reference_methods!(PyPointToPoint, {
    /// `start`, `end` (m), `t_start` (s), `duration` (s, > 0).
    #[new]
    #[pyo3(signature = (*, start, end, t_start=0.0, duration))]
    fn new(start: f64, end: f64, t_start: f64, duration: f64) -> Result<Self> {
        let inner = PointToPoint::new(start, end, t_start, duration)?;
        Ok(PyPointToPoint {
            spec: ReferenceSpec::PointToPoint(inner),
            inner,
        })
    }
    /// Position before the move, m.
    #[getter]
    fn start(&self) -> f64 {
        self.inner.start
    }
    /// Position after the move, m.
    #[getter]
    fn end(&self) -> f64 {
        self.inner.end
    }
    /// Start time of the move, s.
    #[getter]
    fn t_start(&self) -> f64 {
        self.inner.t_start
    }
    /// Duration of the move, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }
    /// Pickling (process pools, Dask): the constructor's keyword arguments.
    fn __getnewargs_ex__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
        let kw = PyDict::new(py);
        kw.set_item("start", self.inner.start)?;
        kw.set_item("end", self.inner.end)?;
        kw.set_item("t_start", self.inner.t_start)?;
        kw.set_item("duration", self.inner.duration)?;
        Ok((PyTuple::empty(py), kw))
    }
});

impl PyPointToPoint {
    fn repr(&self) -> String {
        let r = &self.inner;
        format!(
            "PointToPoint(start={:?}, end={:?}, t_start={:?}, duration={:?})",
            r.start, r.end, r.t_start, r.duration
        )
    }
}

/// `a_d(t) = offset + sum_i amplitudes[i] sin(omegas[i] t + phases[i])` (m), up to 8 sines.
#[pyclass(name = "MultiSine", module = "slidercrank._native", frozen)]
#[derive(Clone)]
pub(crate) struct PyMultiSine {
    pub(crate) spec: ReferenceSpec,
    amplitudes: Vec<f64>,
    omegas: Vec<f64>,
    phases: Vec<f64>,
    offset: f64,
}

reference_methods!(PyMultiSine, {
    /// `offset` (m), `amplitudes` (m, >= 0), `omegas` (rad/s, > 0) and `phases` (rad, default
    /// zeros), 1 to 8 components of equal length.
    #[new]
    #[pyo3(signature = (*, offset, amplitudes, omegas, phases=None))]
    fn new(
        offset: f64,
        amplitudes: &Bound<'_, PyAny>,
        omegas: &Bound<'_, PyAny>,
        phases: Option<&Bound<'_, PyAny>>,
    ) -> Result<Self> {
        let a = vector_dyn("amplitudes", amplitudes, 1)?;
        let w = vector_dyn("omegas", omegas, 1)?;
        let p = match phases {
            Some(p) => vector_dyn("phases", p, 1)?,
            None => vec![0.0; a.len()],
        };
        if a.len() > MULTISINE_MAX {
            return Err(Error::value(
                "amplitudes",
                format!(
                    "must hold at most {MULTISINE_MAX} components, got {}",
                    a.len()
                ),
            ));
        }
        for (v, n) in [(&w, "omegas"), (&p, "phases")] {
            if v.len() != a.len() {
                return Err(Error::value(
                    n,
                    format!(
                        "must have the length of amplitudes ({}), got {}",
                        a.len(),
                        v.len()
                    ),
                ));
            }
        }
        let spec = ReferenceSpec::multi_sine(offset, &a, &w, &p)?;
        Ok(PyMultiSine {
            spec,
            amplitudes: a,
            omegas: w,
            phases: p,
            offset,
        })
    }
    /// Mean slider position, m.
    #[getter]
    fn offset(&self) -> f64 {
        self.offset
    }
    /// Amplitudes, m.
    #[getter]
    fn amplitudes(&self) -> Vec<f64> {
        self.amplitudes.clone()
    }
    /// Angular frequencies, rad/s.
    #[getter]
    fn omegas(&self) -> Vec<f64> {
        self.omegas.clone()
    }
    /// Phases, rad.
    #[getter]
    fn phases(&self) -> Vec<f64> {
        self.phases.clone()
    }
    /// Pickling (process pools, Dask): the constructor's keyword arguments.
    fn __getnewargs_ex__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
        let kw = PyDict::new(py);
        kw.set_item("offset", self.offset)?;
        kw.set_item("amplitudes", self.amplitudes.clone())?;
        kw.set_item("omegas", self.omegas.clone())?;
        kw.set_item("phases", self.phases.clone())?;
        Ok((PyTuple::empty(py), kw))
    }
});

impl PyMultiSine {
    fn repr(&self) -> String {
        format!(
            "MultiSine(offset={:?}, amplitudes={:?}, omegas={:?}, phases={:?})",
            self.offset, self.amplitudes, self.omegas, self.phases
        )
    }
}

/// How far, as a fraction of the spacing, a time of a [`PySampled`] table may lie from the
/// uniform grid `t[0] + k dt` (logger time stamps jitter); the table is then taken as that
/// grid. The spline's error from treating a jitter `j` as zero is about `|da| j`.
pub(crate) const SAMPLED_GRID_TOLERANCE: f64 = 1e-3;

/// Slider positions `a` (m) at the times `t` (s, a uniform grid), interpolated by a quintic
/// Hermite spline (C2; derivative estimates from central differences).
#[pyclass(name = "SampledReference", module = "slidercrank._native", frozen)]
#[derive(Clone)]
pub(crate) struct PySampled {
    pub(crate) spec: ReferenceSpec,
}

reference_methods!(PySampled, {
    /// `t` (s, at least 2, increasing, uniform to 1e-3 of the spacing: a time stamp may jitter
    /// by that much, the table is taken on the uniform grid) and `a` (m) of the same length.
    #[new]
    fn new(t: &Bound<'_, PyAny>, a: &Bound<'_, PyAny>) -> Result<Self> {
        let ts = vector_dyn("t", t, 2)?;
        let (shape, values) = read_array("a", a)?;
        if shape.len() != 1 || values.len() != ts.len() {
            return Err(Error::value(
                "a",
                format!(
                    "must be 1-D with the length of t ({}), got shape {}",
                    ts.len(),
                    shape_str(&shape)
                ),
            ));
        }
        let n = ts.len();
        let dt = (ts[n - 1] - ts[0]) / (n - 1) as f64;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::value("t", "must be increasing"));
        }
        for (k, &tk) in ts.iter().enumerate() {
            let ideal = ts[0] + dt * k as f64;
            if (tk - ideal).abs() > SAMPLED_GRID_TOLERANCE * dt {
                return Err(Error::value(
                    "t",
                    format!(
                        "must be a uniform grid (spacing {dt} s, each time within \
                         {SAMPLED_GRID_TOLERANCE} of the spacing of t[0] + k dt), but t[{k}] = \
                         {tk} differs from {ideal} by {:.3e} s; resample the table onto a \
                         uniform grid first, e.g. tu = numpy.linspace(t[0], t[-1], len(t)); \
                         au = numpy.interp(tu, t, a); SampledReference(tu, au)",
                        tk - ideal
                    ),
                ));
            }
        }
        Ok(PySampled {
            spec: ReferenceSpec::sampled(ts[0], dt, values)?,
        })
    }
    /// The sample times, s.
    #[getter]
    fn t(&self) -> Vec<f64> {
        match &self.spec {
            ReferenceSpec::Sampled { t0, dt, values } => {
                (0..values.len()).map(|k| t0 + dt * k as f64).collect()
            }
            _ => Vec::new(),
        }
    }
    /// The slider positions, m.
    #[getter]
    fn a(&self) -> Vec<f64> {
        match &self.spec {
            ReferenceSpec::Sampled { values, .. } => values.clone(),
            _ => Vec::new(),
        }
    }
    /// Pickling (process pools, Dask): the grid exactly (start, spacing, values), through
    /// `_sampled_reference_from_grid`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let f = py
            .import("slidercrank._native")?
            .getattr("_sampled_reference_from_grid")?;
        match &self.spec {
            ReferenceSpec::Sampled { t0, dt, values } => Ok((f, (*t0, *dt, values.clone()))),
            _ => Err(pyo3::exceptions::PyTypeError::new_err(
                "not a sampled reference",
            )),
        }
    }
});

/// What `SampledReference.__reduce__` returns: the rebuilding function and its arguments
/// (start, spacing, values).
type Reduced<'py> = (Bound<'py, PyAny>, (f64, f64, Vec<f64>));

/// Rebuilds a [`PySampled`] from its exact grid (what its `__reduce__` gives pickle).
#[pyfunction]
fn _sampled_reference_from_grid(t0: f64, dt: f64, a: Vec<f64>) -> Result<PySampled> {
    Ok(PySampled {
        spec: ReferenceSpec::sampled(t0, dt, a)?,
    })
}

impl PySampled {
    fn repr(&self) -> String {
        match &self.spec {
            ReferenceSpec::Sampled { t0, dt, values } => format!(
                "SampledReference(t0={t0:?}, dt={dt:?}, samples={})",
                values.len()
            ),
            _ => "SampledReference()".to_owned(),
        }
    }
}

/// The reference of a Python object (one of the four classes), or a TypeError naming `name`.
pub(crate) fn extract_reference(name: &str, obj: &Bound<'_, PyAny>) -> Result<ReferenceSpec> {
    if let Ok(r) = obj.cast::<PySine>() {
        return Ok(r.get().spec.clone());
    }
    if let Ok(r) = obj.cast::<PyPointToPoint>() {
        return Ok(r.get().spec.clone());
    }
    if let Ok(r) = obj.cast::<PyMultiSine>() {
        return Ok(r.get().spec.clone());
    }
    if let Ok(r) = obj.cast::<PySampled>() {
        return Ok(r.get().spec.clone());
    }
    Err(Error::type_(
        name,
        format!(
            "must be a Sine, PointToPoint, MultiSine or SampledReference, got {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ),
    ))
}

/// `f` applied to the reference of a Python object (one of the four classes) without copying
/// it, or `None` if the object is not a reference.
pub(crate) fn with_reference<R>(
    obj: &Bound<'_, PyAny>,
    f: impl FnOnce(&ReferenceSpec) -> R,
) -> Option<R> {
    if let Ok(r) = obj.cast::<PySine>() {
        return Some(f(&r.get().spec));
    }
    if let Ok(r) = obj.cast::<PyPointToPoint>() {
        return Some(f(&r.get().spec));
    }
    if let Ok(r) = obj.cast::<PyMultiSine>() {
        return Some(f(&r.get().spec));
    }
    if let Ok(r) = obj.cast::<PySampled>() {
        return Some(f(&r.get().spec));
    }
    None
}

/// Adds the reference classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySine>()?;
    m.add_class::<PyPointToPoint>()?;
    m.add_class::<PyMultiSine>()?;
    m.add_class::<PySampled>()?;
    m.add_function(wrap_pyfunction!(_sampled_reference_from_grid, m)?)?;
    Ok(())
}
