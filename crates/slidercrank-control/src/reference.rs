//! Reference trajectories: the paper's sinusoidal slider reference and the crank-angle
//! reference that the closed chain implies for it.
//!
//! The paper's reference `a_d(t) = 0.3 sin(2.5133 t) + 0.3` m spans the full stroke `[0, 2 l1]`,
//! so the crank must turn continuously through both dead centres (clockwise, one turn per
//! period) to follow it. [`SineReference::sample`] gives the slider reference and the
//! kinematically consistent crank reference `theta1_d(t)`, continuous through whole turns.
//!
//! ```
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_control::reference::SineReference;
//! let mech = SliderCrank::<f64>::paper();
//! let r = SineReference::paper();
//! let s = r.sample(&mech, 0.0);
//! assert!((s.a - 0.3).abs() < 1e-15);
//! assert!(s.omega1 < 0.0); // the crank turns clockwise
//! // The crank reference reproduces the slider reference through the kinematics.
//! let later = r.sample(&mech, 3.7);
//! assert!((mech.slider_position(later.theta1) - later.a).abs() < 1e-12);
//! ```

use crate::model::{ModelError, SliderCrank};
use crate::{c, Real};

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

/// A sinusoidal slider reference `a_d(t) = offset + amplitude sin(omega t)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineReference<T> {
    /// Mean slider position, m.
    pub offset: T,
    /// Amplitude, m.
    pub amplitude: T,
    /// Angular frequency, rad/s.
    pub omega: T,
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

    /// A reference with checked parameters (finite, amplitude >= 0, omega > 0).
    pub fn new(offset: T, amplitude: T, omega: T) -> Result<Self, ModelError> {
        for (v, n) in [
            (offset, "offset"),
            (amplitude, "amplitude"),
            (omega, "omega"),
        ] {
            if !v.is_finite() {
                return Err(ModelError::NonFinite(n));
            }
        }
        if amplitude < T::zero() {
            return Err(ModelError::Negative("amplitude"));
        }
        if omega <= T::zero() {
            return Err(ModelError::NotPositive("omega"));
        }
        Ok(SineReference {
            offset,
            amplitude,
            omega,
        })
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

    /// Whether the reference spans the full stroke of `mech`, so that the crank must rotate.
    pub fn is_full_stroke(&self, mech: &SliderCrank<T>) -> bool {
        let tol = c::<T>(1e-6) * mech.stroke();
        self.offset - self.amplitude <= tol && self.offset + self.amplitude >= mech.stroke() - tol
    }

    /// The full reference sample at time `t`.
    ///
    /// The crank reference starts on the upper branch (theta1 in (0, pi)). For a full-stroke
    /// reference it then rotates continuously (clockwise for a rising start); otherwise it stays
    /// on the upper branch. Where a' = da/dtheta1 is too small to divide by (within a few
    /// micro-radians of a dead centre in f64), the speed comes from the limit
    /// `omega1^2 = a_d'' / a''` and the acceleration is taken as its dead-centre value 0.
    pub fn sample(&self, mech: &SliderCrank<T>, t: T) -> ReferenceSample<T> {
        let zero = T::zero();
        let one = T::one();
        let w = self.omega;
        let (sp, cp) = (w * t).native_sin_cos();
        let (a, da, dda) = self.slider_from_phase(sp, cp);
        // Distances to the top and from the bottom dead centre from the phase, as
        // A (1 - sin) and A (1 + sin), not as 2 l1 - a_d and a_d: near a dead centre those
        // differences cancel and so would theta1_d. The smaller of 1 -/+ sin is cos^2 over the
        // larger, which has no cancellation.
        let cp2 = cp * cp;
        let (one_minus, one_plus) = if sp >= zero {
            let op = one + sp;
            (cp2 / op, op)
        } else {
            let om = one - sp;
            (om, cp2 / om)
        };
        let to_top = (mech.stroke() - self.offset - self.amplitude) + self.amplitude * one_minus;
        let a_in = (self.offset - self.amplitude + self.amplitude * one_plus)
            .max(zero)
            .min(mech.stroke());
        let (up, s_up, c_up) =
            mech.theta_from_slider_parts_sin_cos(a_in, to_top.max(zero).min(mech.stroke()), true);
        let pi = T::pi();
        // theta1 = up - (h + 1) pi or -up - h pi: sin and cos follow from those of `up`
        // (h + 1 even in the first case, h even in the second), so no trigonometry is needed.
        let (theta1, s1, c1) = if self.is_full_stroke(mech) {
            let phase = w * t - pi * c::<T>(0.5);
            let h = (phase / pi).floor();
            let two = c::<T>(2.0);
            let odd = (h - two * (h / two).floor()) != zero;
            if odd {
                (up - (h + one) * pi, s_up, c_up)
            } else {
                (-up - h * pi, -s_up, c_up)
            }
        } else {
            (up, s_up, c_up)
        };
        let r = mech.reduced_sin_cos(s1, c1);
        let eps = T::default_epsilon().native_sqrt() * mech.params().l1;
        let (omega1, alpha1) = if r.da.abs() > eps {
            let w = da / r.da;
            (w, (dda - r.dda * w * w) / r.da)
        } else {
            let w2 = (dda / r.dda).max(zero);
            // In the full-stroke case the crank runs clockwise when the slider rises from
            // the upper branch; the sign below follows the branch logic above.
            (-w2.native_sqrt(), zero)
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

impl<T: Real> Default for SineReference<T> {
    fn default() -> Self {
        Self::paper()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The crank reference reproduces the slider reference, is continuous through whole turns
    /// (one clockwise turn per period), and its speed and acceleration match central
    /// differences of the angle, including across the dead centres.
    #[test]
    fn crank_reference_consistent_f64() {
        let mech = SliderCrank::<f64>::paper();
        let r = SineReference::<f64>::paper();
        let period = 2.0 * core::f64::consts::PI / r.omega;
        let h = 1e-5;
        let mut prev = r.sample(&mech, 0.0).theta1;
        let n = 20_000;
        for i in 1..=n {
            let t = 10.0 * i as f64 / n as f64;
            let s = r.sample(&mech, t);
            assert!(
                (mech.slider_position(s.theta1) - s.a).abs() < 1e-12,
                "t={t}"
            );
            // Continuity: the crank moves by at most max|omega| * dt per sample.
            assert!(
                (s.theta1 - prev).abs() < 4.0 * 10.0 / n as f64,
                "jump at t={t}"
            );
            prev = s.theta1;
            let (sp, sm) = (r.sample(&mech, t + h), r.sample(&mech, t - h));
            let w_fd = (sp.theta1 - sm.theta1) / (2.0 * h);
            let a_fd = (sp.omega1 - sm.omega1) / (2.0 * h);
            assert!(
                (w_fd - s.omega1).abs() < 1e-6,
                "omega at t={t}: {w_fd} vs {}",
                s.omega1
            );
            assert!(
                (a_fd - s.alpha1).abs() < 1e-3,
                "alpha at t={t}: {a_fd} vs {}",
                s.alpha1
            );
            assert!(s.omega1 < 0.0);
        }
        // One clockwise turn per period.
        let turn = r.sample(&mech, period).theta1 - r.sample(&mech, 0.0).theta1;
        assert!((turn + 2.0 * core::f64::consts::PI).abs() < 1e-9);
    }

    #[test]
    fn crank_reference_exactly_at_dead_centre() {
        let mech = SliderCrank::<f64>::paper();
        let r = SineReference::<f64>::paper();
        // Top dead centre at omega t = pi/2, bottom at 3 pi/2.
        for (phase, theta) in [(0.5, 0.0), (1.5, -core::f64::consts::PI)] {
            let t = phase * core::f64::consts::PI / r.omega;
            let s = r.sample(&mech, t);
            assert!((s.theta1 - theta).abs() < 1e-6);
            assert!(s.omega1.is_finite() && s.omega1 < 0.0 && s.alpha1.is_finite());
        }
    }

    #[test]
    fn crank_reference_f32() {
        let mech = SliderCrank::<f32>::paper();
        let r = SineReference::<f32>::paper();
        for i in 0..2000 {
            let t = i as f32 * 0.005;
            let s = r.sample(&mech, t);
            assert!((mech.slider_position(s.theta1) - s.a).abs() < 1e-5);
            assert!(s.omega1.is_finite() && s.alpha1.is_finite());
        }
    }

    #[test]
    fn paper_initial_state() {
        let mech = SliderCrank::<f64>::paper();
        let r = SineReference::<f64>::paper();
        let (th, om) = r.initial_state(&mech);
        assert!(th > 0.0 && th < core::f64::consts::PI);
        assert!((mech.slider_position(th) - 0.3).abs() < 1e-14);
        let da = mech.reduced(th).da * om;
        assert!((da - 0.3 * 2.5133).abs() < 1e-12);
        assert!(om < 0.0);
    }

    #[test]
    fn bad_reference_parameters() {
        assert_eq!(
            SineReference::new(0.3, 0.3, 0.0),
            Err(ModelError::NotPositive("omega"))
        );
        assert_eq!(
            SineReference::new(f64::NAN, 0.3, 1.0),
            Err(ModelError::NonFinite("offset"))
        );
        assert_eq!(
            SineReference::new(0.3, -0.1, 1.0),
            Err(ModelError::Negative("amplitude"))
        );
    }
}
