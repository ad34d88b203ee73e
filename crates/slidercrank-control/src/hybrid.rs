//! The hybrid SRWNN + sliding-mode controller of eq. (35), with online adaptation.
//!
//! ```text
//! F1   = sat_Fmax(U_smc + U_NN)                                   (eq. 35)
//! U_smc = ka sw(sigma) + kb s4,  s4 = de4 + lambda e4              (eq. 36, crate::smc)
//! U_NN  = c_y * SRWNN(x),  x_i = (feature_i - offset_i) * scale_i  (eq. 37)
//! ```
//!
//! The network inputs are configurable ([`InputSpec`]): the paper's `x = (e4, de4)`, or an
//! extended, scaled set that also sees the reference (`a_d, da_d, dda_d`) so that the
//! network can represent the inverse dynamics along the reference, which a function of the
//! errors alone cannot.
//!
//! # Online adaptation law
//!
//! Eq. (52) cannot be used: it contains the unknown parameter error itself (see
//! `docs/paper-notes.md`). Instead the weights descend the instantaneous cost `s4^2 / 2`
//! through the network. Because a positive force reduces `s4` (`d ds4 / d F1 = -a'^2 / J`),
//! the descent direction is `+s4 dU_NN/dW`, and the law, per weight group `g`, is
//!
//! ```text
//! W' = Gamma_g rho s4c (dU_NN/dW)_g / N  -  (sigma + nu |s4c|) (W - W0)   (continuous time)
//! s4f = LP_tau(s4)  (first-order low-pass, or s4 itself),  s4c = clip(s4f, +-s4_limit)
//! N  = 1 + |dU_NN/dW|^2   (normalized)  or  1
//! rho = (a'^2 / J)(theta1) / max (a'^2 / J)   (authority weighting)  or  1
//! W_{k+1} = Proj( W_k + dt W'_k ),  Proj: |W - W0| <= R,  then |d_jk| >= d_min
//! ```
//!
//! with `W0` the offline weights (the sigma- and e-modification leak towards them), a dead
//! zone (no adaptation while `|s4f| <= s4_dead_zone`), optional freezing while the force limit
//! is active (at once or after a delay), and `dU_NN/dW` exact (real-time recurrent learning)
//! or truncated ([`GradientMode`]). The update is computed after the output of this step (it
//! acts from the next step on). A non-finite update is rejected (weights unchanged, counted).
//!
//! ```
//! use nalgebra::Vector4;
//! use slidercrank_control::control::{Controller, Measurement};
//! use slidercrank_control::hybrid::{Hybrid, HybridConfig};
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_control::reference::SineReference;
//! let mech = SliderCrank::<f64>::paper();
//! let mut ctl = Hybrid::new(HybridConfig::paper()).unwrap();
//! let r = SineReference::paper().sample(&mech, 0.0);
//! let (q, qd) = mech.state_from_reduced(r.theta1, r.omega1);
//! let out = ctl.update(&Measurement { q, qd }, &r, 1e-3);
//! assert!(out.force.is_finite());
//! assert_eq!(out.force, out.u_smc + out.u_nn);
//! ```

use crate::control::{
    check_non_negative, check_positive, inputs_finite, ConfigError, ControlOutput, Controller,
    Fault, Measurement,
};
use crate::model::SliderCrank;
use crate::observer::gt;
use crate::reference::ReferenceSample;
use crate::smc::{slider_errors, SmcConfig, SmcState};
use crate::srwnn::{guard_dilation, GradientMode, PerGroup, Srwnn, SrwnnConfig, Weights};
use crate::{c, Real};

