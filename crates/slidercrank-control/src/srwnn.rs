//! Self-recurrent wavelet neural network (SRWNN), sections 4.1–4.2 of the paper.
//!
//! Forward pass (eqs. 18–23), per wavelon `(j, k)` (product node `j`, input `k`):
//!
//! ```text
//! u_jk(n) = x_k(n) + theta_jk phi_jk(n-1)
//! z_jk(n) = (u_jk(n) - m_jk) / d_jk
//! phi_jk(n) = phi(z_jk(n)),            phi(z) = -z exp(-z^2 / 2)
//! Phi_j(n) = prod_k phi_jk(n)
//! y(n) = sum_j w_j Phi_j(n) + sum_k a_k x_k(n)
//! ```
//!
//! The memory `phi_jk(n-1)` is explicit state ([`Srwnn::reset`] zeroes it). Gradients
//! `dy(n)/dW` come in two modes ([`GradientMode`]):
//!
//! * **Truncated**: eqs. (29)–(33) with `phi_jk(n-1)` held constant, but with the product
//!   rule that eq. (34) omits: `dPhi_j/dz_jk = phi'(z_jk) prod_{i != k} phi(z_ji)`.
//! * **Exact** (real-time recurrent learning): `phi_jk(n-1)` depends on `m_jk, d_jk,
//!   theta_jk` (and on nothing else, since each wavelon feeds back only onto itself), so three
//!   sensitivities per wavelon, `P_jk = d phi_jk(n-1) / d(m_jk, d_jk, theta_jk)`, are carried
//!   as state and updated every step:
//!
//! ```text
//! dz/dm     = (theta P_m - 1) / d
//! dz/dd     = (theta P_d - z) / d
//! dz/dtheta = (phi(n-1) + theta P_theta) / d
//! P(n)      = phi'(z) dz/d(m, d, theta)
//! ```
//!
//! The sensitivities are updated on every forward step, so `run` followed by an exact
//! gradient is the gradient through the whole sequence since the last reset.
//!
//! Robustness: every dilation satisfies `|d_jk| >= d_min` (clamped with its sign kept, zero
//! goes to `+d_min`) whenever weights enter the network; non-finite inputs or weights are
//! rejected with an [`SrwnnError`] and leave the network unchanged; a step whose results would
//! not be finite is rejected the same way (state untouched).
//!
//! ```
//! use slidercrank_control::srwnn::{GradientMode, Srwnn, Weights};
//! let mut net = Srwnn::<f64, 2, 2>::paper();
//! let y = net.forward(&[0.01, -0.02]).unwrap();
//! assert!(y.is_finite());
//! let mut g = Weights::zeros();
//! let y2 = net.forward_gradient(&[0.01, -0.02], GradientMode::Exact, &mut g).unwrap();
//! assert_eq!(g.a, [0.01, -0.02]); // dy/da_k = x_k
//! assert!(y2.is_finite());
//! ```

mod blob;
mod exp;
mod optim;
mod rng;
mod weights;

pub use blob::{
    blob_len, blob_len_v2, crc32, decode, decode_normalized, encode, encode_normalized,
    v1_normalization, BlobError, BlobHeader, BlobScalar, Decoded, Dtype, BLOB_CHECKSUM_LEN,
    BLOB_HEADER_LEN, BLOB_MAGIC, BLOB_VERSION,
};
pub(crate) use exp::exp_f32;
pub use exp::exp_poly;
pub use optim::{Adam, Momentum, Optimizer, Sgd};
pub use rng::SplitMix64;
pub(crate) use weights::sum_sq;
pub use weights::{Group, Slot, Weights};

use nalgebra::RealField;

/// Errors of the SRWNN. Small and `Copy` so it can travel through firmware code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SrwnnError {
    /// An input `x_k` was NaN or infinite (its index `k`).
    NonFiniteInput {
        /// Index of the offending input.
        index: usize,
    },
    /// A weight was NaN or infinite (its flat index).
    NonFiniteWeight {
        /// Flat index of the offending weight.
        index: usize,
    },
    /// The training target was NaN or infinite.
    NonFiniteTarget,
    /// The step would have produced a non-finite output, memory or gradient; nothing changed.
    NonFiniteResult,
    /// A configuration value is invalid (the name of the field).
    InvalidConfig(&'static str),
    /// A flat vector had the wrong length.
    BadLength {
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A flat index was out of range.
    IndexOutOfRange {
        /// The index.
        index: usize,
        /// The vector length.
        len: usize,
    },
}

impl core::fmt::Display for SrwnnError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SrwnnError::NonFiniteInput { index } => write!(f, "input {index} is not finite"),
            SrwnnError::NonFiniteWeight { index } => {
                write!(f, "weight {index} (flat index) is not finite")
            }
            SrwnnError::NonFiniteTarget => write!(f, "training target is not finite"),
            SrwnnError::NonFiniteResult => {
                write!(
                    f,
                    "the step would produce non-finite values; state left unchanged"
                )
            }
            SrwnnError::InvalidConfig(name) => write!(f, "invalid configuration value: {name}"),
            SrwnnError::BadLength { expected, got } => {
                write!(f, "expected length {expected}, got {got}")
            }
            SrwnnError::IndexOutOfRange { index, len } => {
                write!(f, "index {index} out of range for length {len}")
            }
        }
    }
}

/// Gradient mode of [`Srwnn::forward_gradient`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GradientMode {
    /// `phi_jk(n-1)` treated as a constant (the paper's eqs. 30–32), product rule included.
    #[default]
    Truncated,
    /// Real-time recurrent learning through the self-feedback.
    Exact,
}

