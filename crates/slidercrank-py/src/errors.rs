//! Mapping of Rust errors to Python exceptions, in one place.
//!
//! Every binding returns [`Result<T>`]; the single `From<Error> for PyErr` below decides which
//! Python exception a Rust error becomes. Errors in the user's input become `ValueError`
//! (wrong values: NaN, out of range, wrong shape) or `TypeError` (wrong kind of object), and
//! their message starts with the name of the offending argument. No Rust panic reaches Python:
//! the bindings validate before they call code that could panic.

use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::PyErr;
use slidercrank_control::model::ModelError;
use slidercrank_sim::integrate::IntegrateError;
use slidercrank_sim::plant::PlantError;

/// An error of a binding, converted to a Python exception at the boundary.
#[derive(Debug)]
pub(crate) enum Error {
    /// The model (control crate) rejected a parameter or an argument.
    Model(ModelError),
    /// The plant simulator rejected an argument or its integration failed.
    Plant(PlantError),
    /// A bad argument value found by the bindings: `ValueError` with this message.
    Value(String),
    /// An argument of the wrong kind: `TypeError` with this message.
    Type(String),
    /// A numerical failure that is not the caller's fault: `RuntimeError` with this message.
    Runtime(String),
    /// An allocation the machine cannot satisfy: `MemoryError` with this message.
    Memory(String),
    /// An exception raised by Python itself (passed through unchanged).
    Python(PyErr),
}

/// The result type of the bindings.
pub(crate) type Result<T> = core::result::Result<T, Error>;

impl Error {
    /// A `ValueError` for the argument `name`: the message is `"{name} {what}"`.
    pub(crate) fn value(name: &str, what: impl core::fmt::Display) -> Self {
        Error::Value(format!("{name} {what}"))
    }

    /// A `TypeError` for the argument `name`: the message is `"{name} {what}"`.
    pub(crate) fn type_(name: &str, what: impl core::fmt::Display) -> Self {
        Error::Type(format!("{name} {what}"))
    }
}

impl From<ModelError> for Error {
    fn from(e: ModelError) -> Self {
        Error::Model(e)
    }
}

impl From<PlantError> for Error {
    fn from(e: PlantError) -> Self {
        Error::Plant(e)
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Python(e)
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            // ModelError's Display names the argument first ("m1 must be strictly positive").
            // A singular system only arises from non-physical inputs: still the caller's values.
            Error::Model(m) => PyValueError::new_err(m.to_string()),
            Error::Plant(p) => match p {
                PlantError::Model(m) => PyValueError::new_err(m.to_string()),
                // Bad arguments or settings: the message starts with their name.
                PlantError::NonFinite(_)
                | PlantError::OutOfRange(_)
                | PlantError::Integrate(IntegrateError::InvalidConfig(_)) => {
                    PyValueError::new_err(p.to_string())
                }
                // The integrator gave up (step size too small, step budget used up, ...).
                PlantError::Integrate(_) => PyRuntimeError::new_err(p.to_string()),
                PlantError::TooManySamples(_) => PyValueError::new_err(p.to_string()),
                PlantError::OutOfMemory(_) => PyMemoryError::new_err(p.to_string()),
            },
            Error::Value(msg) => PyValueError::new_err(msg),
            Error::Type(msg) => PyTypeError::new_err(msg),
            Error::Runtime(msg) => PyRuntimeError::new_err(msg),
            Error::Memory(msg) => PyMemoryError::new_err(msg),
            Error::Python(err) => err,
        }
    }
}

#[cfg(test)]
mod tests;
