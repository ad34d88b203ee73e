//! PyO3 bindings: the `slidercrank._native` extension module.
//!
//! Each submodule binds one part of the Rust crates and registers its classes and
//! functions through a `register` function, so the parts stay independent.

use pyo3::prelude::*;

mod arrays;
mod batch;
mod closed_loop;
mod controller;
mod design;
mod errors;
mod mechanism;
mod memory;
mod network;
mod pil;
mod reference;
mod scenario;
mod simulation;

/// The native module `slidercrank._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    mechanism::register(m)?;
    network::register(m)?;
    simulation::register(m)?;
    closed_loop::register(m)?;
    controller::register(m)?;
    batch::register(m)?;
    reference::register(m)?;
    memory::register(m)?;
    design::register(m)?;
    scenario::register(m)?;
    pil::register(m)?;
    Ok(())
}
