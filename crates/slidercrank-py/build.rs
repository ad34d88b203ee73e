//! Build script of the bindings.
//!
//! Without PyO3's (deprecated) `extension-module` feature, a plain `cargo build`/`cargo test`
//! links the test binaries against libpython. Point their run-time search path at the
//! interpreter's library folder, so `cargo test --workspace` runs wherever that interpreter's
//! libpython lives (pyenv, a venv's base, ...), not only where it is on the default loader path.
//! When maturin builds the extension module (it sets `PYO3_BUILD_EXTENSION_MODULE`), PyO3 does
//! not link libpython and this adds nothing.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
