//! A wavelet-neural-network (WNN) controller after Wai (2003), the second baseline of the
//! paper's comparison.
//!
//! The paper names the controller (section 5) but does not describe it. This is the project's
//! reading of the usual structure of such controllers, written to be a fair baseline (tuned as
//! carefully as the proposed controller), not a transcription of Wai's paper:
//!
//! ```text
//! e4 = a_d - a,  de4 = da_d - qd4,  s4 = de4 + lambda e4
//! x  = (c1 s4, c2 e4)  or  (c1 e4, c2 de4)         (inputs, scaled to about [-1, 1])
//! z_jk = (x_k - m_jk) / d_jk,  phi(z) = -z exp(-z^2/2)          (no self-feedback)
//! Phi_j = prod_k phi(z_jk),    u_wnn = sum_j w_j Phi_j            (NW product nodes, N)
//! u_rb  = k_rb sat(s4 / b)     (sign(s4) when b = 0)              (robust compensator)
//! u_pd  = kp e4 + kd de4                                           (optional PD term)
//! F1    = limit(u_wnn + u_rb + u_pd)
//! ```
//!
//! Online learning, every sample, by gradient descent of `s4^2/2` with the plant's input gain
//! taken as a positive constant absorbed in the rates (a larger F1 accelerates the slider and
//! lowers `ds4/dt`), so `W += eta dt s4 du_wnn/dW` for `W = (w, m, d)`:
//!
//! ```text
//! du/dw_j  = Phi_j
//! du/dm_jk = -w_j G_jk / d_jk,        G_jk = dPhi_j/dz_jk = phi'(z_jk) prod_{i != k} phi(z_ji)
//! du/dd_jk = -w_j G_jk z_jk / d_jk,   phi'(z) = (z^2 - 1) exp(-z^2/2)
//! ```
//!
//! followed by the guards: dilations `d_jk >= d_min` (dilation guard), translations
//! `|m_jk| <= m_max`, output weights projected onto `|w| <= w_max` (norm bound). Learning is
//! frozen on a sample where the force limit is active and `s4` asks for more of the same sign
//! (no learning wind-up). The robust gain may adapt as an estimate of the approximation-error
//! bound, `k_rb += eta_rb |s4| dt`, capped at `k_rb_max`.
//!
//! Fault policy of [`crate::control`]: on a non-finite input or result the weights and the
//! robust gain stay as they were and the last safe output is returned, flagged.
//!
//! ```
//! use slidercrank_control::control::{Controller, Fault, Measurement};
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_control::reference::SineReference;
//! use slidercrank_control::wnn::{WaiWnn, WaiWnnConfig};
//!
//! let mech = SliderCrank::<f64>::paper();
//! let mut wnn = WaiWnn::<f64, 5>::new(WaiWnnConfig::tuned()).unwrap();
//! let r = SineReference::paper().sample(&mech, 0.5);
//! let (q, qd) = mech.state_from_reduced(r.theta1 + 0.01, r.omega1);
//! let out = wnn.update(&Measurement { q, qd }, &r, 1e-3);
//! assert_eq!(out.fault, Fault::None);
//! assert!(out.force.is_finite());
//! // The output weights start at zero, so the first force is the robust and PD terms only ...
//! assert_eq!(out.u_nn, 0.0);
//! // ... and the network has started learning.
//! assert!(wnn.weights().w.iter().any(|w| *w != 0.0));
//! ```

use crate::control::{
    check_non_negative, check_positive, inputs_finite, ConfigError, ControlOutput, Controller,
    Fault, ForceLimit, Measurement, TUNED_FORCE_LIMIT,
};
use crate::reference::ReferenceSample;
use crate::{c, Real};

/// Number of network inputs (both input choices have two).
pub const NI: usize = 2;

/// Which error signals feed the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WnnInputs {
    /// `(s4, e4)`.
    SlidingError,
    /// `(e4, de4)`.
    ErrorRate,
}

