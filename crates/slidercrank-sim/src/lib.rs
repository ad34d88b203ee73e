//! `slidercrank-sim`: the plant simulator for `slidercrank` (std).
//!
//! ODE integrators ([`integrate`]), the slider-crank plant driven by a zero-order-hold
//! force ([`plant`]), and (in later modules) closed-loop runs and training loops.

pub mod integrate;
pub mod plant;
pub mod closed_loop;
pub mod metrics;
pub mod train;
