//! `slidercrank-control`: the firmware half of `slidercrank`.
//!
//! `#![no_std]`, no `alloc`, fixed-step and generic over `f32`/`f64` (any
//! [`nalgebra::RealField`] + `Copy`). It holds the closed-chain slider-crank model
//! ([`model`]), the self-recurrent wavelet neural network ([`srwnn`]), the sliding-mode
//! observer and controller, the hybrid SRWNN + SMC controller and the baselines the paper
//! compares against.
#![cfg_attr(not(any(test, doctest, feature = "std")), no_std)]

pub mod computed_torque;
pub mod control;
pub mod hybrid;
pub mod model;
pub mod observer;
pub mod pid;
pub mod reference;
pub mod smc;
pub mod srwnn;
pub mod wnn;

#[cfg(test)]
mod test_support;

/// The scalar type every algorithm of this crate is generic over: `f32` or `f64`.
///
/// A blanket alias for [`nalgebra::RealField`] + [`Copy`]; with nalgebra's `libm` feature both
/// float types implement it without `std`.
pub trait Real: nalgebra::RealField + Copy {}
impl<T: nalgebra::RealField + Copy> Real for T {}

/// Converts an `f64` constant into `T` (exact for `f64`, rounded for `f32`; cannot fail).
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}
