//! A borrowed table of slider positions on a uniform time grid (replay from flash).

use super::{check_inside, finite, Reference, ReferenceError};
use crate::model::SliderCrank;
use crate::{c, Real};

/// Slider positions `values[k]` at `t0 + k dt`, interpolated by a quintic Hermite spline.
///
/// At each sample the spline takes the value of the table, the velocity of the central
/// difference `(a[k+1] - a[k-1]) / (2 dt)` and the acceleration of the second difference
/// `(a[k+1] - 2 a[k] + a[k-1]) / dt^2` (one-sided second-order differences at the ends), so the
/// position, velocity and acceleration are continuous (C2) and a quadratic is reproduced
/// exactly; no table of spline coefficients is needed (no heap, nothing to solve). Before `t0`
/// and after the last sample the reference holds the end value at rest: a table meant to be
/// replayed smoothly starts and ends at rest.
///
/// ```
/// use slidercrank_control::reference::{Reference, Sampled};
/// let table = [0.2, 0.2, 0.25, 0.3, 0.3];
/// let r = Sampled::new(0.0, 0.5, &table).unwrap();
/// assert_eq!(r.slider(1.0).0, 0.25);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampled<'a, T> {
    /// Time of the first sample, s.
    pub t0: T,
    /// Grid spacing, s (> 0).
    pub dt: T,
    /// The slider positions, m (at least 2).
    pub values: &'a [T],
}

impl<'a, T: Real> Sampled<'a, T> {
    /// A table with checked parameters (finite, dt > 0, at least 2 finite values).
    pub fn new(t0: T, dt: T, values: &'a [T]) -> Result<Self, ReferenceError> {
        let r = Sampled { t0, dt, values };
        r.check_parameters()?;
        Ok(r)
    }

    fn check_parameters(&self) -> Result<(), ReferenceError> {
        finite(self.t0, "t0")?;
        finite(self.dt, "dt")?;
        if self.dt <= T::zero() {
            return Err(ReferenceError::NotPositive("dt"));
        }
        if self.values.len() < 2 {
            return Err(ReferenceError::TooShort("values"));
        }
        for &v in self.values {
            finite(v, "values")?;
        }
        Ok(())
    }

    /// Position, velocity and acceleration estimates at sample `k`.
    fn knot(&self, k: usize) -> (T, T, T) {
        let a = self.values;
        let n = a.len();
        let h = self.dt;
        let two = c::<T>(2.0);
        if n == 2 {
            return (a[k], (a[1] - a[0]) / h, T::zero());
        }
        let (v, acc) = if k == 0 {
            (
                (c::<T>(-3.0) * a[0] + c::<T>(4.0) * a[1] - a[2]) / (two * h),
                (a[0] - two * a[1] + a[2]) / (h * h),
            )
        } else if k == n - 1 {
            (
                (c::<T>(3.0) * a[n - 1] - c::<T>(4.0) * a[n - 2] + a[n - 3]) / (two * h),
                (a[n - 1] - two * a[n - 2] + a[n - 3]) / (h * h),
            )
        } else {
            (
                (a[k + 1] - a[k - 1]) / (two * h),
                (a[k + 1] - two * a[k] + a[k - 1]) / (h * h),
            )
        };
        (a[k], v, acc)
    }
}

impl<T: Real> Reference<T> for Sampled<'_, T> {
    fn slider(&self, t: T) -> (T, T, T) {
        let zero = T::zero();
        let n = self.values.len();
        if n < 2 {
            let v = self.values.first().copied().unwrap_or(zero);
            return (v, zero, zero);
        }
        let x = (t - self.t0) / self.dt;
        let last = c::<T>((n - 1) as f64);
        if x >= last {
            return (self.values[n - 1], zero, zero);
        }
        // Before the table, and a NaN time (every comparison with it is false).
        if x.partial_cmp(&zero) != Some(core::cmp::Ordering::Greater) {
            return (self.values[0], zero, zero);
        }
        let kf = x.floor();
        let k = (nalgebra::try_convert::<T, f64>(kf).unwrap_or(0.0) as usize).min(n - 2);
        let u = x - c::<T>(k as f64);
        let (p0, v0, a0) = self.knot(k);
        let (p1, v1, a1) = self.knot(k + 1);
        let h = self.dt;
        let (v0, v1, a0, a1) = (v0 * h, v1 * h, a0 * h * h, a1 * h * h);
        let (u2, u3) = (u * u, u * u * u);
        let (u4, u5) = (u3 * u, u3 * u2);
        let f = c::<T>;
        let half = f(0.5);
        // Quintic Hermite basis on [0, 1] and its first two derivatives.
        let h0 = T::one() - f(10.0) * u3 + f(15.0) * u4 - f(6.0) * u5;
        let h1 = u - f(6.0) * u3 + f(8.0) * u4 - f(3.0) * u5;
        let h2 = half * (u2 - f(3.0) * u3 + f(3.0) * u4 - u5);
        let h3 = f(10.0) * u3 - f(15.0) * u4 + f(6.0) * u5;
        let h4 = f(-4.0) * u3 + f(7.0) * u4 - f(3.0) * u5;
        let h5 = half * (u3 - f(2.0) * u4 + u5);
        let d0 = f(-30.0) * u2 + f(60.0) * u3 - f(30.0) * u4;
        let d1 = T::one() - f(18.0) * u2 + f(32.0) * u3 - f(15.0) * u4;
        let d2 = half * (f(2.0) * u - f(9.0) * u2 + f(12.0) * u3 - f(5.0) * u4);
        let d4 = f(-12.0) * u2 + f(28.0) * u3 - f(15.0) * u4;
        let d5 = half * (f(3.0) * u2 - f(8.0) * u3 + f(5.0) * u4);
        let e0 = f(-60.0) * u + f(180.0) * u2 - f(120.0) * u3;
        let e1 = f(-36.0) * u + f(96.0) * u2 - f(60.0) * u3;
        let e2 = half * (f(2.0) - f(18.0) * u + f(36.0) * u2 - f(20.0) * u3);
        let e4 = f(-24.0) * u + f(84.0) * u2 - f(60.0) * u3;
        let e5 = half * (f(6.0) * u - f(24.0) * u2 + f(20.0) * u3);
        // h3 = 1 - h0 and its derivatives are those of h0 negated.
        let a = h0 * p0 + h1 * v0 + h2 * a0 + h3 * p1 + h4 * v1 + h5 * a1;
        let da = d0 * (p0 - p1) + d1 * v0 + d2 * a0 + d4 * v1 + d5 * a1;
        let dda = e0 * (p0 - p1) + e1 * v0 + e2 * a0 + e4 * v1 + e5 * a1;
        (a, da / h, dda / (h * h))
    }

    fn validate(&self, mech: &SliderCrank<T>) -> Result<(), ReferenceError> {
        self.check_parameters()?;
        let (mut lo, mut hi) = (self.values[0], self.values[0]);
        for &v in self.values {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        check_inside(mech, "sampled", lo, hi)
    }

    fn peak_speed(&self) -> T {
        (0..self.values.len()).fold(T::zero(), |acc, k| acc.max(self.knot(k).1.abs()))
    }
}