/// One value per weight group of eq. (27): learning rates, clamping limits, ...
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PerGroup<T> {
    /// For the linear weights `a_k`.
    pub a: T,
    /// For the translations `m_jk`.
    pub m: T,
    /// For the dilations `d_jk`.
    pub d: T,
    /// For the self-feedback gains `theta_jk`.
    pub theta: T,
    /// For the output weights `w_j`.
    pub w: T,
}

/// Learning rates `diag(eta_a, eta_m, eta_d, eta_theta, eta_w)` of eq. (27).
pub type LearningRates<T> = PerGroup<T>;

impl<T: RealField + Copy> PerGroup<T> {
    /// The same value for every group.
    pub fn uniform(v: T) -> Self {
        Self {
            a: v,
            m: v,
            d: v,
            theta: v,
            w: v,
        }
    }

    /// The value of group `g`.
    pub fn get(&self, g: Group) -> T {
        match g {
            Group::A => self.a,
            Group::M => self.m,
            Group::D => self.d,
            Group::Theta => self.theta,
            Group::W => self.w,
        }
    }

    /// Checks that every value is finite and `>= 0` (learning rates).
    pub fn validate_rates(&self) -> Result<(), SrwnnError> {
        let names = [
            (self.a, "lr.a"),
            (self.m, "lr.m"),
            (self.d, "lr.d"),
            (self.theta, "lr.theta"),
            (self.w, "lr.w"),
        ];
        for (v, n) in names {
            if !v.is_finite() || v < T::zero() {
                return Err(SrwnnError::InvalidConfig(n));
            }
        }
        Ok(())
    }
}

/// Configuration (values that do not change while the network runs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrwnnConfig<T> {
    /// Smallest allowed `|d_jk|` (dilation guard); finite and `> 0`. Default `1e-3`.
    pub d_min: T,
    /// Bound on `|P_jk|`, the recurrent sensitivities of exact mode; they are clipped to it
    /// (counted in [`Srwnn::sensitivity_clips`]) so that chaotic self-feedback cannot
    /// overflow them. Finite and `> 0`. Default `1e8`.
    pub sensitivity_limit: T,
}

impl<T: RealField + Copy> Default for SrwnnConfig<T> {
    fn default() -> Self {
        Self {
            d_min: nalgebra::convert(1e-3),
            sensitivity_limit: nalgebra::convert(1e8),
        }
    }
}

impl<T: RealField + Copy> SrwnnConfig<T> {
    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SrwnnError> {
        if !self.d_min.is_finite() || self.d_min <= T::zero() {
            return Err(SrwnnError::InvalidConfig("d_min"));
        }
        if !self.sensitivity_limit.is_finite() || self.sensitivity_limit <= T::zero() {
            return Err(SrwnnError::InvalidConfig("sensitivity_limit"));
        }
        Ok(())
    }
}

/// The recurrent state: the memory `phi_jk(n-1)` and its sensitivities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrwnnState<T, const NI: usize, const NW: usize> {
    /// `phi_jk(n-1)`, `memory[j][k]`; `|phi| <= exp(-1/2)`.
    pub memory: [[T; NI]; NW],
    /// `d phi_jk(n-1) / d(m_jk, d_jk, theta_jk)`, `sens[j][k] = [P_m, P_d, P_theta]`.
    pub sens: [[[T; 3]; NI]; NW],
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> SrwnnState<T, NI, NW> {
    /// The reset state (all zero).
    pub fn zeros() -> Self {
        Self {
            memory: [[T::zero(); NI]; NW],
            sens: [[[T::zero(); 3]; NI]; NW],
        }
    }

    fn is_finite(&self) -> bool {
        self.memory.iter().flatten().all(|v| v.is_finite())
            && self.sens.iter().flatten().flatten().all(|v| v.is_finite())
    }
}

/// Ranges of a uniform random initialization, per group (`lo`, `hi`); dilations are drawn
/// in magnitude and given a random sign only if `d_random_sign`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitRanges {
    /// Range of `a_k`.
    pub a: (f64, f64),
    /// Range of `m_jk`.
    pub m: (f64, f64),
    /// Range of `d_jk`.
    pub d: (f64, f64),
    /// Range of `theta_jk`.
    pub theta: (f64, f64),
    /// Range of `w_j`.
    pub w: (f64, f64),
}

