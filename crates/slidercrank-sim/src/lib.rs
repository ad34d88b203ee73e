//! `slidercrank-sim`: the plant simulator for `slidercrank` (std).
//!
//! ODE integrators ([`integrate`]), the slider-crank plant driven by a zero-order-hold
//! force ([`plant`]), closed-loop runs with sample-and-hold control and the controller
//! presets ([`closed_loop`]), their metrics ([`metrics`]), the offline training loops of
//! the SRWNN with teacher data from the plant ([`train`]), and processor in the loop: the
//! firmware's controller on a target board or under QEMU ([`pil`]).

pub mod closed_loop;
pub mod integrate;
pub mod metrics;
pub mod pil;
pub mod plant;
pub mod train;

/// The controller crate this simulator runs, and the nalgebra types of the public API
/// (states and coordinates are [`Vector4`]), re-exported so that a user needs neither as a
/// dependency of their own.
pub use slidercrank_control::{self, nalgebra, Matrix3x4, Matrix4, RealField, Vector3, Vector4};
