//! The references and held disturbance signals a closed-loop run owns.
//!
//! The references of `slidercrank-control` are stateless and borrow their tables (for
//! firmware); a run owns its reference as a [`ReferenceSpec`], which dispatches to them.

use slidercrank_control::model::SliderCrank;
use slidercrank_control::reference::{
    MultiSine, PointToPoint, Reference, ReferenceError, ReferenceSample, Sampled, SineReference,
};

/// Most components of a [`ReferenceSpec::MultiSine`].
pub const MULTISINE_MAX: usize = 8;

/// A slider reference owned by a run.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceSpec {
    /// `offset + amplitude sin(omega t)` (the default: the paper's).
    Sine(SineReference<f64>),
    /// A rest-to-rest minimum-jerk move.
    PointToPoint(PointToPoint<f64>),
    /// A sum of up to [`MULTISINE_MAX`] sines (unused components have amplitude 0).
    MultiSine(MultiSine<f64, MULTISINE_MAX>),
    /// A table on a uniform grid (quintic Hermite, see [`Sampled`]).
    Sampled {
        /// Time of the first sample, s.
        t0: f64,
        /// Grid spacing, s.
        dt: f64,
        /// Slider positions, m.
        values: Vec<f64>,
    },
}

impl Default for ReferenceSpec {
    fn default() -> Self {
        ReferenceSpec::Sine(SineReference::paper())
    }
}

impl ReferenceSpec {
    /// A multi-sine from slices of equal length (at most [`MULTISINE_MAX`], at least 1).
    pub fn multi_sine(
        offset: f64,
        amplitudes: &[f64],
        omegas: &[f64],
        phases: &[f64],
    ) -> Result<Self, ReferenceError> {
        let n = amplitudes.len();
        if n == 0 || n > MULTISINE_MAX {
            return Err(ReferenceError::TooShort("amplitudes"));
        }
        if omegas.len() != n {
            return Err(ReferenceError::TooShort("omegas"));
        }
        if phases.len() != n {
            return Err(ReferenceError::TooShort("phases"));
        }
        let mut a = [0.0; MULTISINE_MAX];
        let mut w = [1.0; MULTISINE_MAX];
        let mut p = [0.0; MULTISINE_MAX];
        a[..n].copy_from_slice(amplitudes);
        w[..n].copy_from_slice(omegas);
        p[..n].copy_from_slice(phases);
        Ok(ReferenceSpec::MultiSine(MultiSine::new(offset, a, w, p)?))
    }

    /// A sampled table with checked parameters.
    pub fn sampled(t0: f64, dt: f64, values: Vec<f64>) -> Result<Self, ReferenceError> {
        Sampled::new(t0, dt, &values)?;
        Ok(ReferenceSpec::Sampled { t0, dt, values })
    }

    /// The name of the kind (`"sine"`, `"point_to_point"`, `"multi_sine"`, `"sampled"`).
    pub fn name(&self) -> &'static str {
        match self {
            ReferenceSpec::Sine(_) => "sine",
            ReferenceSpec::PointToPoint(_) => "point_to_point",
            ReferenceSpec::MultiSine(_) => "multi_sine",
            ReferenceSpec::Sampled { .. } => "sampled",
        }
    }

    fn with<R>(&self, f: impl FnOnce(&dyn Reference<f64>) -> R) -> R {
        match self {
            ReferenceSpec::Sine(r) => f(r),
            ReferenceSpec::PointToPoint(r) => f(r),
            ReferenceSpec::MultiSine(r) => f(r),
            ReferenceSpec::Sampled { t0, dt, values } => f(&Sampled {
                t0: *t0,
                dt: *dt,
                values,
            }),
        }
    }
}

impl Reference<f64> for ReferenceSpec {
    fn slider(&self, t: f64) -> (f64, f64, f64) {
        self.with(|r| r.slider(t))
    }

    fn validate(&self, mech: &SliderCrank<f64>) -> Result<(), ReferenceError> {
        self.with(|r| r.validate(mech))
    }

    fn peak_speed(&self) -> f64 {
        self.with(|r| r.peak_speed())
    }

    fn sample(&self, mech: &SliderCrank<f64>, t: f64) -> ReferenceSample<f64> {
        self.with(|r| r.sample(mech, t))
    }
}

/// A signal held over each controller sample: one value for the whole run or one per sample.
#[derive(Clone, Debug, PartialEq)]
pub enum Held {
    /// The same value at every sample.
    Constant(f64),
    /// `values[k]` over `[t_k, t_k + dt)`; exactly one value per sample of the run.
    PerSample(Vec<f64>),
}

impl Default for Held {
    fn default() -> Self {
        Held::Constant(0.0)
    }
}

impl Held {
    /// The value over sample `k` (0 past the end of a table, which validation rules out).
    pub fn at(&self, k: usize) -> f64 {
        match self {
            Held::Constant(v) => *v,
            Held::PerSample(v) => v.get(k).copied().unwrap_or(0.0),
        }
    }

    /// Whether the signal is zero throughout.
    pub fn is_zero(&self) -> bool {
        match self {
            Held::Constant(v) => *v == 0.0,
            Held::PerSample(v) => v.iter().all(|&x| x == 0.0),
        }
    }

    /// Checks the values (finite) and, for a table, its length against the run's `steps`.
    pub(crate) fn validate(
        &self,
        name: &'static str,
        steps: usize,
    ) -> Result<(), super::ClosedLoopError> {
        match self {
            Held::Constant(v) if !v.is_finite() => Err(super::ClosedLoopError::NonFinite(name)),
            Held::Constant(_) => Ok(()),
            Held::PerSample(v) => {
                if v.len() != steps {
                    return Err(super::ClosedLoopError::Length {
                        name,
                        expected: steps,
                        got: v.len(),
                    });
                }
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(super::ClosedLoopError::NonFinite(name));
                }
                Ok(())
            }
        }
    }
}