/// One network input feature.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// Slider error `e4 = a_d - a`, m.
    E4,
    /// Slider velocity error `de4 = da_d - qd4`, m/s.
    De4,
    /// Sliding variable `s4`, m/s.
    S4,
    /// Slider reference `a_d`, m.
    RefPos,
    /// Reference velocity `da_d`, m/s.
    RefVel,
    /// Reference acceleration `dda_d`, m/s^2.
    RefAcc,
    /// `sin(theta1_d)` of the crank reference.
    SinRefTheta,
    /// `cos(theta1_d)` of the crank reference.
    CosRefTheta,
    /// Crank reference speed `omega1_d`, rad/s.
    RefOmega,
    /// Crank reference acceleration `alpha1_d`, rad/s^2.
    RefAlpha,
    /// `sin(theta1)` of the measured crank angle.
    SinTheta,
    /// `cos(theta1)` of the measured crank angle.
    CosTheta,
    /// Crank speed `qd1` (estimated), rad/s.
    Omega,
    /// Slider velocity `qd4` (estimated), m/s.
    SliderVel,
}

/// The network's inputs: `x_i = (feature_i - offset_i) * scale_i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputSpec<T, const NI: usize> {
    /// Which feature feeds input `i`.
    pub features: [Feature; NI],
    /// Subtracted from the feature.
    pub offset: [T; NI],
    /// Multiplies the feature after the offset (finite, non-zero).
    pub scale: [T; NI],
}

impl<T: Real> InputSpec<T, 2> {
    /// The paper's inputs `(e4, de4)`, unscaled (SI units), as eq. (58) expects.
    pub fn paper() -> Self {
        InputSpec {
            features: [Feature::E4, Feature::De4],
            offset: [T::zero(); 2],
            scale: [T::one(); 2],
        }
    }
}

impl<T: Real> InputSpec<T, 5> {
    /// An extended, scaled set for the paper's reference: `e4` in mm, `de4` in cm/s, and the
    /// reference `(a_d - 0.3)/0.3`, `da_d/0.754`, `dda_d/1.895` (each in about `[-1, 1]`).
    /// These are the values [`normalization::derive`] gives for the paper's mechanism and
    /// reference (tested there); another mechanism gets its own from that function.
    pub fn extended() -> Self {
        InputSpec {
            features: [
                Feature::E4,
                Feature::De4,
                Feature::RefPos,
                Feature::RefVel,
                Feature::RefAcc,
            ],
            offset: [T::zero(), T::zero(), c(0.3), T::zero(), T::zero()],
            scale: [
                c(1e3),
                c(1e2),
                c(1.0 / 0.3),
                c(1.0 / (0.3 * 2.5133)),
                c(1.0 / (0.3 * 2.5133 * 2.5133)),
            ],
        }
    }
}

impl<T: Real, const NI: usize> InputSpec<T, NI> {
    /// Checks offsets (finite) and scales (finite, non-zero).
    pub fn validate(&self) -> Result<(), ConfigError> {
        for i in 0..NI {
            if !self.offset[i].is_finite() {
                return Err(ConfigError::NonFinite("inputs.offset"));
            }
            if !self.scale[i].is_finite() {
                return Err(ConfigError::NonFinite("inputs.scale"));
            }
            if self.scale[i] == T::zero() {
                return Err(ConfigError::OutOfRange("inputs.scale"));
            }
        }
        Ok(())
    }

    /// The raw value of one feature.
    pub fn feature(
        f: Feature,
        m: &Measurement<T>,
        r: &ReferenceSample<T>,
        e4: T,
        de4: T,
        s4: T,
    ) -> T {
        match f {
            Feature::E4 => e4,
            Feature::De4 => de4,
            Feature::S4 => s4,
            Feature::RefPos => r.a,
            Feature::RefVel => r.da,
            Feature::RefAcc => r.dda,
            Feature::SinRefTheta => r.theta1.native_sin(),
            Feature::CosRefTheta => r.theta1.native_cos(),
            Feature::RefOmega => r.omega1,
            Feature::RefAlpha => r.alpha1,
            Feature::SinTheta => m.q[0].native_sin(),
            Feature::CosTheta => m.q[0].native_cos(),
            Feature::Omega => m.qd[0],
            Feature::SliderVel => m.qd[3],
        }
    }

    /// The network input vector for a measurement and a reference sample (`e4`, `de4`, `s4`
    /// as computed by the controller). Training data must be built with this same function.
    pub fn evaluate(
        &self,
        m: &Measurement<T>,
        r: &ReferenceSample<T>,
        e4: T,
        de4: T,
        s4: T,
    ) -> [T; NI] {
        let mut x = [T::zero(); NI];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = (Self::feature(self.features[i], m, r, e4, de4, s4) - self.offset[i])
                * self.scale[i];
        }
        x
    }
}