/// The adapted weights of the network.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WnnWeights<T, const NW: usize> {
    /// Translations `m[j][k]`.
    pub m: [[T; NI]; NW],
    /// Dilations `d[j][k]` (kept `>= d_min`).
    pub d: [[T; NI]; NW],
    /// Output weights `w[j]`, N.
    pub w: [T; NW],
}

impl<T: Real, const NW: usize> WnnWeights<T, NW> {
    /// The default initial layout: translations spread evenly over `[-1, 1]` along the
    /// diagonal `m_j1 = m_j2` (one node at 0 for `NW = 1`), dilations `d0`, output weights 0.
    pub fn diagonal(d0: T) -> Self {
        let mut m = [[T::zero(); NI]; NW];
        for (j, row) in m.iter_mut().enumerate() {
            let v = if NW > 1 {
                c::<T>(-1.0) + c::<T>(2.0 * j as f64 / (NW - 1) as f64)
            } else {
                T::zero()
            };
            *row = [v; NI];
        }
        WnnWeights {
            m,
            d: [[d0; NI]; NW],
            w: [T::zero(); NW],
        }
    }

    /// Euclidean norm of all the weights `(m, d, w)`.
    pub fn norm(&self) -> T {
        let mut s = T::zero();
        for j in 0..NW {
            for k in 0..NI {
                s += self.m[j][k] * self.m[j][k] + self.d[j][k] * self.d[j][k];
            }
            s += self.w[j] * self.w[j];
        }
        s.native_sqrt()
    }

    fn is_finite(&self) -> bool {
        self.m.iter().flatten().all(|v| v.is_finite())
            && self.d.iter().flatten().all(|v| v.is_finite())
            && self.w.iter().all(|v| v.is_finite())
    }
}

/// Configuration of [`WaiWnn`] (`NW` product nodes, `2 NW` wavelets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaiWnnConfig<T: Real, const NW: usize> {
    /// The network's inputs.
    pub inputs: WnnInputs,
    /// Slope of the sliding variable `s4 = de4 + lambda e4`, 1/s (finite, > 0).
    pub lambda: T,
    /// Input scales `c_k` (finite, > 0): `x_k = c_k * signal_k`.
    pub input_scale: [T; NI],
    /// Initial weights (after [`WaiWnn::reset`] too).
    pub init: WnnWeights<T, NW>,
    /// Learning rate of the output weights, N/m (`dw = eta_w s4 dt Phi`; finite, >= 0;
    /// 0 freezes them).
    pub eta_w: T,
    /// Learning rate of the translations, 1/(N m) (finite, >= 0).
    pub eta_m: T,
    /// Learning rate of the dilations, 1/(N m) (finite, >= 0).
    pub eta_d: T,
    /// Dilation guard: smallest `d_jk` (finite, > 0).
    pub d_min: T,
    /// Bound on `|m_jk|` (finite, > 0).
    pub m_max: T,
    /// Bound on the norm of the output weights, N (finite, > 0).
    pub w_max: T,
    /// Initial robust gain, N (finite, >= 0).
    pub k_rb: T,
    /// Adaptation rate of the robust gain, N/m (`dk_rb = eta_rb |s4| dt`; finite, >= 0; 0 keeps
    /// it fixed).
    pub eta_rb: T,
    /// Cap of the robust gain, N (finite, >= k_rb).
    pub k_rb_max: T,
    /// Boundary layer `b` of the robust term, m/s (finite, >= 0; 0 is the sign function).
    pub boundary_layer: T,
    /// PD proportional gain, N/m (finite, >= 0).
    pub kp: T,
    /// PD derivative gain, N s/m (finite, >= 0).
    pub kd: T,
    /// Online learning on/off.
    pub adapt: bool,
    /// Actuator force limit.
    pub force_limit: ForceLimit<T>,
}

