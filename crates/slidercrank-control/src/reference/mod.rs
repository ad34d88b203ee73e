//! Reference trajectories for the slider and the crank-angle reference the closed chain implies
//! for them.
//!
//! A [`Reference`] gives, at any time `t`, a [`ReferenceSample`]: the slider reference `a_d`
//! with its first two derivatives and the kinematically consistent crank angle, speed and
//! acceleration, which is what every controller of this crate takes. No heap, no state: a
//! sample depends on `t` only, so a controller can be restarted anywhere.
//!
//! | type                 | slider reference                                   |
//! |----------------------|----------------------------------------------------|
//! | [`SineReference`]    | `offset + amplitude sin(omega t)` (the paper's)    |
//! | [`PointToPoint`]     | rest-to-rest minimum-jerk (quintic) move           |
//! | [`MultiSine`]        | `offset + sum_i A_i sin(omega_i t + phi_i)`        |
//! | [`Sampled`]          | a borrowed table on a uniform grid, quintic Hermite |
//!
//! # Branch rule
//! The crank reference starts on the upper branch (`theta1` in `(0, pi)`, the spec's initial
//! state). A reference that stays strictly inside the stroke `(0, 2 l1)` keeps the crank on
//! that side of the dead centres for the whole run. A [`SineReference`] that reaches a dead
//! centre passes through it, as the paper's does: one reaching both dead centres turns the crank
//! continuously (one turn per period), one reaching only one of them swings the crank through
//! that dead centre and back. The other references must stay strictly inside the stroke (their
//! [`Reference::validate`] says so otherwise): without the sine's closed form, where the crank
//! is after a dead centre would depend on the history, which a stateless sample cannot know.
//!
//! Every reference is checked against the mechanism with [`Reference::validate`]; a reference
//! that leaves the stroke `[0, 2 l1]` is a [`ReferenceError::LeavesStroke`] naming it.
//!
//! ```
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_control::reference::{PointToPoint, Reference};
//! let mech = SliderCrank::<f64>::paper();
//! let r = PointToPoint::new(0.1, 0.5, 0.0, 1.5).unwrap();
//! r.validate(&mech).unwrap();
//! let s = r.sample(&mech, 0.75);
//! assert!((s.a - 0.3).abs() < 1e-12); // half-way at half time
//! assert!((mech.slider_position(s.theta1) - s.a).abs() < 1e-12);
//! ```

use core::fmt;

use crate::model::SliderCrank;
use crate::{c, Real};

mod multi_sine;
mod point_to_point;
mod sampled;
mod sine;
#[cfg(test)]
mod tests;

pub use multi_sine::MultiSine;
pub use point_to_point::PointToPoint;
pub use sampled::Sampled;
pub use sine::SineReference;

/// One sample of the reference: slider position, velocity, acceleration and the consistent
/// crank angle, speed and acceleration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceSample<T> {
    /// Time, s.
    pub t: T,
    /// Slider reference a_d, m.
    pub a: T,
    /// da_d/dt, m/s.
    pub da: T,
    /// d^2 a_d/dt^2, m/s^2.
    pub dda: T,
    /// Crank-angle reference theta1_d, rad (not wrapped).
    pub theta1: T,
    /// dtheta1_d/dt, rad/s.
    pub omega1: T,
    /// d^2 theta1_d/dt^2, rad/s^2.
    pub alpha1: T,
}

/// Why a reference was rejected. Each variant names the parameter (as the constructor spells
/// it) or the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReferenceError {
    /// The named parameter is NaN or infinite.
    NonFinite(&'static str),
    /// The named parameter must be strictly positive.
    NotPositive(&'static str),
    /// The named parameter must not be negative.
    Negative(&'static str),
    /// The named table has too few samples (at least 2).
    TooShort(&'static str),
    /// The named reference leaves the stroke `[0, 2 l1]` (bounds of the reference, m).
    LeavesStroke {
        /// The reference (`"sine"`, `"point_to_point"`, `"multi_sine"`, `"sampled"`).
        reference: &'static str,
        /// Lowest slider position the reference asks for, m (a bound for a multi-sine).
        low: f64,
        /// Highest slider position, m.
        high: f64,
        /// The stroke `2 l1`, m.
        stroke: f64,
    },
    /// The named reference reaches a dead centre (`a = 0` or `2 l1`), which only a
    /// [`SineReference`] may do (see the branch rule of [`crate::reference`]).
    ReachesDeadCentre(&'static str),
}

impl ReferenceError {
    /// The name of the offending parameter or reference.
    pub fn argument(&self) -> &'static str {
        match *self {
            ReferenceError::NonFinite(n)
            | ReferenceError::NotPositive(n)
            | ReferenceError::Negative(n)
            | ReferenceError::TooShort(n)
            | ReferenceError::ReachesDeadCentre(n) => n,
            ReferenceError::LeavesStroke { reference, .. } => reference,
        }
    }
}

impl fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ReferenceError::NonFinite(n) => write!(f, "{n} must be finite (got NaN or infinity)"),
            ReferenceError::NotPositive(n) => write!(f, "{n} must be > 0"),
            ReferenceError::Negative(n) => write!(f, "{n} must be >= 0"),
            ReferenceError::TooShort(n) => write!(f, "{n} must hold at least 2 samples"),
            ReferenceError::LeavesStroke {
                reference,
                low,
                high,
                stroke,
            } => write!(
                f,
                "{reference} reference leaves the stroke [0, {stroke}] m of the mechanism \
                 (it spans [{low}, {high}] m)"
            ),
            ReferenceError::ReachesDeadCentre(n) => write!(
                f,
                "{n} reference reaches a dead centre (a = 0 or 2 l1); it must stay strictly \
                 inside the stroke (only a sine reference may pass through a dead centre)"
            ),
        }
    }
}