/// The online adaptation law (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptation<T> {
    /// Online adaptation on/off.
    pub enabled: bool,
    /// Adaptation gains `Gamma_g` per weight group, 1/(s N m/s) in the units of `s4 dU/dW`;
    /// finite, `>= 0`.
    pub rates: PerGroup<T>,
    /// Gradient of the network output: exact (RTRL) or truncated.
    pub gradient: GradientMode,
    /// Sigma-modification leak towards the offline weights, 1/s; `>= 0`.
    pub sigma: T,
    /// Radius `R` of the ball around the offline weights the weights are projected onto;
    /// `> 0` (infinity: no projection).
    pub radius: T,
    /// No adaptation while `|s4|` is at most this, m/s; `>= 0`.
    pub s4_dead_zone: T,
    /// The adaptation sees `s4` clipped to `[-s4_limit, s4_limit]`, m/s; `> 0` (infinity: no
    /// clip). Large `s4` comes from transients (the observer converging, a start off the
    /// reference), not from a network error worth learning.
    pub s4_limit: T,
    /// Normalize the gradient step by `1 + |dU_NN/dW|^2`.
    pub normalize: bool,
    /// No adaptation while the force limit clips the output (after `freeze_delay`).
    pub freeze_when_saturated: bool,
    /// With `freeze_when_saturated`: the adaptation freezes only once the force has been
    /// clipped for longer than this, continuously, s; `>= 0` (0: at the first clipped sample).
    /// Short clips (a peak of the inertial force near a dead centre on a heavy plant) are what
    /// the network must learn to supply; a long clip is windup.
    pub freeze_delay: T,
    /// Time constant of the first-order low-pass through which the adaptation sees `s4`, s;
    /// `>= 0` (0: none). The control law keeps the unfiltered `s4`. Encoder noise reaches `s4`
    /// as broadband noise (through `lambda e4` and the observer's velocity estimate) that the
    /// fast linear weights would otherwise integrate into force jitter; the error worth
    /// learning varies at the reference's frequencies, well below the filter's corner.
    pub s4_filter: T,
    /// e-modification: the leak is `sigma + e_modification |s4|` (s4 as the law sees it,
    /// filtered and clipped), 1/m; `>= 0` (0: the plain sigma leak). The leak then grows with
    /// the error that drives the drift instead of pulling the weights back when tracking is
    /// good.
    pub e_modification: T,
    /// Weight the step by the normalized control authority `rho(theta1) = b(theta1) / b_max`,
    /// `b = a'(theta1)^2 / J(theta1) = -d ds4 / d F1` of the nominal model at the measured
    /// crank angle: the one-step plant sensitivity that the gradient of `s4^2/2` through the
    /// plant contains and that vanishes at the dead centres, where the force cannot move the
    /// slider and adapting on `s4` only winds the weights up.
    pub authority_weighting: bool,
}

impl<T: Real> Adaptation<T> {
    /// Adaptation switched off.
    pub fn off() -> Self {
        let mut a = Self::tuned();
        a.enabled = false;
        a
    }

    /// The paper preset's law: plain gradient descent of `s4^2/2` with the truncated
    /// gradient of eqs. (29)–(33) (product rule included), `Gamma = 0.01` for every group
    /// (the paper gives no rate; with `Gamma = 1` and the paper's observer the weights
    /// drift without bound), no leak, no projection, no dead zone.
    pub fn paper() -> Self {
        Adaptation {
            enabled: true,
            rates: PerGroup::uniform(c(0.01)),
            gradient: GradientMode::Truncated,
            sigma: T::zero(),
            radius: T::max_value().unwrap_or(T::one() / T::zero()),
            s4_dead_zone: T::zero(),
            s4_limit: T::max_value().unwrap_or(T::one() / T::zero()),
            normalize: false,
            freeze_when_saturated: false,
            freeze_delay: T::zero(),
            s4_filter: T::zero(),
            e_modification: T::zero(),
            authority_weighting: false,
        }
    }

