//! `slidercrank-control`: the firmware half of `slidercrank`.
//!
//! `#![no_std]`, no `alloc`, fixed-step and generic over `f32`/`f64` (any
//! [`nalgebra::RealField`] + `Copy`). It holds the closed-chain slider-crank model
//! ([`model`]), the self-recurrent wavelet neural network ([`srwnn`]), the sliding-mode
//! observer and controller, the hybrid SRWNN + SMC controller and the baselines the paper
//! compares against.
//!
//! # Guarantees for firmware
//!
//! * **No panic path**: no constructor, `reset` or step of any controller, the observer, the
//!   model or the references can panic once optimised. Checked by `firmware/check.sh`
//!   (`make firmware`): the `panic-never` binary runs every controller in f32 and f64 on a
//!   Cortex-M4F and a Cortex-M0 with a panic handler that calls an undefined symbol, so it
//!   links only if the optimiser removed every panic call. Indices on the hot path are
//!   provably in bounds (e.g. the SRWNN's current state is selected by a `bool`).
//! * **f32 stays f32**: with `T = f32` nothing evaluates in `f64` (the elementary functions
//!   are the [`Real`] trait's `native_*` kernels); the same check fails if the f32-only
//!   firmware links a software double routine.
//! * **Faults, not crashes**: non-finite inputs give the held last output with a
//!   [`control::Fault`] code; every force is finite and within its limit
//!   (`tests/adversarial_inputs.rs`).
#![cfg_attr(not(any(test, doctest, feature = "std")), no_std)]

pub mod computed_torque;
pub mod control;
pub mod hybrid;
pub mod kernels;
pub mod model;
pub mod observed;
pub mod observer;
pub mod pid;
pub mod pil;
pub mod reference;
pub mod smc;
pub mod srwnn;
pub mod switching;
pub mod tuned_gains;
#[cfg(test)]
mod tuned_gains_tests;
pub mod wnn;

/// The nalgebra types of this crate's public API, re-exported so that a user needs no
/// nalgebra dependency of their own (and cannot pick one of another version): the model's
/// coordinates and velocities are [`Vector4`], its inertia matrix a [`Matrix4`], the
/// constraint Jacobian a [`Matrix3x4`], the constraint forces a [`Vector3`]. The whole crate
/// is `slidercrank_control::nalgebra`.
pub use nalgebra::{self, Matrix3x4, Matrix4, RealField, Vector3, Vector4};

#[cfg(test)]
mod test_support;

/// The scalar type every algorithm of this crate is generic over: `f32` or `f64`.
///
/// [`nalgebra::RealField`] + [`Copy`] (with nalgebra's `libm` feature both float types
/// implement it without `std`), plus the elementary functions the controllers, the observer
/// and the model evaluate on their hot paths, each computed in the type's own precision:
/// for `f32` by the single-precision [`kernels`] (libm's `sinf`/`cosf`/`asinf` compute in
/// `f64`, which a Cortex-M4F's FPU cannot do), for `f64` by `RealField` (libm, or the
/// platform's functions with `std`).
///
/// ```
/// use slidercrank_control::Real;
/// let (s, c) = 0.5f32.native_sin_cos();
/// assert!((s - 0.5f64.sin() as f32).abs() < 2e-7 && (c - 0.5f64.cos() as f32).abs() < 2e-7);
/// assert_eq!(4.0f32.native_sqrt(), 2.0);
/// ```
pub trait Real: nalgebra::RealField + Copy {
    /// `sin x`, rad.
    fn native_sin(self) -> Self;
    /// `cos x`, rad.
    fn native_cos(self) -> Self;
    /// `(sin x, cos x)`, rad.
    fn native_sin_cos(self) -> (Self, Self);
    /// `asin x` in `[-pi/2, pi/2]` (NaN outside `[-1, 1]`).
    fn native_asin(self) -> Self;
    /// `sqrt x` (NaN for `x < 0`).
    fn native_sqrt(self) -> Self;
    /// `exp x` (for `f32` the SRWNN's single-precision kernel; libm's `expf` uses `f64`).
    fn native_exp(self) -> Self;
}

impl Real for f32 {
    #[inline]
    fn native_sin(self) -> Self {
        kernels::sin(self)
    }
    #[inline]
    fn native_cos(self) -> Self {
        kernels::cos(self)
    }
    #[inline]
    fn native_sin_cos(self) -> (Self, Self) {
        kernels::sin_cos(self)
    }
    #[inline]
    fn native_asin(self) -> Self {
        kernels::asin(self)
    }
    #[inline]
    fn native_sqrt(self) -> Self {
        kernels::sqrt(self)
    }
    #[inline]
    fn native_exp(self) -> Self {
        srwnn::exp_f32(self)
    }
}

impl Real for f64 {
    #[inline]
    fn native_sin(self) -> Self {
        nalgebra::ComplexField::sin(self)
    }
    #[inline]
    fn native_cos(self) -> Self {
        nalgebra::ComplexField::cos(self)
    }
    #[inline]
    fn native_sin_cos(self) -> (Self, Self) {
        nalgebra::ComplexField::sin_cos(self)
    }
    #[inline]
    fn native_asin(self) -> Self {
        nalgebra::ComplexField::asin(self)
    }
    #[inline]
    fn native_sqrt(self) -> Self {
        nalgebra::ComplexField::sqrt(self)
    }
    #[inline]
    fn native_exp(self) -> Self {
        nalgebra::ComplexField::exp(self)
    }
}

/// Converts an `f64` constant into `T` (exact for `f64`, rounded for `f32`; cannot fail).
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}