impl<T: Real, const NW: usize> WaiWnnConfig<T, NW> {
    /// Settings a reader of the paper would pick (the paper gives none, an assumption): inputs
    /// `(s4, e4)` with `lambda = 10 1/s`, scales 10 s/m and 100 1/m (1 cm/s and 1 cm map to 0.1 and 1),
    /// diagonal initial layout with `d = 1`, `eta_w = 1e4`, `eta_m = eta_d = 10`, fixed robust
    /// gain 1 N with a 0.01 m/s boundary layer, no PD term, `d_min = 0.05`, `m_max = 3`,
    /// `w_max = 200 N`; no force limit.
    pub fn paper() -> Self {
        WaiWnnConfig {
            inputs: WnnInputs::SlidingError,
            lambda: c(10.0),
            input_scale: [c(10.0), c(100.0)],
            init: WnnWeights::diagonal(T::one()),
            eta_w: c(1.0e4),
            eta_m: c(10.0),
            eta_d: c(10.0),
            d_min: c(0.05),
            m_max: c(3.0),
            w_max: c(200.0),
            k_rb: T::one(),
            eta_rb: T::zero(),
            k_rb_max: T::one(),
            boundary_layer: c(0.01),
            kp: T::zero(),
            kd: T::zero(),
            adapt: true,
            force_limit: ForceLimit::none(),
        }
    }

    /// The project's tuning (see `docs/baselines.md`): inputs `(s4, e4)` with
    /// `lambda = 40 1/s`, the paper preset's scales and layout, `eta_w = 3e5`,
    /// `eta_m = eta_d = 10`, robust gain adapted from 2 N (`eta_rb = 10`, cap 10 N) with a
    /// 0.01 m/s boundary layer, a damping term `kd = 20 N s/m` (no `kp`): the best of a scan
    /// (at `NW = 5`) under the criterion all tuned baselines share (in the runner with the
    /// tuned observer: peak force at most 40 N, also with 10 um slider noise, chattering with
    /// that noise at most 1000 N/s, peak force at most 60 N on a 30% heavier plant); force
    /// limit [`TUNED_FORCE_LIMIT`].
    pub fn tuned() -> Self {
        WaiWnnConfig {
            inputs: WnnInputs::SlidingError,
            lambda: c(40.0),
            input_scale: [c(10.0), c(100.0)],
            init: WnnWeights::diagonal(T::one()),
            eta_w: c(3.0e5),
            eta_m: c(10.0),
            eta_d: c(10.0),
            d_min: c(0.05),
            m_max: c(3.0),
            w_max: c(200.0),
            k_rb: c(2.0),
            eta_rb: c(10.0),
            k_rb_max: c(10.0),
            boundary_layer: c(0.01),
            kp: T::zero(),
            kd: c(20.0),
            adapt: true,
            force_limit: ForceLimit::new(c(TUNED_FORCE_LIMIT)).unwrap_or_default(),
        }
    }

    /// Checks every parameter and the initial weights.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive(self.lambda, "lambda")?;
        for s in self.input_scale {
            check_positive(s, "input_scale")?;
        }
        check_non_negative(self.eta_w, "eta_w")?;
        check_non_negative(self.eta_m, "eta_m")?;
        check_non_negative(self.eta_d, "eta_d")?;
        check_positive(self.d_min, "d_min")?;
        check_positive(self.m_max, "m_max")?;
        check_positive(self.w_max, "w_max")?;
        check_non_negative(self.k_rb, "k_rb")?;
        check_non_negative(self.eta_rb, "eta_rb")?;
        check_non_negative(self.k_rb_max, "k_rb_max")?;
        if self.k_rb_max < self.k_rb {
            return Err(ConfigError::OutOfRange("k_rb_max"));
        }
        check_non_negative(self.boundary_layer, "boundary_layer")?;
        check_non_negative(self.kp, "kp")?;
        check_non_negative(self.kd, "kd")?;
        if !self.init.is_finite() {
            return Err(ConfigError::NonFinite("init"));
        }
        if self.init.d.iter().flatten().any(|d| *d < self.d_min) {
            return Err(ConfigError::OutOfRange("init.d"));
        }
        if self.init.m.iter().flatten().any(|m| m.abs() > self.m_max) {
            return Err(ConfigError::OutOfRange("init.m"));
        }
        let wn = self
            .init
            .w
            .iter()
            .fold(T::zero(), |s, w| s + *w * *w)
            .native_sqrt();
        if wn > self.w_max {
            return Err(ConfigError::OutOfRange("init.w"));
        }
        Ok(())
    }
}

