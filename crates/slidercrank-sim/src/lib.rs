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
