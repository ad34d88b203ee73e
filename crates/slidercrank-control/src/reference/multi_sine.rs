//! A sum of sines about an offset: excitation and training trajectories.

use super::{check_inside, finite, Reference, ReferenceError};
use crate::model::SliderCrank;
use crate::Real;

/// `a_d(t) = offset + sum_i amplitudes[i] sin(omegas[i] t + phases[i])`, with `N` components
/// (a component of amplitude 0 is unused, so a fixed `N` holds fewer).
///
/// The stroke check uses the bound `offset -/+ sum_i |amplitudes[i]|`, which must lie strictly
/// inside the stroke (a conservative test: the sines may never line up).
///
/// ```
/// use slidercrank_control::reference::{MultiSine, Reference};
/// let r = MultiSine::new(0.3, [0.1, 0.05], [1.0, 3.0], [0.0, 0.5]).unwrap();
/// let (a, _, _) = r.slider(0.0);
/// assert!((a - (0.3 + 0.05 * 0.5f64.sin())).abs() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultiSine<T, const N: usize> {
    /// Mean slider position, m.
    pub offset: T,
    /// Amplitudes, m (>= 0).
    pub amplitudes: [T; N],
    /// Angular frequencies, rad/s (> 0).
    pub omegas: [T; N],
    /// Phases, rad.
    pub phases: [T; N],
}

impl<T: Real, const N: usize> MultiSine<T, N> {
    /// A multi-sine with checked parameters (finite, amplitudes >= 0, omegas > 0).
    pub fn new(
        offset: T,
        amplitudes: [T; N],
        omegas: [T; N],
        phases: [T; N],
    ) -> Result<Self, ReferenceError> {
        let r = MultiSine {
            offset,
            amplitudes,
            omegas,
            phases,
        };
        r.check_parameters()?;
        Ok(r)
    }

    fn check_parameters(&self) -> Result<(), ReferenceError> {
        finite(self.offset, "offset")?;
        for i in 0..N {
            finite(self.amplitudes[i], "amplitudes")?;
            finite(self.omegas[i], "omegas")?;
            finite(self.phases[i], "phases")?;
            if self.amplitudes[i] < T::zero() {
                return Err(ReferenceError::Negative("amplitudes"));
            }
            if self.omegas[i] <= T::zero() {
                return Err(ReferenceError::NotPositive("omegas"));
            }
            if !(self.amplitudes[i] * self.omegas[i] * self.omegas[i]).is_finite() {
                return Err(ReferenceError::AccelerationOverflows("omegas"));
            }
        }
        Ok(())
    }

    /// `sum_i |amplitudes[i]|`, m.
    pub(crate) fn amplitude_sum(&self) -> T {
        self.amplitudes
            .iter()
            .fold(T::zero(), |acc, &x| acc + x.abs())
    }
}

impl<T: Real, const N: usize> Reference<T> for MultiSine<T, N> {
    fn slider(&self, t: T) -> (T, T, T) {
        let (mut a, mut da, mut dda) = (self.offset, T::zero(), T::zero());
        for i in 0..N {
            let (amp, w) = (self.amplitudes[i], self.omegas[i]);
            if amp == T::zero() {
                continue;
            }
            let (s, co) = (w * t + self.phases[i]).native_sin_cos();
            a += amp * s;
            da += amp * w * co;
            dda -= amp * w * w * s;
        }
        (a, da, dda)
    }

    fn validate(&self, mech: &SliderCrank<T>) -> Result<(), ReferenceError> {
        self.check_parameters()?;
        let sum = self.amplitude_sum();
        check_inside(mech, "multi_sine", self.offset - sum, self.offset + sum)
    }

    fn peak_speed(&self) -> T {
        (0..N).fold(T::zero(), |acc, i| {
            acc + self.amplitudes[i].abs() * self.omegas[i]
        })
    }
}
