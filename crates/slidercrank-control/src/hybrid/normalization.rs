//! The hybrid's normalization derived from the mechanism, the reference family and the force
//! limit: the input spec (offsets and scales of the extended features) and the output scale.
//!
//! Equations (as implemented; derivation and the paper-mechanism check in
//! `docs/normalization.md`). With `S = 2 l1` the stroke, the family's design reference the
//! full-stroke sine `a_d = S/2 + S/2 sin(omega_r t)` at the family's characteristic frequency
//! `omega_r` ([`ReferenceEnvelope::full_stroke`]), `kappa` the error fraction and `r_e` the
//! error rate of [`NormalizationRules`]:
//!
//! ```text
//! x_e4   = e4 / (kappa S)                         e_ref  = kappa S
//! x_de4  = de4 / (kappa S r_e)                    de_ref = kappa S r_e
//! x_a    = (a_d - c) / h                          c = S/2, h = S/2  (centre, half range)
//! x_da   = da_d / v                               v = h omega_r     (peak speed)
//! x_dda  = dda_d / g                              g = h omega_r^2   (peak acceleration)
//! c_y    = min(F_max, up125(F_rms))               output scale, N
//! F_rms  = RMS over one period of F_id(t) = (J alpha + J' omega^2 / 2 + V') / a'
//! ```
//!
//! `F_id` is the exact inverse dynamics of the nominal model along the design reference (the
//! force the network is trained to supply), `up125` rounds up to the 1-2-5 series (the unit of
//! the network's output is a round number, stable under small changes of the mechanism), and
//! the force limit caps it. On the paper's mechanism with `omega_r = 2.5133 rad/s` and 40 N
//! this gives exactly [`InputSpec::extended`] and the tuned output scale of 10 N (tested).
//!
//! ```
//! use slidercrank_control::hybrid::normalization::{derive, NormalizationRules, ReferenceEnvelope};
//! use slidercrank_control::hybrid::InputSpec;
//! use slidercrank_control::model::SliderCrank;
//! let mech = SliderCrank::<f64>::paper();
//! let env = ReferenceEnvelope::full_stroke(&mech, 2.5133);
//! let n = derive(&mech, &env, 40.0, &NormalizationRules::default()).unwrap();
//! assert_eq!(n.inputs, InputSpec::extended());
//! assert_eq!(n.output_scale, 10.0);
//! ```

use super::{Feature, InputSpec};
use crate::control::ConfigError;
use crate::model::SliderCrank;
use crate::reference::SineReference;
use crate::{c, Real};

/// The scales of a reference family: the range of the slider reference and its peak speed
/// and acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceEnvelope<T> {
    /// Centre of the reference's range `c`, m.
    pub centre: T,
    /// Half of the reference's range `h`, m (> 0).
    pub half_range: T,
    /// Peak reference speed `v`, m/s (> 0).
    pub speed: T,
    /// Peak reference acceleration `g`, m/s^2 (> 0).
    pub acceleration: T,
    /// Characteristic angular frequency `omega_r` of the family, rad/s (> 0): the design
    /// reference is the full-stroke sine at this frequency.
    pub omega: T,
}

impl<T: Real> ReferenceEnvelope<T> {
    /// The envelope of the full-stroke sine `S/2 + S/2 sin(omega t)` of `mech` (the design
    /// reference of a family whose characteristic frequency is `omega`, rad/s).
    pub fn full_stroke(mech: &SliderCrank<T>, omega: T) -> Self {
        let h = mech.stroke() * c(0.5);
        ReferenceEnvelope {
            centre: h,
            half_range: h,
            speed: h * omega,
            acceleration: h * omega * omega,
            omega,
        }
    }

    /// The design reference: the full-stroke sine at [`ReferenceEnvelope::omega`] about
    /// [`ReferenceEnvelope::centre`].
    pub fn design_reference(&self) -> SineReference<T> {
        SineReference {
            offset: self.centre,
            amplitude: self.half_range,
            omega: self.omega,
        }
    }

    /// Checks every field finite and the scales positive.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !self.centre.is_finite() {
            return Err(ConfigError::NonFinite("envelope.centre"));
        }
        for (v, n) in [
            (self.half_range, "envelope.half_range"),
            (self.speed, "envelope.speed"),
            (self.acceleration, "envelope.acceleration"),
            (self.omega, "envelope.omega"),
        ] {
            if !(v.is_finite() && v > T::zero()) {
                return Err(ConfigError::NotPositive(n));
            }
        }
        Ok(())
    }
}

