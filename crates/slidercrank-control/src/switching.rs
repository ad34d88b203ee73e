//! The switching function of a sliding-mode term, shared by the observer (eq. 7) and the
//! sliding-mode controller (eq. 36): the paper's sign function or a boundary-layer saturation.

use crate::control::{check_positive, ConfigError};
use crate::Real;

/// The switching function of a sliding-mode term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Switching<T> {
    /// `sgn(x)` with `sgn(0) = 0` (the paper).
    Sign,
    /// `sat(x / boundary_layer)`: linear inside `|x| < boundary_layer`, `sgn(x)` outside.
    Saturation {
        /// Half-width of the boundary layer, in the units of the switched variable; `> 0`.
        boundary_layer: T,
    },
}

impl<T: Real> Switching<T> {
    /// The switching function at `x`.
    #[inline]
    pub fn apply(&self, x: T) -> T {
        match *self {
            Switching::Sign => {
                if x > T::zero() {
                    T::one()
                } else if x < T::zero() {
                    -T::one()
                } else {
                    T::zero()
                }
            }
            Switching::Saturation { boundary_layer } => {
                // Comparisons rather than `max`/`min`, which are calls of `fmaxf`/`fminf` on
                // a Cortex-M (the same value for every input but NaN, which stays NaN here).
                let v = x / boundary_layer;
                if v > T::one() {
                    T::one()
                } else if v < -T::one() {
                    -T::one()
                } else {
                    v
                }
            }
        }
    }

    /// Checks the boundary layer (finite, `> 0`), naming it `name` in the error.
    pub fn validate(&self, name: &'static str) -> Result<(), ConfigError> {
        match *self {
            Switching::Sign => Ok(()),
            Switching::Saturation { boundary_layer } => check_positive(boundary_layer, name),
        }
    }
}
