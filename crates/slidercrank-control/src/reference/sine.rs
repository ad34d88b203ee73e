//! The sinusoidal slider reference (the paper's) and its crank reference through dead centres.

use super::{finite, to_f64, Reference, ReferenceError, ReferenceSample};
use crate::model::SliderCrank;
use crate::{c, Real};

/// A sinusoidal slider reference `a_d(t) = offset + amplitude sin(omega t)`.
///
/// The paper's reference `0.3 sin(2.5133 t) + 0.3` m spans the full stroke `[0, 2 l1]`, so the
/// crank must turn continuously through both dead centres (clockwise, one turn per period) to
/// follow it. Any other offset and amplitude inside the stroke is allowed: a sine that stays
/// inside keeps the crank on the upper branch, one that reaches one dead centre swings the crank
/// through it and back (branch rule: [`crate::reference`]).
///
/// ```
/// use slidercrank_control::model::SliderCrank;
/// use slidercrank_control::reference::SineReference;
/// let mech = SliderCrank::<f64>::paper();
/// let r = SineReference::paper();
/// let s = r.sample(&mech, 0.0);
/// assert!((s.a - 0.3).abs() < 1e-15);
/// assert!(s.omega1 < 0.0); // the crank turns clockwise
/// // The crank reference reproduces the slider reference through the kinematics.
/// let later = r.sample(&mech, 3.7);
/// assert!((mech.slider_position(later.theta1) - later.a).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineReference<T> {
    /// Mean slider position, m.
    pub offset: T,
    /// Amplitude, m (>= 0).
    pub amplitude: T,
    /// Angular frequency, rad/s (> 0).
    pub omega: T,
}

/// Which dead centres a sine reaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reach {
    None,
    Top,
    Bottom,
    Both,
}

impl<T: Real> SineReference<T> {
    /// The paper's reference: `0.3 sin(2.5133 t) + 0.3` m.
    pub fn paper() -> Self {
        SineReference {
            offset: c(0.3),
            amplitude: c(0.3),
            omega: c(2.5133),
        }
    }

    /// A reference with checked parameters (finite, amplitude >= 0, omega > 0); whether it fits
    /// a mechanism's stroke is [`Reference::validate`]'s business.
    pub fn new(offset: T, amplitude: T, omega: T) -> Result<Self, ReferenceError> {
        let r = SineReference {
            offset,
            amplitude,
            omega,
        };
        r.check_parameters()?;
        Ok(r)
    }

    fn check_parameters(&self) -> Result<(), ReferenceError> {
        finite(self.offset, "offset")?;
        finite(self.amplitude, "amplitude")?;
        finite(self.omega, "omega")?;
        if self.amplitude < T::zero() {
            return Err(ReferenceError::Negative("amplitude"));
        }
        if self.omega <= T::zero() {
            return Err(ReferenceError::NotPositive("omega"));
        }
        if !(self.amplitude * self.omega * self.omega).is_finite() {
            return Err(ReferenceError::AccelerationOverflows("omega"));
        }
        Ok(())
    }

    /// Slider position, velocity and acceleration at time `t`.
    pub fn slider(&self, t: T) -> (T, T, T) {
        let (s, co) = (self.omega * t).native_sin_cos();
        self.slider_from_phase(s, co)
    }

    /// [`SineReference::slider`] from the sine and cosine of the phase `omega t`.
    fn slider_from_phase(&self, s: T, co: T) -> (T, T, T) {
        let w = self.omega;
        (
            self.offset + self.amplitude * s,
            self.amplitude * w * co,
            -self.amplitude * w * w * s,
        )
    }

    /// Tolerance on reaching a dead centre, m: within it the sine counts as reaching it.
    fn tol(mech: &SliderCrank<T>) -> T {
        c::<T>(1e-6) * mech.stroke()
    }

    fn reach(&self, mech: &SliderCrank<T>) -> Reach {
        let tol = Self::tol(mech);
        let bottom = self.offset - self.amplitude <= tol;
        let top = self.offset + self.amplitude >= mech.stroke() - tol;
        match (top, bottom) {
            (true, true) => Reach::Both,
            (true, false) => Reach::Top,
            (false, true) => Reach::Bottom,
            (false, false) => Reach::None,
        }
    }

    /// Whether the reference spans the full stroke of `mech`, so that the crank must rotate.
    pub fn is_full_stroke(&self, mech: &SliderCrank<T>) -> bool {
        self.reach(mech) == Reach::Both
    }