    /// The project's law: normalized gradient (each step is bounded by `dt Gamma |s4| / 2`
    /// whatever the size of the inputs), fastest on the linear weights `a` (`Gamma = 1e6`),
    /// fast on the output weights `w` (`Gamma = 2e5`), slower on the wavelet shapes
    /// `m, d, theta` (`Gamma = 20`), exact (RTRL) gradient, `s4` clipped at 0.05 m/s, leak
    /// `sigma + e_modification |s4|` with `sigma = 0.02 /s` and `e_modification = 5000 /m`,
    /// projection radius 30 around the offline weights, dead zone `1e-4 m/s`, not frozen
    /// under saturation, no filter on `s4`, authority weighting off (measured: on, it slows
    /// the learning of the force near the dead centres and multiplies the RMS error by 2 to 4).
    ///
    /// The e-modification is what lets the law adapt while the force is clipped: the start-up
    /// transient (|s4| up to 0.75 m/s) then meets a leak of 250 /s and cannot wind the weights
    /// up, where the earlier freeze under saturation also stopped the learning of the peaks of
    /// a heavier plant, and without either the wound-up weights doubled the force chattering
    /// under encoder noise. Choice and measurements: `docs/tuning.md` ("Generalization").
    /// Unnormalized steps with these gains lose the reference in some runs (the crank
    /// reverses at a dead centre after one start-up step changes a linear weight by hundreds),
    /// which is why the normalization is on.
    pub fn tuned() -> Self {
        Adaptation {
            enabled: true,
            rates: PerGroup {
                a: c(1e6),
                m: c(20.0),
                d: c(20.0),
                theta: c(20.0),
                w: c(2e5),
            },
            gradient: GradientMode::Exact,
            sigma: c(0.02),
            radius: c(30.0),
            s4_dead_zone: c(1e-4),
            s4_limit: c(0.05),
            normalize: true,
            freeze_when_saturated: false,
            freeze_delay: T::zero(),
            s4_filter: T::zero(),
            e_modification: c(5000.0),
            authority_weighting: false,
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (v, n) in [
            (self.rates.a, "adaptation.rates.a"),
            (self.rates.m, "adaptation.rates.m"),
            (self.rates.d, "adaptation.rates.d"),
            (self.rates.theta, "adaptation.rates.theta"),
            (self.rates.w, "adaptation.rates.w"),
        ] {
            check_non_negative(v, n)?;
        }
        check_non_negative(self.sigma, "adaptation.sigma")?;
        check_non_negative(self.s4_dead_zone, "adaptation.s4_dead_zone")?;
        check_non_negative(self.freeze_delay, "adaptation.freeze_delay")?;
        check_non_negative(self.s4_filter, "adaptation.s4_filter")?;
        check_non_negative(self.e_modification, "adaptation.e_modification")?;
        if !gt(self.radius, T::zero()) {
            return Err(ConfigError::NotPositive("adaptation.radius"));
        }
        if !gt(self.s4_limit, T::zero()) {
            return Err(ConfigError::NotPositive("adaptation.s4_limit"));
        }
        Ok(())
    }
}

/// Hybrid controller configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HybridConfig<T, const NI: usize, const NW: usize> {
    /// The sliding-mode part (gains, law, boundary layer, force limit).
    pub smc: SmcConfig<T>,
    /// The nominal model (the authority weighting of the adaptation evaluates its
    /// `a'(theta1)^2 / J(theta1)`). The observer that gives the controller its velocities is
    /// configured apart ([`crate::observed`]).
    pub model: SliderCrank<T>,
    /// Offline-trained weights `W0` (initial weights, centre of the leak and projection).
    pub weights: Weights<T, NI, NW>,
    /// Network configuration (dilation guard, sensitivity limit).
    pub net: SrwnnConfig<T>,
    /// Network inputs.
    pub inputs: InputSpec<T, NI>,
    /// Output scale `c_y`: `U_NN = c_y y`, N per network unit; finite.
    pub output_scale: T,
    /// Online adaptation law.
    pub adaptation: Adaptation<T>,
}