/// A slider reference and the crank reference it implies on a mechanism.
///
/// Implementors give the slider trajectory ([`Reference::slider`]) and its validation; the
/// crank reference of [`Reference::sample`] defaults to the upper branch, which is right for
/// every reference that stays strictly inside the stroke.
pub trait Reference<T: Real> {
    /// Slider position, velocity and acceleration `(a_d, da_d, dda_d)` at time `t` (m, m/s,
    /// m/s^2).
    fn slider(&self, t: T) -> (T, T, T);

    /// Checks the reference against the mechanism: it must stay inside the stroke (and, except
    /// for a sine, away from the dead centres).
    fn validate(&self, mech: &SliderCrank<T>) -> Result<(), ReferenceError>;

    /// An upper bound of `|da_d/dt|`, m/s (the base of the observer's percentage error).
    fn peak_speed(&self) -> T;

    /// The full reference sample at time `t` (the crank on the upper branch by default).
    fn sample(&self, mech: &SliderCrank<T>, t: T) -> ReferenceSample<T> {
        let (a, da, dda) = self.slider(t);
        upper_branch_sample(mech, t, a, da, dda)
    }

    /// The reference-consistent initial plant state `(theta1(0), omega1(0))`: on the reference
    /// at `t = 0`, on the upper branch, with the slider velocity matched.
    fn initial_state(&self, mech: &SliderCrank<T>) -> (T, T) {
        let s = self.sample(mech, T::zero());
        (s.theta1, s.omega1)
    }
}

/// The crank reference on the upper branch for a slider reference strictly inside the stroke:
/// `theta1 = theta_up(a)`, `omega1 = da / a'`, `alpha1 = (dda - a'' omega1^2) / a'`.
///
/// `a` is clamped into the stroke for the kinematics (an interpolated table may overshoot its
/// samples by rounding); a' is bounded away from zero there by the validation.
pub(crate) fn upper_branch_sample<T: Real>(
    mech: &SliderCrank<T>,
    t: T,
    a: T,
    da: T,
    dda: T,
) -> ReferenceSample<T> {
    let stroke = mech.stroke();
    let a_in = a.max(T::zero()).min(stroke);
    let (theta1, s1, c1) = mech.theta_from_slider_parts_sin_cos(a_in, stroke - a_in, true);
    let r = mech.reduced_sin_cos(s1, c1);
    // Keep the division finite even for an unvalidated reference at a dead centre.
    let tiny = T::default_epsilon() * mech.params().l1;
    let den = if r.da.abs() > tiny {
        r.da
    } else if r.da < T::zero() {
        -tiny
    } else {
        tiny
    };
    let omega1 = da / den;
    let alpha1 = (dda - r.dda * omega1 * omega1) / den;
    ReferenceSample {
        t,
        a,
        da,
        dda,
        theta1,
        omega1,
        alpha1,
    }
}

/// Checks that `[low, high]` lies strictly inside the stroke of `mech` (the references other
/// than the sine), naming the reference `name` otherwise.
pub(crate) fn check_inside<T: Real>(
    mech: &SliderCrank<T>,
    name: &'static str,
    low: T,
    high: T,
) -> Result<(), ReferenceError> {
    let stroke = mech.stroke();
    if low < T::zero() || high > stroke {
        return Err(ReferenceError::LeavesStroke {
            reference: name,
            low: to_f64(low),
            high: to_f64(high),
            stroke: to_f64(stroke),
        });
    }
    // Within 1e-6 of the stroke of a dead centre the crank speed da/a' is unbounded.
    let margin = c::<T>(1e-6) * stroke;
    if low <= margin || high >= stroke - margin {
        return Err(ReferenceError::ReachesDeadCentre(name));
    }
    Ok(())
}

/// Checks that `v` is finite, naming it.
pub(crate) fn finite<T: Real>(v: T, name: &'static str) -> Result<T, ReferenceError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ReferenceError::NonFinite(name))
    }
}

/// `x` as an `f64` (for error messages).
pub(crate) fn to_f64<T: Real>(x: T) -> f64 {
    nalgebra::try_convert::<T, f64>(x).unwrap_or(f64::NAN)
}
