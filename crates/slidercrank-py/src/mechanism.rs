//! Bindings of the mechanism model: the `SliderCrank` class.
//!
//! A thin layer over [`slidercrank_control::model::SliderCrank`] in `f64`: it checks every
//! argument (shape, finiteness), calls the model and returns NumPy arrays. Vectors and matrices
//! are in the paper's coordinates `q = (theta1, theta2, theta3, a)`.

use nalgebra::{Vector3, Vector4};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use slidercrank_control::model::{ModelError, Params, SliderCrank};

use crate::arrays::{finite, mat_to_py, to_py1, vector};
use crate::errors::{Error, Result};

/// A 1-D NumPy array of `float64`.
type Vec1<'py> = Bound<'py, PyArray1<f64>>;

/// The parameter names, in the order of `Params`.
pub(crate) const PARAM_NAMES: [&str; 11] = [
    "m1", "m2", "m3", "l1", "l2", "lc1", "lc2", "izz1", "izz2", "izz3", "gravity",
];

fn param_values(p: &Params<f64>) -> [f64; 11] {
    [
        p.m1, p.m2, p.m3, p.l1, p.l2, p.lc1, p.lc2, p.izz1, p.izz2, p.izz3, p.gravity,
    ]
}

fn param_mut<'a>(p: &'a mut Params<f64>, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "m1" => &mut p.m1,
        "m2" => &mut p.m2,
        "m3" => &mut p.m3,
        "l1" => &mut p.l1,
        "l2" => &mut p.l2,
        "lc1" => &mut p.lc1,
        "lc2" => &mut p.lc2,
        "izz1" => &mut p.izz1,
        "izz2" => &mut p.izz2,
        "izz3" => &mut p.izz3,
        "gravity" => &mut p.gravity,
        _ => return None,
    })
}

/// The slider-crank mechanism (closed chain, one degree of freedom) in the paper's four
/// coordinates q = (theta1, theta2, theta3, a), SI units.
///
/// Defaults: Table 1 of the paper (l1 = 0.3 m, l2 = 0.5 m, lc1 = 0.15 m, lc2 = 0.25 m,
/// izz1 = izz2 = izz3 = 0.18 kg m^2), masses 1 kg (not given in the paper) and no in-plane
/// gravity (horizontal mechanism; gravity=9.81 for a vertical one). Any parameter can be
/// overridden by keyword; the object is immutable (use `replace` for a modified copy).
///
/// Parameters
/// ----------
/// m1, m2, m3 : float, optional
///     Masses of the crank, the rod and the slider, kg (> 0).
/// l1, l2 : float, optional
///     Crank and rod lengths, m (l1 > 0, l2 > l1).
/// lc1, lc2 : float, optional
///     Centre-of-mass distances of the crank (from its pivot) and the rod (from the crank
///     pin), m (>= 0).
/// izz1, izz2, izz3 : float, optional
///     Moments of inertia about the centres of mass, kg m^2 (>= 0).
/// gravity : float, optional
///     In-plane gravity along -y, m/s^2.
///
/// Raises
/// ------
/// ValueError
///     Naming the parameter, for a non-finite value, a non-positive mass or crank length, a
///     negative length or inertia, or l2 <= l1.
/// TypeError
///     For an unknown keyword or a positional argument.
///
/// Examples
/// --------
/// >>> import slidercrank as sc
/// >>> mech = sc.SliderCrank(m3=2.0)
/// >>> mech.stroke, mech.m3
/// (0.6, 2.0)
/// >>> q, dq = mech.kinematics(1.0)
/// >>> float(abs(mech.constraints(q)).max()) < 1e-15
/// True
#[pyclass(name = "SliderCrank", module = "slidercrank._native", frozen)]
#[derive(Clone)]
pub(crate) struct PySliderCrank {
    /// The validated model.
    pub(crate) inner: SliderCrank<f64>,
}