/// The two choices of the derivation that are not properties of the mechanism: the size of
/// the errors the network sees as one unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalizationRules<T> {
    /// `kappa`: the slider error of one input unit, as a fraction of the stroke (> 0).
    /// Default `1/600` (1 mm on the paper's 0.6 m stroke).
    pub error_fraction: T,
    /// `r_e`: the velocity error of one input unit is `kappa S r_e`, 1/s (> 0). Default 10 /s
    /// (errors at about four times the paper reference's 2.5 rad/s).
    pub error_rate: T,
    /// Samples of the design reference's period in the RMS of the inverse-dynamics force
    /// (>= 16). Default 2048.
    pub force_samples: usize,
}

impl<T: Real> Default for NormalizationRules<T> {
    fn default() -> Self {
        NormalizationRules {
            error_fraction: c(1.0 / 600.0),
            error_rate: c(10.0),
            force_samples: 2048,
        }
    }
}

/// The hybrid's normalization: its network's input spec and output scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normalization<T, const NI: usize> {
    /// `x_i = (feature_i - offset_i) scale_i`.
    pub inputs: InputSpec<T, NI>,
    /// Force per unit of network output `c_y`, N.
    pub output_scale: T,
}

/// The extended input spec (`e4, de4, a_d, da_d, dda_d`) of a mechanism and a reference
/// envelope (module docs).
pub fn extended_inputs<T: Real>(
    mech: &SliderCrank<T>,
    env: &ReferenceEnvelope<T>,
    rules: &NormalizationRules<T>,
) -> InputSpec<T, 5> {
    let e_ref = rules.error_fraction * mech.stroke();
    let de_ref = e_ref * rules.error_rate;
    InputSpec {
        features: [
            Feature::E4,
            Feature::De4,
            Feature::RefPos,
            Feature::RefVel,
            Feature::RefAcc,
        ],
        offset: [T::zero(), T::zero(), env.centre, T::zero(), T::zero()],
        scale: [
            T::one() / e_ref,
            T::one() / de_ref,
            T::one() / env.half_range,
            T::one() / env.speed,
            T::one() / env.acceleration,
        ],
    }
}

/// RMS over one period of the exact inverse-dynamics slider force of `mech` along `sine`,
/// `F_id = (J alpha + J' omega^2 / 2 + V') / a'`, N, sampled at the midpoints of `n` equal
/// intervals. Samples within `1e-3 l1` of `a' = 0` (the dead centres, where the quotient is
/// `0/0`) are left out of the mean.
pub fn inverse_dynamics_rms<T: Real>(
    mech: &SliderCrank<T>,
    sine: &SineReference<T>,
    n: usize,
) -> T {
    let period = T::two_pi() / sine.omega;
    let tiny = c::<T>(1e-3) * mech.params().l1;
    let mut sum = T::zero();
    let mut count = T::zero();
    for i in 0..n {
        let t = period * (nalgebra::convert::<f64, T>(i as f64) + c(0.5))
            / nalgebra::convert::<f64, T>(n as f64);
        let s = sine.sample(mech, t);
        let r = mech.reduced(s.theta1);
        if r.da.abs() <= tiny {
            continue;
        }
        let f = (r.j * s.alpha1 + c::<T>(0.5) * r.dj * s.omega1 * s.omega1 + r.dv) / r.da;
        sum += f * f;
        count += T::one();
    }
    if count > T::zero() {
        (sum / count).native_sqrt()
    } else {
        T::zero()
    }
}

/// The smallest number of the 1-2-5 series (`{1, 2, 5} 10^k`) that is `>= x` (`x > 0`
/// finite; anything else gives 1).
pub(crate) fn round_up_125<T: Real>(x: T) -> T {
    if !(x.is_finite() && x > T::zero()) {
        return T::one();
    }
    let ten = c::<T>(10.0);
    let mut p = T::one();
    // p: the power of ten with p / 10 < x <= p.
    while p < x {
        p *= ten;
    }
    while p / ten >= x {
        p /= ten;
    }
    let lo = p / ten;
    for m in [c::<T>(2.0), c(5.0)] {
        if lo * m >= x {
            return lo * m;
        }
    }
    p
}

/// The output scale `c_y = min(F_max, up125(F_rms))` of the module docs, N.
pub fn output_scale<T: Real>(
    mech: &SliderCrank<T>,
    env: &ReferenceEnvelope<T>,
    force_limit: T,
    rules: &NormalizationRules<T>,
) -> T {
    let f_rms = inverse_dynamics_rms(mech, &env.design_reference(), rules.force_samples);
    round_up_125(f_rms).min(force_limit)
}