impl Default for InitRanges {
    /// For inputs scaled to about `[-1, 1]`: `a, w` in `[-0.5, 0.5]`, `m` in `[-1, 1]`, `d` in
    /// `[0.5, 1.5]`, `theta` in `[-0.3, 0.3]`.
    fn default() -> Self {
        Self {
            a: (-0.5, 0.5),
            m: (-1.0, 1.0),
            d: (0.5, 1.5),
            theta: (-0.3, 0.3),
            w: (-0.5, 0.5),
        }
    }
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Weights<T, NI, NW> {
    /// Random weights, uniform in the given ranges, from a seeded [`SplitMix64`] stream
    /// consumed in flat order (reproducible on every platform).
    pub fn random(seed: u64, ranges: &InitRanges) -> Self {
        let mut rng = SplitMix64::new(seed);
        let mut out = Self::zeros();
        for (i, v) in out.iter_mut().enumerate() {
            let (lo, hi) = match Self::slot(i).map(Slot::group).unwrap_or(Group::W) {
                Group::A => ranges.a,
                Group::M => ranges.m,
                Group::D => ranges.d,
                Group::Theta => ranges.theta,
                Group::W => ranges.w,
            };
            *v = nalgebra::convert(rng.uniform(lo, hi));
        }
        out
    }
}

/// `v > 0`, false for NaN.
#[inline]
pub(crate) fn is_positive<T: RealField + Copy>(v: T) -> bool {
    v > T::zero()
}

/// Mother wavelet `phi(z) = -z exp(-z^2/2)` and its derivative `(z^2 - 1) exp(-z^2/2)`.
///
/// `exp` is [`exp_poly`] (branch-free and inlinable, so loops over the wavelons vectorize;
/// accuracy in its docs: within 2 ulp of `std`'s `exp` in f64 and f32).
#[inline(always)]
pub fn wavelet<T: RealField + Copy>(z: T) -> (T, T) {
    let half: T = nalgebra::convert(0.5);
    let z2 = z * z;
    let g = exp_poly(-half * z2);
    (-z * g, (z2 - T::one()) * g)
}

/// The self-recurrent wavelet neural network with `NI` inputs and `NW` product nodes
/// (`NI * NW` wavelons).
///
/// Equality and `Debug` cover the network's value (weights, configuration, recurrent state,
/// clip count), not the scratch buffers a step is computed in.
#[derive(Clone, Copy)]
pub struct Srwnn<T, const NI: usize, const NW: usize> {
    /// `weights[wcur as usize]` are the weights; a training or adaptation step writes the new
    /// ones into the other buffer and commits them by flipping `wcur` (no copy of the weight
    /// vector per step, and nothing changes if the step fails), like `states` and `cur`.
    weights: [Weights<T, NI, NW>; 2],
    wcur: bool,
    config: SrwnnConfig<T>,
    /// `states[cur as usize]` is the recurrent state; a step is computed into the other one and
    /// committed by flipping `cur` (no copy, and nothing changes if the step fails). A `bool`
    /// rather than a `usize` so that the index is provably in bounds: no bounds check, no
    /// panic path in a step.
    states: [SrwnnState<T, NI, NW>; 2],
    cur: bool,
    sens_clips: u32,
    /// Per-step scratch (not part of the network's value).
    tmp: Scratch<T, NI, NW>,
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> PartialEq for Srwnn<T, NI, NW> {
    fn eq(&self, other: &Self) -> bool {
        self.weights() == other.weights()
            && self.config == other.config
            && self.state() == other.state()
            && self.sens_clips == other.sens_clips
    }
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> core::fmt::Debug for Srwnn<T, NI, NW> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Srwnn")
            .field("weights", self.weights())
            .field("config", &self.config)
            .field("state", self.state())
            .field("sens_clips", &self.sens_clips)
            .finish()
    }
}

impl<T: RealField + Copy> Srwnn<T, 2, 2> {
    /// The paper's initial weights, eq. (58), read as `N_i = 2`, `N_w = 2` (j major), with
    /// the default configuration.
    ///
    /// ```
    /// let net = slidercrank_control::srwnn::Srwnn::<f32, 2, 2>::paper();
    /// assert_eq!(net.weights().d[1], [0.15, 6.4]);
    /// ```
    pub fn paper() -> Self {
        let c = |v: f64| -> T { nalgebra::convert(v) };
        let w = Weights {
            a: [c(0.1999), c(3.5)],
            m: [[c(3.7), c(1.3)], [c(7.1), c(6.0)]],
            d: [[c(0.7), c(1.8999)], [c(0.15), c(6.4)]],
            theta: [[c(12.7), c(10.4)], [c(5.5), c(0.9)]],
            w: [c(2.3), c(1.2)],
        };
        Self::from_parts(w, SrwnnConfig::default())
    }
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Srwnn<T, NI, NW> {
    /// Number of weights, `NI + 3 NI NW + NW`.
    pub const N_WEIGHTS: usize = Weights::<T, NI, NW>::LEN;

    /// The network from its parts (no checks, no guard), memory reset.
    fn from_parts(weights: Weights<T, NI, NW>, config: SrwnnConfig<T>) -> Self {
        Self {
            weights: [weights, Weights::zeros()],
            wcur: false,
            config,
            states: [SrwnnState::zeros(); 2],
            cur: false,
            sens_clips: 0,
            tmp: Scratch::zeros(),
        }
    }

    /// A network with the given weights and configuration, memory reset. Dilations smaller
    /// than `d_min` in magnitude are raised to it (sign kept).
    pub fn new(weights: Weights<T, NI, NW>, config: SrwnnConfig<T>) -> Result<Self, SrwnnError> {
        config.validate()?;
        if let Some(index) = weights.first_non_finite() {
            return Err(SrwnnError::NonFiniteWeight { index });
        }
        let mut net = Self::from_parts(weights, config);
        net.guard_dilations();
        Ok(net)
    }

    /// Random weights ([`Weights::random`] with [`InitRanges::default`]), default config.
    pub fn random(seed: u64) -> Self {
        let mut net = Self::from_parts(
            Weights::random(seed, &InitRanges::default()),
            SrwnnConfig::default(),
        );
        net.guard_dilations();
        net
    }

    /// The current weights.
    pub fn weights(&self) -> &Weights<T, NI, NW> {
        &self.weights[usize::from(self.wcur)]
    }

    /// The current weights, mutably (only for in-place changes that keep them finite and
    /// guarded).
    #[inline(always)]
    fn weights_mut(&mut self) -> &mut Weights<T, NI, NW> {
        &mut self.weights[usize::from(self.wcur)]
    }

    /// The current weights and the spare buffer (its contents are garbage) that a new weight
    /// vector is computed into, committed by [`Self::commit_spare_weights`].
    #[inline(always)]
    pub(crate) fn weights_and_spare(&mut self) -> (&Weights<T, NI, NW>, &mut Weights<T, NI, NW>) {
        let [w0, w1] = &mut self.weights;
        if !self.wcur {
            (&*w0, w1)
        } else {
            (&*w1, w0)
        }
    }

    /// Makes the spare buffer the current weights. The caller must have written every entry
    /// of it, finite and with the dilation guard applied ([`guard_dilation`]).
    #[inline(always)]
    pub(crate) fn commit_spare_weights(&mut self) {
        self.wcur = !self.wcur;
    }

    /// The configuration.
    pub fn config(&self) -> &SrwnnConfig<T> {
        &self.config
    }

    /// Replaces the configuration (re-applies the dilation guard; state kept).
    pub fn set_config(&mut self, config: SrwnnConfig<T>) -> Result<(), SrwnnError> {
        config.validate()?;
        self.config = config;
        self.guard_dilations();
        Ok(())
    }

    /// Replaces the weights (dilation guard applied). The memory is kept; the recurrent
    /// sensitivities then refer to the old weights (call [`Self::reset`] for a clean start).
    /// Non-finite weights are rejected and nothing changes.
    pub fn set_weights(&mut self, weights: Weights<T, NI, NW>) -> Result<(), SrwnnError> {
        if let Some(index) = weights.first_non_finite() {
            return Err(SrwnnError::NonFiniteWeight { index });
        }
        *self.weights_mut() = weights;
        self.guard_dilations();
        Ok(())
    }

    /// The recurrent state (memory and sensitivities).
    pub fn state(&self) -> &SrwnnState<T, NI, NW> {
        &self.states[usize::from(self.cur)]
    }

    /// Restores a recurrent state; non-finite state is rejected, and memory beyond the range
    /// of `phi` (`|phi| <= exp(-1/2)`) is rejected too.
    pub fn set_state(&mut self, state: SrwnnState<T, NI, NW>) -> Result<(), SrwnnError> {
        let bound: T = nalgebra::convert(0.606_530_659_712_633_4);
        let tol: T = nalgebra::convert(1e-6);
        if !state.is_finite() {
            return Err(SrwnnError::InvalidConfig("state"));
        }
        if state.memory.iter().flatten().any(|v| v.abs() > bound + tol) {
            return Err(SrwnnError::InvalidConfig("state.memory"));
        }
        self.states[usize::from(self.cur)] = state;
        Ok(())
    }

    /// Zeroes the memory `phi_jk(n-1)`, the recurrent sensitivities and the clip counter.
    pub fn reset(&mut self) {
        self.states[usize::from(self.cur)] = SrwnnState::zeros();
        self.sens_clips = 0;
    }

    /// How many sensitivity entries were clipped to `sensitivity_limit` since the last reset
    /// (saturating). Non-zero means exact-mode gradients are no longer exact.
    pub fn sensitivity_clips(&self) -> u32 {
        self.sens_clips
    }

    /// Euclidean norm of the flat weight vector.
    pub fn weight_norm(&self) -> T {
        self.weights().norm()
    }

    fn guard_dilations(&mut self) {
        let dmin = self.config.d_min;
        for row in self.weights_mut().d.iter_mut() {
            for d in row.iter_mut() {
                if d.abs() < dmin {
                    *d = if d.is_sign_negative() && *d != T::zero() {
                        -dmin
                    } else {
                        dmin
                    };
                }
            }
        }
    }

    /// `W += scale * delta` (all groups), then the dilation guard. If the result would not be
    /// finite, nothing changes and an error is returned.
    pub fn apply_update(&mut self, delta: &Weights<T, NI, NW>, scale: T) -> Result<(), SrwnnError> {
        *self.weights_mut() = self.updated_grouped(delta, &PerGroup::uniform(T::one()), scale)?;
        Ok(())
    }

    /// `W_g += scale * rates_g * delta_g` per group (eq. 26 with eq. 27 when `delta = e dy/dW`
    /// and `scale = 1`), then the dilation guard; nothing changes on a non-finite result.
    pub fn apply_update_grouped(
        &mut self,
        delta: &Weights<T, NI, NW>,
        rates: &PerGroup<T>,
        scale: T,
    ) -> Result<(), SrwnnError> {
        *self.weights_mut() = self.updated_grouped(delta, rates, scale)?;
        Ok(())
    }

    /// The weights after a grouped update (direct loops, no flat-index lookups), dilation
    /// guard applied; an error if any entry is not finite.
    #[allow(clippy::needless_range_loop)]
    fn updated_grouped(
        &self,
        delta: &Weights<T, NI, NW>,
        rates: &PerGroup<T>,
        scale: T,
    ) -> Result<Weights<T, NI, NW>, SrwnnError> {
        let mut w = *self.weights();
        let (sa, sm, sd, st, sw) = (
            scale * rates.a,
            scale * rates.m,
            scale * rates.d,
            scale * rates.theta,
            scale * rates.w,
        );
        let dmin = self.config.d_min;
        // NaN and infinity propagate into the sum, so one check at the end covers every entry.
        let mut chk = T::zero();
        for k in 0..NI {
            w.a[k] += sa * delta.a[k];
            chk += w.a[k];
        }
        for j in 0..NW {
            for k in 0..NI {
                w.m[j][k] += sm * delta.m[j][k];
                w.theta[j][k] += st * delta.theta[j][k];
                let d = guard_dilation(w.d[j][k] + sd * delta.d[j][k], dmin);
                w.d[j][k] = d;
                chk += w.m[j][k] + w.theta[j][k] + d;
            }
            w.w[j] += sw * delta.w[j];
            chk += w.w[j];
        }
        if chk.is_finite() {
            Ok(w)
        } else {
            Err(match w.first_non_finite() {
                Some(index) => SrwnnError::NonFiniteWeight { index },
                // Every entry finite but their sum overflowed: weights beyond any use.
                None => SrwnnError::NonFiniteResult,
            })
        }
    }

    /// Clamps every weight of group `g` to `[-limits_g, limits_g]` (dilations: magnitude in
    /// `[d_min, limits.d]`, sign kept). Limits must be `> 0` (infinity allowed, meaning no
    /// limit); NaN or non-positive limits are rejected.
    pub fn clamp_weights(&mut self, limits: &PerGroup<T>) -> Result<(), SrwnnError> {
        for (v, n) in [
            (limits.a, "limits.a"),
            (limits.m, "limits.m"),
            (limits.d, "limits.d"),
            (limits.theta, "limits.theta"),
            (limits.w, "limits.w"),
        ] {
            // `!is_positive` also catches NaN.
            if !is_positive(v) {
                return Err(SrwnnError::InvalidConfig(n));
            }
        }
        if limits.d < self.config.d_min {
            return Err(SrwnnError::InvalidConfig("limits.d"));
        }
        let w = self.weights().map_grouped(|g, v| {
            let l = limits.get(g);
            v.max(-l).min(l)
        });
        *self.weights_mut() = w;
        self.guard_dilations();
        Ok(())
    }

    /// Scales the whole weight vector down so that its norm is at most `max_norm` (a
    /// projection onto a ball, for robust online adaptation); dilation guard afterwards.
    pub fn project_norm(&mut self, max_norm: T) -> Result<(), SrwnnError> {
        if !is_positive(max_norm) || !max_norm.is_finite() {
            return Err(SrwnnError::InvalidConfig("max_norm"));
        }
        let n = self.weights().norm();
        if n > max_norm {
            let s = max_norm / n;
            *self.weights_mut() = self.weights().map(|v| v * s);
            self.guard_dilations();
        }
        Ok(())
    }

    /// One step of eqs. (18)–(23): returns `y(n)` and advances the memory (and the recurrent
    /// sensitivities). On a non-finite input or result, returns an error and leaves the state
    /// untouched.
    pub fn forward(&mut self, x: &[T; NI]) -> Result<T, SrwnnError> {
        self.compute(x)?;
        Ok(self.commit())
    }

    /// Output of one step without changing the state.
    pub fn peek(&self, x: &[T; NI]) -> Result<T, SrwnnError> {
        let mut next = SrwnnState::zeros();
        let mut tmp = Scratch::zeros();
        compute_step(
            self.weights(),
            &self.config,
            self.state(),
            x,
            &mut next,
            &mut tmp,
        )?;
        Ok(tmp.y)
    }

    /// One step like [`Self::forward`] that also writes `dy(n)/dW` into `grad` (in the mode
    /// asked for). On an error nothing is changed (neither state nor `grad`).
    pub fn forward_gradient(
        &mut self,
        x: &[T; NI],
        mode: GradientMode,
        grad: &mut Weights<T, NI, NW>,
    ) -> Result<T, SrwnnError> {
        self.compute(x)?;
        let mut g = Weights::zeros();
        self.gradient_into(x, mode, &mut g)?;
        *grad = g;
        Ok(self.commit())
    }

    /// One training sample (eqs. 25–28): forward with gradient, error `e = y_d - y`, then
    /// `W_g += eta_g e dy/dW_g`. Returns `e` (the error before the update). On an error
    /// nothing changes.
    pub fn train_step(
        &mut self,
        x: &[T; NI],
        y_target: T,
        lr: &LearningRates<T>,
        mode: GradientMode,
    ) -> Result<T, SrwnnError> {
        if !y_target.is_finite() {
            return Err(SrwnnError::NonFiniteTarget);
        }
        lr.validate_rates()?;
        self.compute(x)?;
        let e = y_target - self.tmp.y;
        // The gradient goes straight into the update (no gradient vector in between), and
        // the new weights into the spare buffer, copied in on success.
        self.trained(x, mode, lr, e)?;
        self.commit_spare_weights();
        self.commit();
        Ok(e)
    }

    /// One training sample with an [`Optimizer`] instead of plain gradient descent: the
    /// optimizer receives the gradient of the loss `J = e^2/2`, `dJ/dW = -e dy/dW` (eq. 28).
    /// On an error nothing changes (network and optimizer).
    pub fn train_step_with<O: Optimizer<T, NI, NW>>(
        &mut self,
        x: &[T; NI],
        y_target: T,
        opt: &mut O,
        mode: GradientMode,
    ) -> Result<T, SrwnnError> {
        if !y_target.is_finite() {
            return Err(SrwnnError::NonFiniteTarget);
        }
        self.compute(x)?;
        let mut g = Weights::zeros();
        self.gradient_into(x, mode, &mut g)?;
        let e = y_target - self.tmp.y;
        let dj = g.map(|v| -e * v);
        // The optimizer updates a copy, so a refused update leaves everything as it was.
        let mut net = *self;
        let mut o = opt.clone();
        o.step(&mut net, &dj)?;
        *self = net;
        *opt = o;
        self.commit();
        Ok(e)
    }

    /// Computes one step into the spare state and the scratch without committing it; returns
    /// `y(n)`. Errors on a non-finite input or result (the state is untouched either way).
    #[inline(always)]
    pub(crate) fn compute(&mut self, x: &[T; NI]) -> Result<T, SrwnnError> {
        let [s0, s1] = &mut self.states;
        let (old, next) = if !self.cur { (&*s0, s1) } else { (&*s1, s0) };
        let w = &self.weights[usize::from(self.wcur)];
        compute_step(w, &self.config, old, x, next, &mut self.tmp)?;
        Ok(self.tmp.y)
    }

    /// Makes the step computed by [`Self::compute`] the current state (memory, sensitivities,
    /// clip count); returns its output.
    #[inline]
    pub(crate) fn commit(&mut self) -> T {
        self.cur = !self.cur;
        self.sens_clips = self.sens_clips.saturating_add(self.tmp.clips);
        self.tmp.y
    }

    /// The state a computed step is written into.
    #[inline(always)]
    fn next_state(&self) -> &SrwnnState<T, NI, NW> {
        &self.states[usize::from(!self.cur)]
    }

    /// Writes `dy/dW` of the computed (not yet committed) step into `out`. On a non-finite
    /// gradient returns `NonFiniteResult` (`out` then holds garbage: callers pass a scratch).
    #[inline(always)]
    pub(crate) fn gradient_into(
        &self,
        x: &[T; NI],
        mode: GradientMode,
        out: &mut Weights<T, NI, NW>,
    ) -> Result<(), SrwnnError> {
        gradient_step(
            self.state(),
            self.next_state(),
            &self.tmp,
            x,
            mode,
            T::one(),
            out,
        )?;
        Ok(())
    }

    /// Writes `scale dy/dW` of the computed (not yet committed) step into `out` and returns
    /// its squared norm; errors as [`Self::gradient_into`].
    #[inline(always)]
    pub(crate) fn scaled_gradient_into(
        &self,
        x: &[T; NI],
        mode: GradientMode,
        scale: T,
        out: &mut Weights<T, NI, NW>,
    ) -> Result<T, SrwnnError> {
        gradient_step(
            self.state(),
            self.next_state(),
            &self.tmp,
            x,
            mode,
            scale,
            out,
        )
    }

    /// Writes into `wnext` the weights after one plain gradient step `W_g += e lr_g dy/dW_g`
    /// of the computed step, the gradient formed on the fly; dilation guard applied. Errors:
    /// a non-finite gradient (`NonFiniteResult`) or non-finite new weights
    /// (`NonFiniteWeight`); the current weights are untouched either way.
    #[inline(always)]
    fn trained(
        &mut self,
        x: &[T; NI],
        mode: GradientMode,
        lr: &LearningRates<T>,
        e: T,
    ) -> Result<(), SrwnnError> {
        let Self {
            weights,
            wcur,
            config,
            states,
            cur,
            tmp,
            ..
        } = self;
        let [w0, w1] = weights;
        let (current, spare) = if !*wcur { (&*w0, w1) } else { (&*w1, w0) };
        let (old, next) = (&states[usize::from(*cur)], &states[usize::from(!*cur)]);
        train_update(current, config.d_min, old, next, tmp, x, mode, lr, e, spare)
    }
}

/// `scale dy/dW` of a computed step (`old`: the state before it, `next`: the state it
/// computed) into `out`; returns its squared norm, summed as [`Weights::norm_squared`] sums
/// it (four partial sums per group; the same value), in the same pass over the wavelons.
/// `NonFiniteResult` on a non-finite gradient. With `scale = 1` the gradient is `dy/dW`
/// exactly (the wavelon factor `scale c_jk` is then `c_jk`). Not inlined, like
/// [`compute_step`], so that the arguments are known not to alias.
#[inline(never)]
fn gradient_step<T: RealField + Copy, const NI: usize, const NW: usize>(
    old: &SrwnnState<T, NI, NW>,
    next: &SrwnnState<T, NI, NW>,
    tmp: &Scratch<T, NI, NW>,
    x: &[T; NI],
    mode: GradientMode,
    scale: T,
    out: &mut Weights<T, NI, NW>,
) -> Result<T, SrwnnError> {
    for (o, v) in out.a.iter_mut().zip(x) {
        *o = scale * *v;
    }
    for (o, v) in out.w.iter_mut().zip(&tmp.big_phi) {
        *o = scale * *v;
    }
    let coef = tmp.coef.as_flattened();
    let om = out.m.as_flattened_mut();
    let od = out.d.as_flattened_mut();
    let ot = out.theta.as_flattened_mut();
    let zero = T::zero();
    let (mut am, mut ad, mut at) = ([zero; 4], [zero; 4], [zero; 4]);
    let mut one = |i: usize| -> (T, T, T) {
        let c = scale * coef[i];
        let dp = dphi_of(old, next, tmp, mode, i);
        let (gm, gd, gt) = (c * dp[0], c * dp[1], c * dp[2]);
        om[i] = gm;
        od[i] = gd;
        ot[i] = gt;
        (gm * gm, gd * gd, gt * gt)
    };
    let n = NI * NW;
    let full = n - n % 4;
    for j in 0..full / 4 {
        for l in 0..4 {
            let (m, d, t) = one(4 * j + l);
            am[l] += m;
            ad[l] += d;
            at[l] += t;
        }
    }
    let fold = |a: [T; 4]| (a[0] + a[1]) + (a[2] + a[3]);
    let (mut sm, mut sd, mut st) = (fold(am), fold(ad), fold(at));
    for i in full..n {
        let (m, d, t) = one(i);
        sm += m;
        sd += d;
        st += t;
    }
    let g2 = (((sum_sq(&out.a) + sm) + sd) + st) + sum_sq(&out.w);
    // A finite sum of squares means finite entries; otherwise look (entries may be finite
    // with squares beyond the range: then the norm is infinite, as `norm_squared` says).
    let ok = g2.is_finite()
        || om
            .iter()
            .zip(od.iter())
            .zip(ot.iter())
            .all(|((m, d), t)| finite(*m + *d + *t));
    if ok {
        Ok(g2)
    } else {
        Err(SrwnnError::NonFiniteResult)
    }
}

/// Writes into `out` the weights `weights + e lr_g dy/dW_g` of a computed step, the gradient
/// formed on the fly, dilation guard applied (see [`Srwnn::train_step`]). Not inlined, like
/// [`compute_step`], so that the arguments are known not to alias.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn train_update<T: RealField + Copy, const NI: usize, const NW: usize>(
    weights: &Weights<T, NI, NW>,
    dmin: T,
    old: &SrwnnState<T, NI, NW>,
    next: &SrwnnState<T, NI, NW>,
    tmp: &Scratch<T, NI, NW>,
    x: &[T; NI],
    mode: GradientMode,
    lr: &LearningRates<T>,
    e: T,
    out: &mut Weights<T, NI, NW>,
) -> Result<(), SrwnnError> {
    let (sa, sm, sd, st, sw) = (e * lr.a, e * lr.m, e * lr.d, e * lr.theta, e * lr.w);
    let coef = tmp.coef.as_flattened();
    let mut gok = true;
    let mut wok = true;
    {
        let (cm, cd, ct) = (
            weights.m.as_flattened(),
            weights.d.as_flattened(),
            weights.theta.as_flattened(),
        );
        let wm = out.m.as_flattened_mut();
        let wd = out.d.as_flattened_mut();
        let wt = out.theta.as_flattened_mut();
        for i in 0..NI * NW {
            let c = coef[i];
            let dp = dphi_of(old, next, tmp, mode, i);
            let (gm, gd, gt) = (c * dp[0], c * dp[1], c * dp[2]);
            gok &= finite(gm + gd + gt);
            let (m, t) = (cm[i] + sm * gm, ct[i] + st * gt);
            let d = guard_dilation(cd[i] + sd * gd, dmin);
            wm[i] = m;
            wt[i] = t;
            wd[i] = d;
            wok &= finite(m + t + d);
        }
    }
    for ((a, a0), xk) in out.a.iter_mut().zip(&weights.a).zip(x) {
        *a = *a0 + sa * *xk;
        wok &= finite(*a);
    }
    for ((wj, w0), pj) in out.w.iter_mut().zip(&weights.w).zip(&tmp.big_phi) {
        *wj = *w0 + sw * *pj;
        wok &= finite(*wj);
    }
    if !gok {
        return Err(SrwnnError::NonFiniteResult);
    }
    if wok {
        Ok(())
    } else {
        Err(match out.first_non_finite() {
            Some(index) => SrwnnError::NonFiniteWeight { index },
            None => SrwnnError::NonFiniteResult,
        })
    }
}

/// `dphi_jk/d(m_jk, d_jk, theta_jk)` of flat wavelon `i` of a computed step (`old`: the
/// state before it, `next`: the state it computed).
#[inline(always)]
fn dphi_of<T: RealField + Copy, const NI: usize, const NW: usize>(
    old: &SrwnnState<T, NI, NW>,
    next: &SrwnnState<T, NI, NW>,
    p: &Scratch<T, NI, NW>,
    mode: GradientMode,
    i: usize,
) -> [T; 3] {
    match mode {
        GradientMode::Exact => next.sens.as_flattened()[i],
        GradientMode::Truncated => {
            let df = p.df.as_flattened()[i];
            let inv_d = p.inv_d.as_flattened()[i];
            let z = p.z.as_flattened()[i];
            let mem = old.memory.as_flattened()[i];
            [-df * inv_d, -df * z * inv_d, df * mem * inv_d]
        }
    }
}

/// The core step: computes the output and the next state from `old` into `next` and `p`
/// (what the gradient needs); the caller commits them. Errors on any non-finite result.
///
/// Not inlined on purpose: as a function of its own, its `&`/`&mut` arguments are known not
/// to alias, which the vectorizer needs (inlined, `old` and `next` are two elements of one
/// array selected at run time, and f32 lost its vectorization).
///
/// The loop over the wavelons runs over flat arrays and contains no calls and no branches
/// (the wavelet's `exp` is [`exp_poly`], clipping and checks are selects), so the compiler
/// vectorizes it.
#[allow(clippy::needless_range_loop)] // index loops mirror the j, k of the equations
#[inline(never)] // a function of its own, so its reference arguments are known not to alias
fn compute_step<T: RealField + Copy, const NI: usize, const NW: usize>(
    wts: &Weights<T, NI, NW>,
    config: &SrwnnConfig<T>,
    old: &SrwnnState<T, NI, NW>,
    x: &[T; NI],
    next: &mut SrwnnState<T, NI, NW>,
    p: &mut Scratch<T, NI, NW>,
) -> Result<(), SrwnnError> {
    let mut chk = T::zero();
    for v in x.iter() {
        chk += *v;
    }
    if !chk.is_finite() {
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(SrwnnError::NonFiniteInput { index });
        }
    }
    let lim = config.sensitivity_limit;
    let one = T::one();
    let zero = T::zero();
    let xr = [*x; NW];
    let mut clips = 0u32;
    let mut ok = true;
    {
        let xs = xr.as_flattened();
        let th = wts.theta.as_flattened();
        let mm = wts.m.as_flattened();
        let dd = wts.d.as_flattened();
        let mem = old.memory.as_flattened();
        let sens = old.sens.as_flattened();
        let phi = next.memory.as_flattened_mut();
        let pn = next.sens.as_flattened_mut();
        let zs = p.z.as_flattened_mut();
        let dfs = p.df.as_flattened_mut();
        let ids = p.inv_d.as_flattened_mut();
        let half: T = nalgebra::convert(0.5);
        // The last stage of a wavelon from its `z`, `exp(-z^2/2)` and `1/d`: `phi`, `phi'`
        // and the sensitivities, and whether they need the exact clamp (see `big` below).
        let tail = |i: usize, z: T, g: T, inv_d: T, phi: &mut [T], pn: &mut [[T; 3]]| {
            let t = th[i];
            let m = mem[i];
            let s = sens[i];
            // phi(z) = -z exp(-z^2/2), phi'(z) = (z^2 - 1) exp(-z^2/2): as in `wavelet`.
            let f = -z * g;
            let df = (z * z - one) * g;
            let dfi = df * inv_d;
            let q = [
                dfi * (t * s[0] - one),
                dfi * (t * s[1] - z),
                dfi * (m + t * s[2]),
            ];
            phi[i] = f;
            pn[i] = q;
            let size = (f.abs() + q[0].abs()) + (q[1].abs() + q[2].abs());
            let within = size <= lim; // false for NaN
            (df, !within)
        };
        // `big` flags a wavelon whose `|phi| + |P_m| + |P_d| + |P_theta|` is above the
        // sensitivity limit or not finite (NaN fails the comparison). Without one, no entry
        // needs its clamp and every entry is finite: one comparison per wavelon instead of a
        // clamp and a finiteness check per entry (on an in-order core each float comparison
        // is a compare, a flag transfer and a conditional move). The exact clamp, the count
        // and the check run only if some wavelon is flagged (never with sane weights).
        let mut big = false;
        if cfg!(target_arch = "arm") {
            // In-order cores (Cortex-M): one loop, each wavelon's intermediate values stay in
            // registers instead of going through the scratch arrays. The same operations as
            // the three passes below, so the same bits.
            for i in 0..NI * NW {
                let inv_d = one / dd[i];
                let z = (xs[i] + th[i] * mem[i] - mm[i]) * inv_d;
                let g = exp_poly(-half * (z * z));
                let (df, b) = tail(i, z, g, inv_d, phi, pn);
                big |= b;
                ids[i] = inv_d;
                zs[i] = z;
                dfs[i] = df;
            }
        } else {
            // Three short passes instead of one long loop body: each pass is a few
            // independent operations per wavelon, so the out-of-order core overlaps many
            // wavelons; a single body with the division and the exp in one dependency chain
            // was latency-bound (measured about 1.6x slower on x86-64).
            for i in 0..NI * NW {
                let inv_d = one / dd[i];
                ids[i] = inv_d;
                zs[i] = (xs[i] + th[i] * mem[i] - mm[i]) * inv_d;
            }
            for i in 0..NI * NW {
                let z = zs[i];
                dfs[i] = exp_poly(-half * (z * z));
            }
            for i in 0..NI * NW {
                let (df, b) = tail(i, zs[i], dfs[i], ids[i], phi, pn);
                big |= b;
                dfs[i] = df;
            }
        }
        if big {
            for i in 0..NI * NW {
                for v in pn[i].iter_mut() {
                    // Clamp to [-lim, lim]; NaN stays NaN (caught by `ok`).
                    clips += u32::from(*v > lim) + u32::from(*v < -lim);
                    let lo = if -lim > *v { -lim } else { *v };
                    *v = if lim < lo { lim } else { lo };
                }
                let q = pn[i];
                ok &= finite(phi[i] + q[0] + q[1] + q[2]);
            }
        }
    }
    let mut y = zero;
    for k in 0..NI {
        y += wts.a[k] * x[k];
    }
    for j in 0..NW {
        let row = &next.memory[j];
        // others[k] = prod_{i != k} phi_ji, by prefix and suffix products (no division,
        // so exact zeros of phi are fine).
        let mut others = [one; NI];
        let mut acc = one;
        for k in 0..NI {
            others[k] = acc;
            acc *= row[k];
        }
        let prod = acc;
        acc = one;
        for k in (0..NI).rev() {
            others[k] *= acc;
            acc *= row[k];
        }
        for k in 0..NI {
            p.coef[j][k] = wts.w[j] * others[k];
        }
        p.big_phi[j] = prod;
        y += wts.w[j] * prod;
    }
    // |phi| <= 0.61 and |P| <= lim, so the sums overflow only through NaN or infinity.
    if !(ok && y.is_finite()) {
        return Err(SrwnnError::NonFiniteResult);
    }
    p.y = y;
    p.clips = clips;
    Ok(())
}