    /// The full reference sample at time `t`.
    ///
    /// The crank reference starts on the upper branch (theta1 in (0, pi)). For a full-stroke
    /// reference it then rotates continuously (clockwise for a rising start); for one that
    /// reaches one dead centre it passes through it onto the other branch and back at the next
    /// visit; otherwise it stays on the upper branch. Where a' = da/dtheta1 is too small to
    /// divide by (within a few micro-radians of a dead centre in f64), the speed comes from the
    /// limit `omega1^2 = a_d'' / a''` with the sign of the passage, and the acceleration is its
    /// dead-centre value 0 (the crank motion is odd about the passage).
    pub fn sample(&self, mech: &SliderCrank<T>, t: T) -> ReferenceSample<T> {
        let zero = T::zero();
        let one = T::one();
        let two = c::<T>(2.0);
        let w = self.omega;
        let phi = w * t;
        let (sp, cp) = phi.native_sin_cos();
        let (a, da, dda) = self.slider_from_phase(sp, cp);
        let reach = self.reach(mech);
        // Distances to the top and from the bottom dead centre from the phase, as
        // A (1 - sin) and A (1 + sin), not as 2 l1 - a_d and a_d: near a dead centre those
        // differences cancel and so would theta1_d. The smaller of 1 -/+ sin is cos^2 over the
        // larger, which has no cancellation. A dead centre the sine reaches (within the
        // tolerance) is reached exactly, so the crank passes it continuously.
        let cp2 = cp * cp;
        let (one_minus, one_plus) = if sp >= zero {
            let op = one + sp;
            (cp2 / op, op)
        } else {
            let om = one - sp;
            (om, cp2 / om)
        };
        let top_gap = match reach {
            Reach::Top | Reach::Both => zero,
            _ => mech.stroke() - self.offset - self.amplitude,
        };
        let bottom_gap = match reach {
            Reach::Bottom | Reach::Both => zero,
            _ => self.offset - self.amplitude,
        };
        let to_top = top_gap + self.amplitude * one_minus;
        let a_in = (bottom_gap + self.amplitude * one_plus)
            .max(zero)
            .min(mech.stroke());
        let (up, s_up, c_up) =
            mech.theta_from_slider_parts_sin_cos(a_in, to_top.max(zero).min(mech.stroke()), true);
        let pi = T::pi();
        let half_pi = pi / two;
        let two_pi = two * pi;
        let odd = |x: T| (x - two * (x / two).floor()) != zero;
        // Branch and, for the dead-centre limit, the sign of the crank speed. The sine and
        // cosine of theta1 follow from those of `up`, so no trigonometry is needed.
        let (theta1, s1, c1, passage_sign) = match reach {
            Reach::Both => {
                // theta1 = up - (h + 1) pi (h odd) or -up - h pi (h even).
                let h = ((phi - half_pi) / pi).floor();
                if odd(h) {
                    (up - (h + one) * pi, s_up, c_up, -one)
                } else {
                    (-up - h * pi, -s_up, c_up, -one)
                }
            }
            Reach::Top => {
                // Passages at phi = pi/2 + 2 pi j: upper -> lower (theta1 falling) for even j.
                let j = ((phi - half_pi) / two_pi).floor() + one;
                let nearest = ((phi - half_pi) / two_pi).round();
                let sign = if odd(nearest) { one } else { -one };
                if odd(j) {
                    (-up, -s_up, c_up, sign)
                } else {
                    (up, s_up, c_up, sign)
                }
            }
            Reach::Bottom => {
                // Passages at phi = 3 pi/2 + 2 pi j: through pi upwards for even j.
                let three_half_pi = c::<T>(3.0) * half_pi;
                let j = ((phi - three_half_pi) / two_pi).floor() + one;
                let nearest = ((phi - three_half_pi) / two_pi).round();
                let sign = if odd(nearest) { -one } else { one };
                if odd(j) {
                    (two_pi - up, -s_up, c_up, sign)
                } else {
                    (up, s_up, c_up, sign)
                }
            }
            Reach::None => (up, s_up, c_up, -one),
        };
        let r = mech.reduced_sin_cos(s1, c1);
        let eps = T::default_epsilon().native_sqrt() * mech.params().l1;
        let (omega1, alpha1) = if r.da.abs() > eps {
            let w = da / r.da;
            (w, (dda - r.dda * w * w) / r.da)
        } else {
            let w2 = (dda / r.dda).max(zero);
            (passage_sign * w2.native_sqrt(), zero)
        };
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

    /// The reference-consistent initial plant state `(theta1(0), omega1(0))` of the spec:
    /// a(0) on the upper branch and da/dt(0) matched.
    pub fn initial_state(&self, mech: &SliderCrank<T>) -> (T, T) {
        let s = self.sample(mech, T::zero());
        (s.theta1, s.omega1)
    }
}

impl<T: Real> Reference<T> for SineReference<T> {
    fn slider(&self, t: T) -> (T, T, T) {
        SineReference::slider(self, t)
    }

    fn validate(&self, mech: &SliderCrank<T>) -> Result<(), ReferenceError> {
        self.check_parameters()?;
        let tol = Self::tol(mech);
        let (low, high) = (self.offset - self.amplitude, self.offset + self.amplitude);
        if low < -tol || high > mech.stroke() + tol {
            return Err(ReferenceError::LeavesStroke {
                reference: "sine",
                low: to_f64(low),
                high: to_f64(high),
                stroke: to_f64(mech.stroke()),
            });
        }
        Ok(())
    }

    fn peak_speed(&self) -> T {
        self.amplitude * self.omega
    }

    fn sample(&self, mech: &SliderCrank<T>, t: T) -> ReferenceSample<T> {
        SineReference::sample(self, mech, t)
    }
}

impl<T: Real> Default for SineReference<T> {
    fn default() -> Self {
        Self::paper()
    }
}
