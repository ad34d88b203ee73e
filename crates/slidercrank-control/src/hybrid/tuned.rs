//! The project's tuned hybrid controller, in one constructor: the gains, the output scale and
//! the offline-trained weights that the reproduction runs, so firmware gets exactly the
//! controller the README reports (the choice of every value: `docs/tuning.md`).

use super::tuned_weights::TUNED_WEIGHTS as WEIGHTS_F64;
use super::{Adaptation, HybridConfig, InputSpec};
use crate::control::ForceLimit;
use crate::control::TUNED_FORCE_LIMIT;
use crate::model::SliderCrank;
use crate::smc::{SlidingLaw, SmcConfig, DEFAULT_INTEGRAL_LIMIT};
use crate::srwnn::{SrwnnConfig, Weights};
use crate::switching::Switching;
use crate::{c, Real};

pub use super::tuned_weights::TUNED_WEIGHTS;

/// Number of inputs of the tuned hybrid's SRWNN (`InputSpec::extended()`).
pub const TUNED_NI: usize = 5;
/// Number of product nodes of the tuned hybrid's SRWNN.
pub const TUNED_NW: usize = 8;
/// Output scale of the tuned hybrid's SRWNN, N per network unit (the training target is the
/// teacher's force divided by it).
pub const TUNED_OUTPUT_SCALE: f64 = 10.0;

/// The offline weights in `T` (rounded once for `f32`).
pub fn tuned_weights<T: Real>() -> Weights<T, TUNED_NI, TUNED_NW> {
    let w = &WEIGHTS_F64;
    Weights {
        a: w.a.map(c),
        m: w.m.map(|r| r.map(c)),
        d: w.d.map(|r| r.map(c)),
        theta: w.theta.map(|r| r.map(c)),
        w: w.w.map(c),
    }
}

impl<T: Real> HybridConfig<T, TUNED_NI, TUNED_NW> {
    /// The tuned hybrid SRWNN + SMC controller of the reproduction, every value in one place:
    ///
    /// - SMC: `s4 = de4 + 60 e4`, `U = 1 N sat(s4 / 0.02 m/s) + 1000 N s/m s4`, the usual
    ///   sliding law, 5 ms filter on ds4, force limit [`TUNED_FORCE_LIMIT`] (40 N);
    /// - SRWNN on `InputSpec::extended()` (5 inputs, 8 product nodes) with the offline-trained
    ///   [`TUNED_WEIGHTS`], output scale [`TUNED_OUTPUT_SCALE`] (10 N);
    /// - online adaptation [`Adaptation::tuned`] (authority weighting off);
    /// - on the paper's mechanism; its observer is `ObserverConfig::tuned` (wn = 50 rad/s,
    ///   zeta = 1), paired with it by `crate::observed::ObservedController`.
    ///
    /// ```
    /// use slidercrank_control::hybrid::{Hybrid, HybridConfig};
    /// let cfg = HybridConfig::<f32, 5, 8>::tuned();
    /// assert_eq!(cfg.smc.force_limit.max(), 40.0);
    /// assert!(Hybrid::new(cfg).is_ok());
    /// ```
    pub fn tuned() -> Self {
        HybridConfig {
            smc: SmcConfig {
                lambda: c(60.0),
                ka: c(1.0),
                kb: c(1000.0),
                law: SlidingLaw::Usual,
                switching: Switching::Saturation {
                    boundary_layer: c(0.02),
                },
                ds4_filter: c(5e-3),
                lambda_i: T::zero(),
                integral_limit: c(DEFAULT_INTEGRAL_LIMIT),
                force_limit: ForceLimit::new(c(TUNED_FORCE_LIMIT)).unwrap_or_default(),
            },
            model: SliderCrank::paper(),
            weights: tuned_weights(),
            net: SrwnnConfig::default(),
            inputs: InputSpec::extended(),
            output_scale: c(TUNED_OUTPUT_SCALE),
            adaptation: Adaptation::tuned(),
        }
    }
}