/// The hybrid's normalization (extended inputs and output scale) for a mechanism, a reference
/// envelope and an actuator limit `force_limit` (N, > 0; infinity: no limit).
pub fn derive<T: Real>(
    mech: &SliderCrank<T>,
    env: &ReferenceEnvelope<T>,
    force_limit: T,
    rules: &NormalizationRules<T>,
) -> Result<Normalization<T, 5>, ConfigError> {
    env.validate()?;
    if !(rules.error_fraction.is_finite() && rules.error_fraction > T::zero()) {
        return Err(ConfigError::NotPositive("rules.error_fraction"));
    }
    if !(rules.error_rate.is_finite() && rules.error_rate > T::zero()) {
        return Err(ConfigError::NotPositive("rules.error_rate"));
    }
    if rules.force_samples < 16 {
        return Err(ConfigError::OutOfRange("rules.force_samples"));
    }
    if force_limit.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
        return Err(ConfigError::NotPositive("force_limit"));
    }
    let inputs = extended_inputs(mech, env, rules);
    inputs.validate()?;
    Ok(Normalization {
        inputs,
        output_scale: output_scale(mech, env, force_limit, rules),
    })
}

impl Feature {
    /// Every feature, in code order ([`Feature::code`] is the index).
    pub const ALL: [Feature; 14] = [
        Feature::E4,
        Feature::De4,
        Feature::S4,
        Feature::RefPos,
        Feature::RefVel,
        Feature::RefAcc,
        Feature::SinRefTheta,
        Feature::CosRefTheta,
        Feature::RefOmega,
        Feature::RefAlpha,
        Feature::SinTheta,
        Feature::CosTheta,
        Feature::Omega,
        Feature::SliderVel,
    ];

    /// The feature's code in a weight blob (version 2) and in Python.
    pub fn code(self) -> u8 {
        // ALL lists every variant once, so the search always succeeds.
        Self::ALL.iter().position(|f| *f == self).unwrap_or(0) as u8
    }