/// `true` if `v` is finite (`v - v` is `0` for finite `v` and NaN for NaN and infinities);
/// plain arithmetic, so it vectorizes.
#[inline(always)]
#[allow(clippy::eq_op)] // `v - v` is the point: 0 exactly for finite v, NaN otherwise
pub(crate) fn finite<T: RealField + Copy>(v: T) -> bool {
    v - v == T::zero()
}

/// The dilation guard on one value: `|d| < d_min` becomes `d_min` with the sign of `d` kept
/// (`0` and `-0` go to `+d_min`); as comparisons and selects, so it vectorizes.
#[inline(always)]
pub(crate) fn guard_dilation<T: RealField + Copy>(d: T, dmin: T) -> T {
    if d < dmin && d > -dmin {
        if d < T::zero() {
            -dmin
        } else {
            dmin
        }
    } else {
        d
    }
}

/// The scratch of a computed step (what the gradient needs besides the next state).
#[derive(Clone, Copy)]
struct Scratch<T, const NI: usize, const NW: usize> {
    /// The output `y(n)`.
    y: T,
    /// Sensitivity entries clipped in this step.
    clips: u32,
    /// `Phi_j(n)`.
    big_phi: [T; NW],
    /// `w_j prod_{i != k} phi_ji(n)`.
    coef: [[T; NI]; NW],
    /// `z_jk(n)`, `phi'(z_jk)` and `1/d_jk` (for the truncated gradient).
    z: [[T; NI]; NW],
    df: [[T; NI]; NW],
    inv_d: [[T; NI]; NW],
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Scratch<T, NI, NW> {
    fn zeros() -> Self {
        let z = T::zero();
        Self {
            y: z,
            clips: 0,
            big_phi: [z; NW],
            coef: [[z; NI]; NW],
            z: [[z; NI]; NW],
            df: [[z; NI]; NW],
            inv_d: [[z; NI]; NW],
        }
    }
}

#[cfg(test)]
mod tests;