impl<T: Real, const NW: usize> Default for WaiWnnConfig<T, NW> {
    fn default() -> Self {
        Self::paper()
    }
}

/// Mother wavelet `phi(z) = -z exp(-z^2/2)` and its derivative `(z^2 - 1) exp(-z^2/2)`.
#[inline(always)]
fn wavelet<T: Real>(z: T) -> (T, T) {
    let z2 = z * z;
    // In f32 the crate's own exp (libm's expf computes in f64); in f64 libm's, as before.
    let g = (-c::<T>(0.5) * z2).native_exp();
    (-z * g, (z2 - T::one()) * g)
}

/// The Wai-style WNN controller with `NW` product nodes (see the [module documentation](self)).
///
/// [`ControlOutput::u_nn`] is the network's output `u_wnn`, [`ControlOutput::u_smc`] the robust
/// and PD terms, both before the limit; [`ControlOutput::weight_norm`] is the norm of all the
/// adapted weights `(m, d, w)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaiWnn<T: Real, const NW: usize> {
    cfg: WaiWnnConfig<T, NW>,
    weights: WnnWeights<T, NW>,
    k_rb: T,
    last: ControlOutput<T>,
}

impl<T: Real, const NW: usize> WaiWnn<T, NW> {
    /// A controller from a checked configuration (weights from `cfg.init`).
    pub fn new(cfg: WaiWnnConfig<T, NW>) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(WaiWnn {
            cfg,
            weights: cfg.init,
            k_rb: cfg.k_rb,
            last: ControlOutput::zero(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &WaiWnnConfig<T, NW> {
        &self.cfg
    }

    /// Replaces the configuration (checked first; the adapted weights and robust gain are kept,
    /// the latter clipped to the new cap).
    pub fn set_config(&mut self, cfg: WaiWnnConfig<T, NW>) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = cfg;
        self.k_rb = self.k_rb.min(cfg.k_rb_max);
        Ok(())
    }

    /// The current (adapted) weights.
    pub fn weights(&self) -> &WnnWeights<T, NW> {
        &self.weights
    }

    /// The current robust gain, N.
    pub fn robust_gain(&self) -> T {
        self.k_rb
    }

    /// The network's output for inputs `x` (already scaled) with the current weights, and
    /// the gradient of the output with respect to `(m, d, w)`.
    fn forward(&self, x: &[T; NI]) -> (T, WnnWeights<T, NW>) {
        let wt = &self.weights;
        let mut grad = WnnWeights {
            m: [[T::zero(); NI]; NW],
            d: [[T::zero(); NI]; NW],
            w: [T::zero(); NW],
        };
        let mut u = T::zero();
        for j in 0..NW {
            let mut z = [T::zero(); NI];
            let mut phi = [T::zero(); NI];
            let mut dphi = [T::zero(); NI];
            for k in 0..NI {
                z[k] = (x[k] - wt.m[j][k]) / wt.d[j][k];
                let (p, dp) = wavelet(z[k]);
                phi[k] = p;
                dphi[k] = dp;
            }
            let prod = phi.iter().fold(T::one(), |a, p| a * *p);
            u += wt.w[j] * prod;
            grad.w[j] = prod;
            for k in 0..NI {
                // dPhi_j/dz_jk = phi'(z_jk) prod_{i != k} phi(z_ji) (no division by phi).
                let mut g = dphi[k];
                for (i, p) in phi.iter().enumerate() {
                    if i != k {
                        g *= *p;
                    }
                }
                let wg = wt.w[j] * g / wt.d[j][k];
                grad.m[j][k] = -wg;
                grad.d[j][k] = -wg * z[k];
            }
        }
        (u, grad)
    }
}

impl<T: Real, const NW: usize> Controller<T> for WaiWnn<T, NW> {
    fn update(&mut self, m: &Measurement<T>, r: &ReferenceSample<T>, dt: T) -> ControlOutput<T> {
        if !inputs_finite(m, r, dt) {
            return self.last.held(Fault::NonFiniteInput);
        }
        let cfg = &self.cfg;
        let e4 = r.a - m.q[3];
        let de4 = r.da - m.qd[3];
        let s4 = de4 + cfg.lambda * e4;
        let x = match cfg.inputs {
            WnnInputs::SlidingError => [cfg.input_scale[0] * s4, cfg.input_scale[1] * e4],
            WnnInputs::ErrorRate => [cfg.input_scale[0] * e4, cfg.input_scale[1] * de4],
        };
        let (u_wnn, grad) = self.forward(&x);
        let sw = if cfg.boundary_layer > T::zero() {
            (s4 / cfg.boundary_layer).max(-T::one()).min(T::one())
        } else if s4 > T::zero() {
            T::one()
        } else if s4 < T::zero() {
            -T::one()
        } else {
            T::zero()
        };
        let u_rb = self.k_rb * sw;
        let u_pd = cfg.kp * e4 + cfg.kd * de4;
        let u_fb = u_rb + u_pd;
        let u = u_wnn + u_fb;
        let (force, saturated) = cfg.force_limit.apply(u);

        // Online learning (on a copy: committed only if everything stays finite).
        let mut wt = self.weights;
        let mut k_rb = self.k_rb;
        let frozen = saturated && s4 * u > T::zero();
        if cfg.adapt {
            // Frozen: the same arithmetic with a zero step (the cost of a step does not depend
            // on the data; the guards below leave guarded weights as they are).
            let (g, s4_abs) = if frozen {
                (T::zero(), T::zero())
            } else {
                (s4 * dt, s4.abs())
            };
            for j in 0..NW {
                wt.w[j] += cfg.eta_w * g * grad.w[j];
                for k in 0..NI {
                    wt.m[j][k] += cfg.eta_m * g * grad.m[j][k];
                    wt.d[j][k] += cfg.eta_d * g * grad.d[j][k];
                    // Guards: dilation floor, translation bound.
                    wt.d[j][k] = wt.d[j][k].max(cfg.d_min);
                    wt.m[j][k] = wt.m[j][k].max(-cfg.m_max).min(cfg.m_max);
                }
            }
            let wn =
                wt.w.iter()
                    .fold(T::zero(), |s, w| s + *w * *w)
                    .native_sqrt();
            // Scaled back onto the ball |w| <= w_max (a factor of 1 inside it).
            let f = if wn > cfg.w_max {
                cfg.w_max / wn
            } else {
                T::one()
            };
            for w in wt.w.iter_mut() {
                *w *= f;
            }
            k_rb = (k_rb + cfg.eta_rb * s4_abs * dt).min(cfg.k_rb_max);
        }
        let out = ControlOutput {
            force,
            u_smc: u_fb,
            u_nn: u_wnn,
            e4,
            s4,
            weight_norm: wt.norm(),
            saturated,
            fault: Fault::None,
        };
        if !out.is_finite() || !wt.is_finite() || !k_rb.is_finite() {
            return self.last.held(Fault::NonFiniteOutput);
        }
        self.weights = wt;
        self.k_rb = k_rb;
        self.last = out;
        out
    }

    fn reset(&mut self) {
        self.weights = self.cfg.init;
        self.k_rb = self.cfg.k_rb;
        self.last = ControlOutput::zero();
    }
}

#[cfg(test)]
mod tests;