    /// The feature of a code, `None` for an unknown code.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(usize::from(code)).copied()
    }

    /// The feature's name as Python spells it (`"e4"`, `"de4"`, `"ref_pos"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Feature::E4 => "e4",
            Feature::De4 => "de4",
            Feature::S4 => "s4",
            Feature::RefPos => "ref_pos",
            Feature::RefVel => "ref_vel",
            Feature::RefAcc => "ref_acc",
            Feature::SinRefTheta => "sin_ref_theta",
            Feature::CosRefTheta => "cos_ref_theta",
            Feature::RefOmega => "ref_omega",
            Feature::RefAlpha => "ref_alpha",
            Feature::SinTheta => "sin_theta",
            Feature::CosTheta => "cos_theta",
            Feature::Omega => "omega",
            Feature::SliderVel => "slider_vel",
        }
    }

    /// The variant's name in Rust (`"E4"`, `"RefPos"`, ...), for generated sources.
    pub fn rust_name(self) -> &'static str {
        match self {
            Feature::E4 => "E4",
            Feature::De4 => "De4",
            Feature::S4 => "S4",
            Feature::RefPos => "RefPos",
            Feature::RefVel => "RefVel",
            Feature::RefAcc => "RefAcc",
            Feature::SinRefTheta => "SinRefTheta",
            Feature::CosRefTheta => "CosRefTheta",
            Feature::RefOmega => "RefOmega",
            Feature::RefAlpha => "RefAlpha",
            Feature::SinTheta => "SinTheta",
            Feature::CosTheta => "CosTheta",
            Feature::Omega => "Omega",
            Feature::SliderVel => "SliderVel",
        }
    }

    /// The feature of a Python name ([`Feature::name`]).
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|f| f.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::TUNED_FORCE_LIMIT;
    use crate::hybrid::TUNED_OUTPUT_SCALE;
    use crate::model::Params;

    /// The derivation reproduces the paper mechanism's constants exactly (f64) and in f32
    /// within rounding.
    #[test]
    fn paper_mechanism_gives_the_extended_spec_and_10_n() {
        let mech = SliderCrank::<f64>::paper();
        let env = ReferenceEnvelope::full_stroke(&mech, 2.5133);
        let n = derive(
            &mech,
            &env,
            TUNED_FORCE_LIMIT,
            &NormalizationRules::default(),
        )
        .unwrap();
        assert_eq!(n.inputs, InputSpec::extended());
        assert_eq!(n.output_scale, TUNED_OUTPUT_SCALE);
        // The offsets and scales are the documented equations' values.
        assert_eq!(n.inputs.offset[2], 0.3);
        assert!((n.inputs.scale[3] - 1.0 / 0.754).abs() < 1e-3 * n.inputs.scale[3]);
        assert!((n.inputs.scale[4] - 1.0 / 1.895).abs() < 1e-3 * n.inputs.scale[4]);
        // The RMS force is docs/normalization.md's 7.9 N (mechanism.md: "RMS about 7.9 N").
        let f = inverse_dynamics_rms(&mech, &env.design_reference(), 2048);
        assert!((f - 7.9).abs() < 0.1, "{f}");

        let m32 = SliderCrank::<f32>::paper();
        let n32 = derive(
            &m32,
            &ReferenceEnvelope::full_stroke(&m32, 2.5133),
            40.0,
            &NormalizationRules::default(),
        )
        .unwrap();
        let e32 = InputSpec::<f32, 5>::extended();
        for i in 0..5 {
            assert!((n32.inputs.scale[i] - e32.scale[i]).abs() <= 1e-6 * e32.scale[i].abs());
            assert!((n32.inputs.offset[i] - e32.offset[i]).abs() <= 1e-7);
        }
        assert_eq!(n32.output_scale, 10.0);
    }

    /// The scales follow the mechanism: half the crank, half the stroke scales; the force
    /// scales with the masses and is capped by the limit.
    #[test]
    fn scales_follow_the_mechanism_and_the_limit() {
        let p = Params::<f64>::paper();
        let small = SliderCrank::new(Params {
            l1: 0.15,
            l2: 0.45,
            lc1: 0.075,
            lc2: 0.225,
            ..p
        })
        .unwrap();
        let env = ReferenceEnvelope::full_stroke(&small, 2.0);
        let rules = NormalizationRules::default();
        let n = derive(&small, &env, 40.0, &rules).unwrap();
        assert_eq!(n.inputs.offset[2], 0.15);
        assert!((n.inputs.scale[0] - 2000.0).abs() < 1e-9);
        assert!((n.inputs.scale[1] - 200.0).abs() < 1e-9);
        assert!((n.inputs.scale[2] - 1.0 / 0.15).abs() < 1e-9);
        assert!((n.inputs.scale[3] - 1.0 / 0.3).abs() < 1e-9);
        assert!((n.inputs.scale[4] - 1.0 / 0.6).abs() < 1e-9);
        let f = inverse_dynamics_rms(&small, &env.design_reference(), 2048);
        assert!(n.output_scale >= f && n.output_scale < 2.5 * f);
        // Twice the masses and inertias: twice the inverse-dynamics force.
        let heavy = SliderCrank::new(p.scaled_inertia(2.0)).unwrap();
        let paper = SliderCrank::new(p).unwrap();
        let env_p = ReferenceEnvelope::full_stroke(&paper, 2.5133);
        let r = inverse_dynamics_rms(&heavy, &env_p.design_reference(), 2048)
            / inverse_dynamics_rms(&paper, &env_p.design_reference(), 2048);
        assert!((r - 2.0).abs() < 1e-9, "{r}");
        assert_eq!(
            derive(&heavy, &env_p, 40.0, &rules).unwrap().output_scale,
            20.0
        );
        // The limit caps the scale.
        assert_eq!(
            derive(&heavy, &env_p, 12.0, &rules).unwrap().output_scale,
            12.0
        );
        assert!(derive(&paper, &env_p, 0.0, &rules).is_err());
        let mut bad = env_p;
        bad.speed = 0.0;
        assert_eq!(
            derive(&paper, &bad, 40.0, &rules),
            Err(ConfigError::NotPositive("envelope.speed"))
        );
    }

    #[test]
    fn the_125_series() {
        for (x, y) in [
            (7.9f64, 10.0f64),
            (10.0, 10.0),
            (10.5, 20.0),
            (0.3, 0.5),
            (1.0, 1.0),
            (150.0, 200.0),
            (450.0, 500.0),
        ] {
            assert!(
                (round_up_125(x) - y).abs() < 1e-12 * y,
                "{x} -> {}",
                round_up_125(x)
            );
        }
        assert_eq!(round_up_125(f64::NAN), 1.0);
    }

    #[test]
    fn feature_codes_round_trip() {
        for (i, f) in Feature::ALL.iter().enumerate() {
            assert_eq!(usize::from(f.code()), i);
            assert_eq!(Feature::from_code(f.code()), Some(*f));
            assert_eq!(Feature::parse(f.name()), Some(*f));
        }
        assert_eq!(Feature::from_code(14), None);
        assert_eq!(Feature::parse("x"), None);
    }
}