impl<T: Real> HybridConfig<T, 2, 2> {
    /// The paper: SRWNN with the weights of eq. (58) on `(e4, de4)`, `ka = kb = 0.01`
    /// (eq. 36 as printed, [`SmcConfig::paper`]) and [`Adaptation::paper`], on the paper's
    /// mechanism. No force limit. (Its observer: `ObserverConfig::paper`.)
    ///
    /// ```
    /// let cfg = slidercrank_control::hybrid::HybridConfig::<f64, 2, 2>::paper();
    /// assert_eq!(cfg.weights.a, [0.1999, 3.5]);
    /// ```
    pub fn paper() -> Self {
        let net = Srwnn::<T, 2, 2>::paper();
        HybridConfig {
            smc: SmcConfig::paper(),
            model: SliderCrank::paper(),
            weights: *net.weights(),
            net: *net.config(),
            inputs: InputSpec::paper(),
            output_scale: T::one(),
            adaptation: Adaptation::paper(),
        }
    }
}

impl<T: Real, const NI: usize, const NW: usize> HybridConfig<T, NI, NW> {
    /// The project's tuning ([`HybridConfig::tuned`]: gains, adaptation law, output scale,
    /// force limit) around other offline-trained `weights` for the given `inputs` (they must
    /// be the inputs the weights were trained on), with any number of inputs and nodes.
    pub fn with_weights(weights: Weights<T, NI, NW>, inputs: InputSpec<T, NI>) -> Self {
        let t = HybridConfig::<T, TUNED_NI, TUNED_NW>::tuned();
        HybridConfig {
            smc: t.smc,
            model: t.model,
            weights,
            net: t.net,
            inputs,
            output_scale: t.output_scale,
            adaptation: t.adaptation,
        }
    }

    /// Checks every part.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.smc.validate()?;
        self.model.params().validate()?;
        self.inputs.validate()?;
        self.adaptation.validate()?;
        if !self.output_scale.is_finite() {
            return Err(ConfigError::NonFinite("output_scale"));
        }
        check_positive(self.net.d_min, "net.d_min")?;
        check_positive(self.net.sensitivity_limit, "net.sensitivity_limit")?;
        if self.weights.first_non_finite().is_some() {
            return Err(ConfigError::NonFinite("weights"));
        }
        Ok(())
    }
}

/// The hybrid controller (implements [`Controller`]).
#[derive(Clone, Copy, Debug)]
pub struct Hybrid<T: Real, const NI: usize, const NW: usize> {
    cfg: HybridConfig<T, NI, NW>,
    w0: Weights<T, NI, NW>,
    net: Srwnn<T, NI, NW>,
    smc: SmcState<T>,
    last: ControlOutput<T>,
    rejected: u32,
    inv_b_max: T,
    /// `|W|` of the current weights (updated with them, reported in every output).
    weight_norm: T,
    /// Scratch: `dU_NN/dW` of the current step (kept in the controller so that a step
    /// neither zeroes nor copies it).
    grad: Weights<T, NI, NW>,
    /// `s4` through the adaptation's low-pass (`Adaptation::s4_filter`).
    s4_filtered: T,
    /// How long the force has been clipped without a break, s.
    saturated_for: T,
}

/// `1 / max_theta a'(theta)^2 / J(theta)` of a model, sampled at 512 crank angles.
fn inverse_max_authority<T: Real>(model: &SliderCrank<T>) -> T {
    let mut b_max = T::zero();
    for i in 0..512 {
        // i / 512 is exact in f32 (and so in f64): no f64 arithmetic in the f32 build.
        let th = T::two_pi() * nalgebra::convert::<f32, T>(i as f32 / 512.0);
        let r = model.reduced(th);
        b_max = b_max.max(r.da * r.da / r.j);
    }
    T::one() / b_max
}

