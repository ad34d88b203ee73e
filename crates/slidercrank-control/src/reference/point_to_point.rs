//! A rest-to-rest point-to-point move of the slider (minimum-jerk quintic).

use super::{check_inside, finite, Reference, ReferenceError};
use crate::model::SliderCrank;
use crate::{c, Real};

/// A rest-to-rest move from `start` to `end` (m), beginning at `t_start` and lasting `duration`
/// (s), holding `start` before and `end` after.
///
/// The profile is the minimum-jerk quintic `s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`,
/// `tau = (t - t_start) / duration`: position, velocity and acceleration are continuous
/// (velocity and acceleration zero at both ends), the jerk jumps at the ends. Peak speed
/// `1.875 |end - start| / duration` at mid-move.
///
/// ```
/// use slidercrank_control::reference::{PointToPoint, Reference};
/// let r = PointToPoint::<f64>::new(0.1, 0.5, 0.0, 1.5).unwrap();
/// assert_eq!(r.slider(-1.0), (0.1, 0.0, 0.0));
/// assert_eq!(r.slider(2.0), (0.5, 0.0, 0.0));
/// assert!((r.peak_speed() - 1.875 * 0.4 / 1.5).abs() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointToPoint<T> {
    /// Slider position before the move, m.
    pub start: T,
    /// Slider position after the move, m.
    pub end: T,
    /// Time the move begins, s.
    pub t_start: T,
    /// Duration of the move, s (> 0).
    pub duration: T,
}

impl<T: Real> PointToPoint<T> {
    /// A move with checked parameters (finite, duration > 0); whether it fits a mechanism's
    /// stroke is [`Reference::validate`]'s business.
    pub fn new(start: T, end: T, t_start: T, duration: T) -> Result<Self, ReferenceError> {
        let r = PointToPoint {
            start,
            end,
            t_start,
            duration,
        };
        r.check_parameters()?;
        Ok(r)
    }

    fn check_parameters(&self) -> Result<(), ReferenceError> {
        finite(self.start, "start")?;
        finite(self.end, "end")?;
        finite(self.t_start, "t_start")?;
        finite(self.duration, "duration")?;
        if self.duration <= T::zero() {
            return Err(ReferenceError::NotPositive("duration"));
        }
        Ok(())
    }
}

impl<T: Real> Reference<T> for PointToPoint<T> {
    fn slider(&self, t: T) -> (T, T, T) {
        let zero = T::zero();
        let tau = (t - self.t_start) / self.duration;
        if tau <= zero {
            return (self.start, zero, zero);
        }
        if tau >= T::one() {
            return (self.end, zero, zero);
        }
        let d = self.end - self.start;
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let s = t3 * (c::<T>(10.0) + tau * (c::<T>(-15.0) + c::<T>(6.0) * tau));
        let ds = c::<T>(30.0) * t2 * (T::one() + tau * (c::<T>(-2.0) + tau));
        let dds = c::<T>(60.0) * tau * (T::one() + tau * (c::<T>(-3.0) + c::<T>(2.0) * tau));
        let inv = T::one() / self.duration;
        (self.start + d * s, d * ds * inv, d * dds * inv * inv)
    }

    fn validate(&self, mech: &SliderCrank<T>) -> Result<(), ReferenceError> {
        self.check_parameters()?;
        check_inside(
            mech,
            "point_to_point",
            self.start.min(self.end),
            self.start.max(self.end),
        )
    }

    fn peak_speed(&self) -> T {
        c::<T>(1.875) * (self.end - self.start).abs() / self.duration
    }
}
