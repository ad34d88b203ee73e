//! Conversions between Python objects and Rust values, with the argument checks.
//!
//! Inputs are taken as any array-like (NumPy arrays of any float or integer dtype and memory
//! layout, lists, tuples): they are converted to `float64`, copied when they are not contiguous,
//! and checked for shape and finiteness. Every error names the argument. Outputs are new NumPy
//! arrays that the caller owns (C order, `float64`).

use nalgebra::SMatrix;
use numpy::ndarray::{Array1, Array2};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::errors::{Error, Result};

/// Formats a shape the way NumPy prints it: `()`, `(4,)`, `(2, 3)`.
pub(crate) fn shape_str(shape: &[usize]) -> String {
    match shape {
        [] => "()".to_owned(),
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(|n| n.to_string()).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// A finite scalar, or a `ValueError` naming `name`.
pub(crate) fn finite(name: &str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::value(name, format!("must be finite, got {x}")))
    }
}

/// A strictly positive finite scalar, or a `ValueError` naming `name`.
pub(crate) fn positive(name: &str, x: f64) -> Result<f64> {
    finite(name, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(Error::value(name, format!("must be positive, got {x}")))
    }
}

/// Reads `obj` as a `float64` array of any dimension (copying and converting as needed):
/// returns its shape and its elements in C (row-major) order, after checking they are finite.
pub(crate) fn read_array(name: &str, obj: &Bound<'_, PyAny>) -> Result<(Vec<usize>, Vec<f64>)> {
    if obj.is_none() {
        return Err(Error::type_(name, "must be an array of numbers, got None"));
    }
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|e: PyErr| Error::type_(name, format!("must be an array of numbers ({e})")))?;
    let shape = arr.shape().to_vec();
    // `iter` walks the view in logical (row-major) order whatever its strides.
    let data: Vec<f64> = arr.as_array().iter().copied().collect();
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(Error::value(
            name,
            format!("must be finite, got {} at flat index {i}", data[i]),
        ));
    }
    Ok((shape, data))
}

/// Reads a vector of exactly `N` finite numbers.
pub(crate) fn vector<const N: usize>(
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> Result<SMatrix<f64, N, 1>> {
    let (shape, data) = read_array(name, obj)?;
    if shape != [N] {
        return Err(Error::value(
            name,
            format!("must have shape ({N},), got {}", shape_str(&shape)),
        ));
    }
    Ok(SMatrix::<f64, N, 1>::from_column_slice(&data))
}

/// Reads a 1-D array of finite numbers with at least `min_len` elements.
pub(crate) fn vector_dyn(name: &str, obj: &Bound<'_, PyAny>, min_len: usize) -> Result<Vec<f64>> {
    let (shape, data) = read_array(name, obj)?;
    if shape.len() != 1 {
        return Err(Error::value(
            name,
            format!("must be 1-D, got shape {}", shape_str(&shape)),
        ));
    }
    if data.len() < min_len {
        return Err(Error::value(
            name,
            format!(
                "must have at least {min_len} element(s), got {}",
                data.len()
            ),
        ));
    }
    Ok(data)
}

/// A new 1-D NumPy array with a copy of `v`.
pub(crate) fn to_py1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A new 1-D NumPy array that takes ownership of `v` (no copy).
pub(crate) fn vec_to_py1(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    Array1::from(v).into_pyarray(py)
}

/// A new `R x C` NumPy array (C order) from a nalgebra matrix (column-major).
pub(crate) fn mat_to_py<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A new `nrows x ncols` NumPy array from row-major data (no copy).
pub(crate) fn rows_to_py(
    py: Python<'_>,
    nrows: usize,
    ncols: usize,
    data: Vec<f64>,
) -> Result<Bound<'_, PyArray2<f64>>> {
    let a = Array2::from_shape_vec((nrows, ncols), data)
        .map_err(|e| Error::Runtime(format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py))
}

/// Row-major data for an (N, 4) array: the 4-vector `row(s)` of each recorded sample.
pub(crate) fn rows4<S>(samples: &[S], row: impl Fn(&S) -> [f64; 4]) -> Vec<f64> {
    samples.iter().flat_map(row).collect()
}

#[cfg(test)]
mod tests;