impl PySliderCrank {
    /// Builds the model from `base` with the keyword overrides applied.
    fn with_overrides(
        base: Params<f64>,
        overrides: [(&'static str, Option<f64>); 11],
    ) -> Result<Self> {
        let mut p = base;
        for (name, value) in overrides {
            if let (Some(v), Some(slot)) = (value, param_mut(&mut p, name)) {
                *slot = v;
            }
        }
        Ok(PySliderCrank {
            inner: SliderCrank::new(p)?,
        })
    }

    pub(crate) fn p(&self) -> &Params<f64> {
        self.inner.params()
    }
}

#[pymethods]
impl PySliderCrank {
    /// Creates the mechanism; every keyword overrides one parameter of the defaults (see the
    /// class).
    #[new]
    #[pyo3(signature = (*, m1=None, m2=None, m3=None, l1=None, l2=None, lc1=None, lc2=None,
        izz1=None, izz2=None, izz3=None, gravity=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        m1: Option<f64>,
        m2: Option<f64>,
        m3: Option<f64>,
        l1: Option<f64>,
        l2: Option<f64>,
        lc1: Option<f64>,
        lc2: Option<f64>,
        izz1: Option<f64>,
        izz2: Option<f64>,
        izz3: Option<f64>,
        gravity: Option<f64>,
    ) -> Result<Self> {
        Self::with_overrides(
            Params::paper(),
            [
                ("m1", m1),
                ("m2", m2),
                ("m3", m3),
                ("l1", l1),
                ("l2", l2),
                ("lc1", lc1),
                ("lc2", lc2),
                ("izz1", izz1),
                ("izz2", izz2),
                ("izz3", izz3),
                ("gravity", gravity),
            ],
        )
    }

    /// A copy with some parameters replaced.
    ///
    /// Parameters
    /// ----------
    /// m1, m2, m3, l1, l2, lc1, lc2, izz1, izz2, izz3, gravity : float, optional
    ///     As for the constructor (kg, m, kg m^2, m/s^2); the others are kept.
    ///
    /// Returns
    /// -------
    /// SliderCrank
    ///     The modified copy.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     As the constructor, naming the parameter.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> sc.SliderCrank().replace(l2=0.6).l2
    /// 0.6
    #[pyo3(signature = (*, m1=None, m2=None, m3=None, l1=None, l2=None, lc1=None, lc2=None,
        izz1=None, izz2=None, izz3=None, gravity=None))]
    #[allow(clippy::too_many_arguments)]
    fn replace(
        &self,
        m1: Option<f64>,
        m2: Option<f64>,
        m3: Option<f64>,
        l1: Option<f64>,
        l2: Option<f64>,
        lc1: Option<f64>,
        lc2: Option<f64>,
        izz1: Option<f64>,
        izz2: Option<f64>,
        izz3: Option<f64>,
        gravity: Option<f64>,
    ) -> Result<Self> {
        Self::with_overrides(
            *self.p(),
            [
                ("m1", m1),
                ("m2", m2),
                ("m3", m3),
                ("l1", l1),
                ("l2", l2),
                ("lc1", lc1),
                ("lc2", lc2),
                ("izz1", izz1),
                ("izz2", izz2),
                ("izz3", izz3),
                ("gravity", gravity),
            ],
        )
    }

    /// A copy with all masses and moments of inertia multiplied by `factor`, for
    /// model-mismatch studies.
    ///
    /// Parameters
    /// ----------
    /// factor : float
    ///     The factor (> 0, dimensionless; 1.3: 30% heavier).
    ///
    /// Returns
    /// -------
    /// SliderCrank
    ///     The scaled copy (lengths unchanged).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If `factor` is not finite and positive.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> sc.SliderCrank().scaled_inertia(1.3).m1
    /// 1.3
    fn scaled_inertia(&self, factor: f64) -> Result<Self> {
        crate::arrays::positive("factor", factor)?;
        Ok(PySliderCrank {
            inner: SliderCrank::new(self.p().scaled_inertia(factor))?,
        })
    }

    /// Crank mass, kg.
    #[getter]
    fn m1(&self) -> f64 {
        self.p().m1
    }
    /// Connecting-rod mass, kg.
    #[getter]
    fn m2(&self) -> f64 {
        self.p().m2
    }
    /// Slider mass, kg.
    #[getter]
    fn m3(&self) -> f64 {
        self.p().m3
    }
    /// Crank length, m.
    #[getter]
    fn l1(&self) -> f64 {
        self.p().l1
    }
    /// Connecting-rod length, m.
    #[getter]
    fn l2(&self) -> f64 {
        self.p().l2
    }
    /// Distance from the crank pivot to the crank's centre of mass, m.
    #[getter]
    fn lc1(&self) -> f64 {
        self.p().lc1
    }
    /// Distance from the crank pin to the rod's centre of mass, m.
    #[getter]
    fn lc2(&self) -> f64 {
        self.p().lc2
    }
    /// Crank moment of inertia about its centre of mass, kg m^2.
    #[getter]
    fn izz1(&self) -> f64 {
        self.p().izz1
    }
    /// Rod moment of inertia about its centre of mass, kg m^2.
    #[getter]
    fn izz2(&self) -> f64 {
        self.p().izz2
    }
    /// Slider moment of inertia, kg m^2 (no effect while the slider does not rotate).
    #[getter]
    fn izz3(&self) -> f64 {
        self.p().izz3
    }
    /// In-plane gravity along -y, m/s^2 (0: horizontal mechanism).
    #[getter]
    fn gravity(&self) -> f64 {
        self.p().gravity
    }
    /// The slider stroke 2 l1, m (a runs from 0 at bottom dead centre to 2 l1 at top).
    #[getter]
    fn stroke(&self) -> f64 {
        self.inner.stroke()
    }

    /// All parameters as a new dict.
    ///
    /// Returns
    /// -------
    /// dict of str to float
    ///     `{name: value}` for m1 ... gravity (kg, m, kg m^2, m/s^2).
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> sc.SliderCrank().params()["l2"]
    /// 0.5
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, v) in PARAM_NAMES.iter().zip(param_values(self.p())) {
            d.set_item(name, v)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let parts: Vec<String> = PARAM_NAMES
            .iter()
            .zip(param_values(self.p()))
            .map(|(n, v)| format!("{n}={v:?}"))
            .collect();
        format!("SliderCrank({})", parts.join(", "))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        match other.cast::<PySliderCrank>() {
            Ok(o) => o.get().inner == self.inner,
            Err(_) => false,
        }
    }

    fn __hash__(&self) -> u64 {
        // Consistent with __eq__ (bitwise-equal parameters); -0.0 and 0.0 compare equal,
        // so normalize the sign of zero first.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for v in param_values(self.p()) {
            let bits = if v == 0.0 { 0 } else { v.to_bits() };
            h = (h ^ bits).wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, ([f64; 11],))> {
        // The class is frozen (no __setstate__): pickle rebuilds it from the parameter values.
        let rebuild = slf
            .py()
            .import("slidercrank._native")?
            .getattr("_slider_crank_from_params")?;
        Ok((rebuild, (param_values(slf.get().p()),)))
    }

    /// Closed-chain kinematics at a crank angle.
    ///
    /// Parameters
    /// ----------
    /// theta1 : float
    ///     Crank angle, rad (not wrapped).
    ///
    /// Returns
    /// -------
    /// tuple of ndarray
    ///     `(q, dq_dtheta1)`, each of shape (4,): the coordinates (rad, rad, rad, m) and
    ///     their derivatives with respect to theta1 (1, 1, 1, m/rad).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If `theta1` is not finite.
    ///
    /// Examples
    /// --------
    /// >>> import math
    /// >>> import slidercrank as sc
    /// >>> q, dq = sc.SliderCrank().kinematics(math.pi)   # bottom dead centre
    /// >>> abs(float(q[3])) < 1e-15, abs(float(dq[3])) < 1e-15
    /// (True, True)
    fn kinematics<'py>(&self, py: Python<'py>, theta1: f64) -> Result<(Vec1<'py>, Vec1<'py>)> {
        let k = self.inner.kinematics(finite("theta1", theta1)?);
        Ok((to_py1(py, k.q.as_slice()), to_py1(py, k.dq.as_slice())))
    }

    /// The second derivative d^2 q / dtheta1^2 of the coordinates at a crank angle.
    ///
    /// Parameters
    /// ----------
    /// theta1 : float
    ///     Crank angle, rad.
    ///
    /// Returns
    /// -------
    /// ndarray, shape (4,)
    ///     d^2 q / dtheta1^2 (1/rad for the angles, m/rad^2 for the slider).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If `theta1` is not finite.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> sc.SliderCrank().kinematics_second(1.0).shape
    /// (4,)
    fn kinematics_second<'py>(
        &self,
        py: Python<'py>,
        theta1: f64,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let k = self.inner.kinematics(finite("theta1", theta1)?);
        Ok(to_py1(py, k.ddq.as_slice()))
    }

    /// Slider displacement a(theta1).
    ///
    /// Parameters
    /// ----------
    /// theta1 : float
    ///     Crank angle, rad.
    ///
    /// Returns
    /// -------
    /// float
    ///     a, m (0 at bottom dead centre, 2 l1 at top dead centre).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If `theta1` is not finite.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> round(sc.SliderCrank().slider_position(0.0), 12)   # top dead centre
    /// 0.6
    fn slider_position(&self, theta1: f64) -> Result<f64> {
        Ok(self.inner.slider_position(finite("theta1", theta1)?))
    }

    /// The crank angle that puts the slider at a displacement.
    ///
    /// Parameters
    /// ----------
    /// a : float
    ///     Slider displacement, m, in [0, stroke].
    /// upper : bool
    ///     The branch: theta1 in [0, pi] (True) or in [-pi, 0] (False).
    ///
    /// Returns
    /// -------
    /// float
    ///     theta1, rad.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If `a` is not finite or outside the stroke.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> round(mech.slider_position(mech.theta_from_slider(0.3)), 12)
    /// 0.3
    #[pyo3(signature = (a, upper=true))]
    fn theta_from_slider(&self, a: f64, upper: bool) -> Result<f64> {
        Ok(self.inner.theta_from_slider(a, upper)?)
    }

    /// Inertia matrix D(q) of the four bodies, symmetric positive definite.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    ///
    /// Returns
    /// -------
    /// ndarray, shape (4, 4)
    ///     D(q), kg m^2 (angle rows and columns), kg (slider).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import numpy as np
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> D = mech.mass_matrix(mech.kinematics(1.0)[0])
    /// >>> bool(np.allclose(D, D.T))
    /// True
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let q: Vector4<f64> = vector("q", q)?;
        Ok(mat_to_py(py, &self.inner.mass_matrix(&q)))
    }

    /// Coriolis/centrifugal matrix C(q, qd) from the Christoffel symbols (dD/dt - 2C is
    /// skew-symmetric).
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    /// qd : array_like, shape (4,)
    ///     Velocities (rad/s, m/s).
    ///
    /// Returns
    /// -------
    /// ndarray, shape (4, 4)
    ///     C(q, qd); `C @ qd` is in N m (angles) and N (slider).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> q, dq = mech.kinematics(1.0)
    /// >>> mech.coriolis(q, 2.0 * dq).shape
    /// (4, 4)
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let q: Vector4<f64> = vector("q", q)?;
        let qd: Vector4<f64> = vector("qd", qd)?;
        Ok(mat_to_py(py, &self.inner.coriolis(&q, &qd)))
    }

    /// Gravity vector g(q) = dV/dq (zero without in-plane gravity).
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    ///
    /// Returns
    /// -------
    /// ndarray, shape (4,)
    ///     g(q), N m (angles) and N (slider).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank(gravity=9.81)
    /// >>> float(abs(mech.gravity_vector(mech.kinematics(1.0)[0])).max()) > 0
    /// True
    fn gravity_vector<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let q: Vector4<f64> = vector("q", q)?;
        Ok(to_py1(py, self.inner.gravity_vector(&q).as_slice()))
    }

    /// Potential energy V(q) of gravity (zero without in-plane gravity).
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    ///
    /// Returns
    /// -------
    /// float
    ///     V(q), J.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> mech.potential_energy(mech.kinematics(1.0)[0])
    /// 0.0
    fn potential_energy(&self, q: &Bound<'_, PyAny>) -> Result<f64> {
        let q: Vector4<f64> = vector("q", q)?;
        Ok(self.inner.potential_energy(&q))
    }

    /// Constraint residual phi(q): zero on the closed chain.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    ///
    /// Returns
    /// -------
    /// ndarray, shape (3,)
    ///     The two loop-closure position equations (m) and the angle sum (rad).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> float(abs(mech.constraints(mech.kinematics(2.0)[0])).max()) < 1e-15
    /// True
    fn constraints<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let q: Vector4<f64> = vector("q", q)?;
        Ok(to_py1(py, self.inner.constraints(&q).as_slice()))
    }

    /// Constraint Jacobian A(q) = dphi/dq.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    ///
    /// Returns
    /// -------
    /// ndarray, shape (3, 4)
    ///     A(q) (m/rad, 1 and dimensionless entries as phi and q dictate).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> q, dq = mech.kinematics(1.0)
    /// >>> float(abs(mech.constraint_jacobian(q) @ dq).max()) < 1e-14
    /// True
    fn constraint_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let q: Vector4<f64> = vector("q", q)?;
        Ok(mat_to_py(py, &self.inner.constraint_jacobian(&q)))
    }

    /// The velocity-product term dA/dt qd of the constraint accelerations
    /// A qdd + dA/dt qd = 0.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    /// qd : array_like, shape (4,)
    ///     Velocities (rad/s, m/s).
    ///
    /// Returns
    /// -------
    /// ndarray, shape (3,)
    ///     dA/dt qd, m/s^2 (positions) and rad/s^2 (angle sum).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> q, dq = mech.kinematics(1.0)
    /// >>> mech.constraint_bias(q, dq).shape
    /// (3,)
    fn constraint_bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let q: Vector4<f64> = vector("q", q)?;
        let qd: Vector4<f64> = vector("qd", qd)?;
        let b: Vector3<f64> = self.inner.constraint_bias(&q, &qd);
        Ok(to_py1(py, b.as_slice()))
    }

    /// Constrained accelerations from the KKT system
    /// [D A^T; A 0] [qdd; -lambda] = [tau - C qd - g; -dA/dt qd], tau = (0, 0, 0, F1).
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (rad, rad, rad, m) on the loop-closure constraints: `max |phi(q)|` at
    ///     most `1e-9 (l1 + l2)` (m, rad), which `kinematics` meets by a wide margin.
    /// qd : array_like, shape (4,)
    ///     Velocities (rad/s, m/s); a component off the constraints' tangent space is not
    ///     checked.
    /// force : float
    ///     Slider force F1, N.
    ///
    /// Returns
    /// -------
    /// ndarray, shape (4,)
    ///     qdd, rad/s^2 and m/s^2.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     Naming the argument: a wrong shape or a non-finite value, or `q` off the
    ///     constraints (the message gives the residual and the tolerance).
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> q, dq = mech.kinematics(1.0)
    /// >>> mech.forward_dynamics(q, -2.0 * dq, 5.0).shape
    /// (4,)
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        force: f64,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let q: Vector4<f64> = vector("q", q)?;
        let qd: Vector4<f64> = vector("qd", qd)?;
        let tau = Vector4::new(0.0, 0.0, 0.0, finite("force", force)?);
        let qdd = self
            .inner
            .forward_dynamics(&q, &qd, &tau)
            .map_err(|e| match e {
                // The residual and the tolerance in the message, so the caller sees how far off.
                ModelError::OffConstraint => Error::value(
                    "q",
                    format!(
                        "violates the loop-closure constraints phi(q) = 0: max |phi(q)| = {:.3e}, \
                     tolerance {:.3e} (build q from a crank angle with kinematics(theta1))",
                        self.inner.constraints(&q).amax(),
                        self.inner.constraint_tolerance()
                    ),
                ),
                other => other.into(),
            })?;
        Ok(to_py1(py, qdd.as_slice()))
    }

    /// Total energy 1/2 qd^T D(q) qd + V(q).
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (4,)
    ///     Coordinates (theta1, theta2, theta3 in rad, a in m).
    /// qd : array_like, shape (4,)
    ///     Velocities (rad/s, m/s).
    ///
    /// Returns
    /// -------
    /// float
    ///     The energy, J.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a non-finite value, naming the argument.
    /// TypeError
    ///     For an argument that is not an array of numbers.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> mech = sc.SliderCrank()
    /// >>> q, dq = mech.kinematics(1.0)
    /// >>> mech.energy(q, 0.0 * dq)
    /// 0.0
    fn energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> Result<f64> {
        let q: Vector4<f64> = vector("q", q)?;
        let qd: Vector4<f64> = vector("qd", qd)?;
        Ok(self.inner.energy(&q, &qd))
    }

    /// Terms of the exact reduced equation J thetadd + 1/2 J' thetad^2 + V' = F1 a' at a
    /// crank angle.
    ///
    /// Parameters
    /// ----------
    /// theta1 : float
    ///     Crank angle, rad.
    ///
    /// Returns
    /// -------
    /// dict of str to float
    ///     `a` (m), `da` = a' (m/rad), `dda` = a'' (m/rad^2), `j` = J (kg m^2),
    ///     `dj` = J' (kg m^2/rad) and `dv` = V' (N m).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If `theta1` is not finite.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> r = sc.SliderCrank().reduced(1.0)
    /// >>> sorted(r)
    /// ['a', 'da', 'dda', 'dj', 'dv', 'j']
    fn reduced<'py>(&self, py: Python<'py>, theta1: f64) -> Result<Bound<'py, PyDict>> {
        let r = self.inner.reduced(finite("theta1", theta1)?);
        let d = PyDict::new(py);
        for (k, v) in [
            ("a", r.a),
            ("da", r.da),
            ("dda", r.dda),
            ("j", r.j),
            ("dj", r.dj),
            ("dv", r.dv),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Crank acceleration from the exact reduced equation
    /// J thetadd + 1/2 J' thetad^2 + V' = F1 a' + tau.
    ///
    /// Parameters
    /// ----------
    /// theta1 : float
    ///     Crank angle, rad.
    /// omega : float
    ///     Crank speed, rad/s.
    /// force : float
    ///     Slider force F1, N.
    /// tau : float
    ///     Extra torque on the crank, N m.
    ///
    /// Returns
    /// -------
    /// float
    ///     d omega / dt, rad/s^2.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If an argument is not finite (named).
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> sc.SliderCrank().reduced_acceleration(1.0, 0.0, 0.0)   # at rest, no force
    /// 0.0
    #[pyo3(signature = (theta1, omega, force, tau=0.0))]
    fn reduced_acceleration(&self, theta1: f64, omega: f64, force: f64, tau: f64) -> Result<f64> {
        Ok(self.inner.reduced_acceleration(
            finite("theta1", theta1)?,
            finite("omega", omega)?,
            finite("force", force)?,
            finite("tau", tau)?,
        ))
    }

    /// The plant as a python-control `NonlinearIOSystem`.
    ///
    /// Input F1 (N); outputs a (m), da (m/s), theta1 (rad); states theta1 (rad), omega
    /// (rad/s); parameters `friction` (N m s/rad) and `load_torque` (N m). Built by
    /// `slidercrank.interop.as_iosys` (needs `pip install 'slidercrank[control]'`).
    ///
    /// Parameters
    /// ----------
    /// name : str, optional
    ///     The system's name (default ``"slidercrank"``).
    ///
    /// Returns
    /// -------
    /// control.NonlinearIOSystem
    ///     The plant.
    ///
    /// Raises
    /// ------
    /// TypeError
    ///     If ``name`` is not a str.
    /// ImportError
    ///     If python-control is not installed.
    ///
    /// Examples
    /// --------
    /// >>> import slidercrank as sc
    /// >>> sys = sc.SliderCrank().as_iosys(name="plant")
    /// >>> sys.ninputs, sys.noutputs, sys.nstates
    /// (1, 3, 2)
    #[pyo3(signature = (name=None))]
    // (`name` is checked in Python, where the message names it like every other argument's.)
    fn as_iosys<'py>(
        slf: &Bound<'py, Self>,
        name: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("slidercrank.interop")?
            .call_method1("as_iosys", (slf, name))
    }
}

/// Rebuilds a `SliderCrank` from its 11 parameter values in the order of `PARAM_NAMES`
/// (used by pickle).
#[pyfunction]
fn _slider_crank_from_params(values: [f64; 11]) -> Result<PySliderCrank> {
    let mut p = Params::<f64>::paper();
    for (name, v) in PARAM_NAMES.iter().zip(values) {
        if let Some(slot) = param_mut(&mut p, name) {
            *slot = v;
        }
    }
    Ok(PySliderCrank {
        inner: SliderCrank::new(p)?,
    })
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySliderCrank>()?;
    m.add_function(wrap_pyfunction!(_slider_crank_from_params, m)?)?;
    Ok(())
}