impl<T: Real, const NI: usize, const NW: usize> Hybrid<T, NI, NW> {
    /// A controller with a validated configuration; the network starts from the offline
    /// weights (after the dilation guard) with its memory reset.
    pub fn new(cfg: HybridConfig<T, NI, NW>) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let net =
            Srwnn::new(cfg.weights, cfg.net).map_err(|_| ConfigError::OutOfRange("weights"))?;
        Ok(Hybrid {
            cfg,
            w0: *net.weights(),
            net,
            smc: SmcState::new(),
            last: ControlOutput::zero(),
            rejected: 0,
            inv_b_max: inverse_max_authority(&cfg.model),
            weight_norm: net.weights().norm_squared().native_sqrt(),
            grad: Weights::zeros(),
            s4_filtered: T::zero(),
            saturated_for: T::zero(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HybridConfig<T, NI, NW> {
        &self.cfg
    }

    /// The network (current weights and memory).
    pub fn network(&self) -> &Srwnn<T, NI, NW> {
        &self.net
    }

    /// Switches online adaptation on or off (the weights are kept).
    pub fn set_adaptation(&mut self, enabled: bool) {
        self.cfg.adaptation.enabled = enabled;
    }

    /// How many weight updates were rejected as non-finite since the last reset.
    pub fn rejected_updates(&self) -> u32 {
        self.rejected
    }

    /// The last safe output.
    pub fn last(&self) -> &ControlOutput<T> {
        &self.last
    }

    /// `s4` as the adaptation saw it at the last step: through the low-pass of
    /// [`Adaptation::s4_filter`], before the clip, m/s (0 after a reset).
    pub fn adaptation_s4(&self) -> T {
        self.s4_filtered
    }
}

/// Writes the adapted weights after one step into `w` (every entry, dilation guard applied)
/// and returns `|w|^2`, or `None` if they would not be finite. `g` is `dU_NN/dW` and `g2`
/// its squared norm, `s4` the sliding variable as the law sees it, `leak_rate` the leak
/// (1/s) of this step, `dmin` the network's dilation guard.
///
/// One pass over the weights, a single loop per group with four partial sums (so that it
/// vectorizes on the host and loads every weight once on an in-order core), computes the
/// update with the leak, the guard on the dilations, `|w - W0|^2` and `|w|^2`. Only when the
/// result lies outside the ball of the projection does a second pass project it (and guard
/// and sum again). `active = false` (dead zone, frozen under saturation) runs the first pass
/// with a zero step and no leak, which leaves the weights as they are. So a step costs one
/// pass, or two when the projection acts (`firmware/step_probe.rs` measures both).
#[allow(clippy::too_many_arguments)]
fn adapted<T: Real, const NI: usize, const NW: usize>(
    ad: &Adaptation<T>,
    current: &Weights<T, NI, NW>,
    w0: &Weights<T, NI, NW>,
    g: &Weights<T, NI, NW>,
    g2: T,
    s4: T,
    leak_rate: T,
    dt: T,
    active: bool,
    dmin: T,
    w: &mut Weights<T, NI, NW>,
) -> Option<T> {
    let norm = if ad.normalize {
        T::one() + g2
    } else {
        T::one()
    };
    let on = if active { T::one() } else { T::zero() };
    let k = dt * s4 / norm * on;
    let leak = dt * leak_rate * on;
    let r = &ad.rates;
    let rates = [r.a, r.m, r.d, r.theta, r.w];
    let cur = current.parts();
    let w0p = w0.parts();
    let mut d2 = T::zero();
    let mut n2 = T::zero();
    for (i, (((out, cur), (g, w0)), rate)) in w
        .parts_mut()
        .into_iter()
        .zip(cur)
        .zip(g.parts().into_iter().zip(w0p))
        .zip(rates)
        .enumerate()
    {
        // Group 2 is the dilations.
        let (a, b) = update_part(out, cur, g, w0, k * rate, leak, (i == 2).then_some(dmin));
        d2 += a;
        n2 += b;
    }
    // w = w0 + (w - w0) radius / n outside the ball, written as w + (w0 - w) f with
    // f = 1 - radius / n. Without an update nothing moves: weights projected onto the sphere
    // by an earlier step may sit an ulp outside it.
    if ad.radius.is_finite() && active {
        let n = d2.native_sqrt();
        if !n.is_finite() {
            return None;
        }
        let f = T::one() - ad.radius / n;
        if f > T::zero() {
            // |w|^2 again from the projected weights: the closed form from |w|^2, |w0|^2
            // and |w - w0|^2 cancels badly after a large update.
            n2 = T::zero();
            for (i, (p, p0)) in w.parts_mut().into_iter().zip(w0.parts()).enumerate() {
                n2 += project_part(p, p0, f, (i == 2).then_some(dmin));
            }
        }
    }
    n2.is_finite().then_some(n2)
}

/// `out = cur + (kr g - leak (cur - w0))` entrywise, then the dilation guard if `dmin` is
/// given; returns `(|out - w0|^2, |out|^2)`, each with the partial sums of
/// [`Weights::norm_squared`] (four, then the remainder).
#[inline(always)]
fn update_part<T: Real>(
    out: &mut [T],
    cur: &[T],
    g: &[T],
    w0: &[T],
    kr: T,
    leak: T,
    dmin: Option<T>,
) -> (T, T) {
    let one = |o: &mut T, c: T, g: T, w0: T| -> (T, T) {
        let mut v = c + (kr * g - leak * (c - w0));
        if let Some(dmin) = dmin {
            v = guard_dilation(v, dmin);
        }
        *o = v;
        let d = v - w0;
        (d * d, v * v)
    };
    let mut acc = [T::zero(); 4];
    let mut nrm = [T::zero(); 4];
    let mut co = out.chunks_exact_mut(4);
    let mut cc = cur.chunks_exact(4);
    let mut cg = g.chunks_exact(4);
    let mut c0 = w0.chunks_exact(4);
    for ((o, c), (g, w0)) in (&mut co).zip(&mut cc).zip((&mut cg).zip(&mut c0)) {
        for l in 0..4 {
            let (a, b) = one(&mut o[l], c[l], g[l], w0[l]);
            acc[l] += a;
            nrm[l] += b;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    let mut t = (nrm[0] + nrm[1]) + (nrm[2] + nrm[3]);
    let rest = co.into_remainder().iter_mut().zip(cc.remainder());
    for ((o, c), (g, w0)) in rest.zip(cg.remainder().iter().zip(c0.remainder())) {
        let (a, b) = one(o, *c, *g, *w0);
        s += a;
        t += b;
    }
    (s, t)
}

/// `p += (p0 - p) f` entrywise, then the dilation guard if `dmin` is given; returns `|p|^2`
/// with the partial sums of [`Weights::norm_squared`] (so the same value).
#[inline(always)]
fn project_part<T: Real>(p: &mut [T], p0: &[T], f: T, dmin: Option<T>) -> T {
    let one = |v: &mut T, v0: T| -> T {
        let mut u = *v + (v0 - *v) * f;
        if let Some(dmin) = dmin {
            u = guard_dilation(u, dmin);
        }
        *v = u;
        u * u
    };
    let mut acc = [T::zero(); 4];
    let mut cp = p.chunks_exact_mut(4);
    let mut c0 = p0.chunks_exact(4);
    for (v, v0) in (&mut cp).zip(&mut c0) {
        for l in 0..4 {
            acc[l] += one(&mut v[l], v0[l]);
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (v, v0) in cp.into_remainder().iter_mut().zip(c0.remainder()) {
        s += one(v, *v0);
    }
    s
}

impl<T: Real, const NI: usize, const NW: usize> Controller<T> for Hybrid<T, NI, NW> {
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &ReferenceSample<T>,
        dt: T,
    ) -> ControlOutput<T> {
        if !inputs_finite(measurement, reference, dt) {
            return self.last.held(Fault::NonFiniteInput);
        }
        let (e4, de4) = slider_errors(measurement, reference);
        let (parts, smc_next) = self.cfg.smc.evaluate(&self.smc, e4, de4, dt);
        if !(parts.u.is_finite() && parts.s4.is_finite() && parts.ds4.is_finite()) {
            return self.last.held(Fault::NonFiniteOutput);
        }
        let x = self
            .cfg
            .inputs
            .evaluate(measurement, reference, e4, de4, parts.s4);
        let ad = self.cfg.adaptation;
        // The network step is computed but not committed, so a fault leaves no trace.
        let Ok(y) = self.net.compute(&x) else {
            return self.last.held(Fault::NonFiniteOutput);
        };
        // dU_NN/dW = c_y dy/dW and its squared norm.
        let g2 = if ad.enabled {
            let c_y = self.cfg.output_scale;
            match self
                .net
                .scaled_gradient_into(&x, ad.gradient, c_y, &mut self.grad)
            {
                Ok(g2) => g2,
                Err(_) => return self.last.held(Fault::NonFiniteOutput),
            }
        } else {
            T::zero()
        };
        let u_nn = self.cfg.output_scale * y;
        let u = parts.u + u_nn;
        if !(u_nn.is_finite() && u.is_finite()) {
            return self.last.held(Fault::NonFiniteOutput);
        }
        self.net.commit();
        let (force, saturated) = self.cfg.smc.force_limit.apply(u);
        if ad.enabled {
            // The law's view of s4: low-passed (backward Euler, stable for any dt; a zero
            // time constant passes s4 through exactly), then clipped.
            let s4f = if ad.s4_filter > T::zero() {
                self.s4_filtered + dt / (ad.s4_filter + dt) * (parts.s4 - self.s4_filtered)
            } else {
                parts.s4
            };
            // A non-finite filter state would stay so: restart it from this s4 instead.
            self.s4_filtered = if s4f.is_finite() { s4f } else { parts.s4 };
            self.saturated_for = if saturated {
                self.saturated_for + dt
            } else {
                T::zero()
            };
            let frozen =
                saturated && ad.freeze_when_saturated && self.saturated_for > ad.freeze_delay;
            // The clip by comparisons (`max`/`min` are calls on a Cortex-M); s4 is finite.
            let f = self.s4_filtered;
            let mut s = if f > ad.s4_limit {
                ad.s4_limit
            } else if f < -ad.s4_limit {
                -ad.s4_limit
            } else {
                f
            };
            // Outside the dead zone and not frozen: the update moves the weights. Otherwise
            // the same passes run with a zero step (constant cost per step).
            let active = self.s4_filtered.abs() > ad.s4_dead_zone && !frozen;
            let leak_rate = ad.sigma + ad.e_modification * s.abs();
            if ad.authority_weighting {
                let r = self.cfg.model.reduced(measurement.q[0]);
                s *= r.da * r.da / r.j * self.inv_b_max;
            }
            let dmin = self.net.config().d_min;
            let (current, spare) = self.net.weights_and_spare();
            let next = adapted(
                &ad, current, &self.w0, &self.grad, g2, s, leak_rate, dt, active, dmin, spare,
            );
            match next {
                Some(n2) => {
                    // Every entry written, finite and guarded.
                    self.net.commit_spare_weights();
                    self.weight_norm = n2.native_sqrt();
                }
                None => self.rejected = self.rejected.saturating_add(1),
            }
        }
        self.smc = smc_next.with_anti_windup(&self.smc, saturated, e4, u);
        self.last = ControlOutput {
            force,
            u_smc: parts.u,
            u_nn,
            e4,
            s4: parts.s4,
            weight_norm: self.weight_norm,
            saturated,
            fault: Fault::None,
        };
        self.last
    }

    fn reset(&mut self) {
        // The offline weights passed validation in `new`, so this cannot fail.
        let _ = self.net.set_weights(self.w0);
        self.weight_norm = self.w0.norm_squared().native_sqrt();
        self.net.reset();
        self.smc = SmcState::new();
        self.last = ControlOutput::zero();
        self.rejected = 0;
        self.s4_filtered = T::zero();
        self.saturated_for = T::zero();
    }
}

pub mod normalization;
#[cfg(test)]
mod tests;
mod tuned;
mod tuned_weights;

pub use tuned::{tuned_weights, TUNED_NI, TUNED_NW, TUNED_OUTPUT_SCALE, TUNED_WEIGHTS};
