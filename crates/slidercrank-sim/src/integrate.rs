//! Explicit Runge–Kutta integrators for small, fixed-size ODE systems.
//!
//! * [`DormandPrince`]: the adaptive Dormand–Prince 5(4) pair (the method of MATLAB's
//!   `ode45`), with FSAL, a PI step-size controller after Gustafsson / Hairer, a mixed
//!   relative/absolute RMS error norm, Hairer's automatic initial step, and guards that turn a
//!   step-size collapse, a non-finite right-hand side or an exhausted step budget into an
//!   [`IntegrateError`] instead of an endless loop. [`DormandPrince::integrate`] lands exactly
//!   on the end time and keeps its step-size proposal for the next call, which is what a
//!   zero-order-hold plant needs (one call per controller sample).
//! * [`rk4_step`] and [`Rk4`]: the classic fixed-step fourth-order Runge–Kutta method.
//!
//! States are plain arrays `[T; N]` with a compile-time size; every stage buffer lives on the
//! stack, so no step allocates. Everything is generic over `T: nalgebra::RealField + Copy`
//! (`f32` and `f64`). The equations as implemented are in `docs/integrators.md`.
//!
//! ```
//! use slidercrank_sim::integrate::{DormandPrince, DormandPrinceConfig};
//!
//! // Harmonic oscillator y'' = -y, y(0) = 1, y'(0) = 0: y(t) = cos t.
//! let mut sys = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
//!     dy[0] = y[1];
//!     dy[1] = -y[0];
//! };
//! let mut dp = DormandPrince::new(DormandPrinceConfig::with_tolerances(1e-10, 1e-12)).unwrap();
//! let mut y = [1.0, 0.0];
//! dp.integrate(&mut sys, 0.0, 2.0, &mut y).unwrap();
//! assert!((y[0] - 2.0f64.cos()).abs() < 1e-8);
//! assert!(dp.stats().accepted > 0);
//! ```

use core::fmt;

use nalgebra::RealField;

/// A first-order ODE system `y' = f(t, y)` with a state of `N` components.
///
/// Implemented for every closure `FnMut(T, &[T; N], &mut [T; N])`. The method takes `&mut self`
/// so that a system may cache intermediate results (the plant does).
pub trait OdeSystem<T, const N: usize> {
    /// Writes `f(t, y)` into `dy` (every component must be written).
    fn rhs(&mut self, t: T, y: &[T; N], dy: &mut [T; N]);

    /// Whether component `i` enters the error norm (all do by default). A system may leave
    /// out components that are functions of the others and are reset to those functions after
    /// every call (the plant's sine, cosine and secant of its angle): their local errors do not
    /// propagate, and what they do to the others within a step shows in the others' estimates.
    /// At least one component must be in the norm.
    #[inline(always)]
    fn in_error_norm(&self, i: usize) -> bool {
        let _ = i;
        true
    }
}

impl<T, F, const N: usize> OdeSystem<T, N> for F
where
    F: FnMut(T, &[T; N], &mut [T; N]),
{
    #[inline]
    fn rhs(&mut self, t: T, y: &[T; N], dy: &mut [T; N]) {
        self(t, y, dy)
    }
}

/// Why an integration stopped early (times and step sizes converted to `f64`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntegrateError {
    /// A configuration value is out of range; the name of the field.
    InvalidConfig(&'static str),
    /// The interval is not finite or runs backwards (`t1 < t0`).
    InvalidInterval {
        /// Start of the interval.
        t0: f64,
        /// End of the interval.
        t1: f64,
    },
    /// The state handed in is not finite.
    NonFiniteState {
        /// Time at which the state was non-finite.
        t: f64,
    },
    /// The right-hand side returned a non-finite value and shrinking the step did not help.
    NonFiniteDerivative {
        /// Time of the last accepted point.
        t: f64,
    },
    /// The step size fell below the minimum (the problem is stiff or singular here).
    StepSizeTooSmall {
        /// Time of the last accepted point.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The step budget of one call was used up before the end time was reached.
    TooManySteps {
        /// Time of the last accepted point.
        t: f64,
        /// The budget (attempted steps per call).
        max_steps: usize,
    },
}

impl fmt::Display for IntegrateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidConfig(name) => write!(f, "invalid integrator setting `{name}`"),
            Self::InvalidInterval { t0, t1 } => {
                write!(
                    f,
                    "invalid integration interval [{t0}, {t1}] (must be finite, t1 >= t0)"
                )
            }
            Self::NonFiniteState { t } => write!(f, "non-finite state at t = {t}"),
            Self::NonFiniteDerivative { t } => {
                write!(f, "the right-hand side is not finite near t = {t}")
            }
            Self::StepSizeTooSmall { t, h } => {
                write!(
                    f,
                    "step size {h:e} too small at t = {t} (stiff or singular problem)"
                )
            }
            Self::TooManySteps { t, max_steps } => {
                write!(
                    f,
                    "more than {max_steps} steps needed in one call (stopped at t = {t})"
                )
            }
        }
    }
}

impl std::error::Error for IntegrateError {}

/// Counters of an integrator (cumulative until [`DormandPrince::reset_stats`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps (error too large or non-finite stages).
    pub rejected: u64,
    /// Evaluations of the right-hand side.
    pub rhs_evals: u64,
}

#[inline(always)]
fn c<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

#[inline]
fn to_f64<T: RealField + Copy>(x: T) -> f64 {
    nalgebra::try_convert::<T, f64>(x).unwrap_or(f64::NAN)
}

#[inline]
fn all_finite<T: RealField + Copy, const N: usize>(y: &[T; N]) -> bool {
    y.iter().all(|v| v.is_finite())
}

// Dormand–Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Nørsett & Wanner, Table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// Seventh row = fifth-order weights b (FSAL: k7 = f(t + h, y_new)).
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error weights e = b - b_hat (fifth minus embedded fourth order).
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// Settings of [`DormandPrince`]. All fields are public; [`DormandPrinceConfig::validate`]
/// checks them (and [`DormandPrince::new`] calls it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DormandPrinceConfig<T> {
    /// Relative tolerance (> 0).
    pub rtol: T,
    /// Absolute tolerance (>= 0; `rtol` and `atol` are not both allowed to make every scale 0).
    pub atol: T,
    /// Largest step size (> 0, may be infinite).
    pub h_max: T,
    /// Smallest step size before [`IntegrateError::StepSizeTooSmall`] (>= 0). A floor of
    /// `16 eps max(|t|, |t1|)` applies in any case.
    pub h_min: T,
    /// Initial step size; 0 selects Hairer's automatic initial step on the first call.
    pub h_initial: T,
    /// Attempted steps allowed in one call to `integrate` (> 0).
    pub max_steps: usize,
    /// Safety factor of the step-size controller (in (0, 1)), 0.9 by default.
    pub safety: T,
    /// Smallest step-size ratio new/old (in (0, 1)), 0.2 by default.
    pub fac_min: T,
    /// Largest step-size ratio new/old (> 1), 10 by default.
    pub fac_max: T,
    /// PI controller gain `beta` on the previous error (in [0, 0.1]), 0.04 by default;
    /// the exponent on the current error is `alpha = 0.2 - 0.75 beta`. `beta = 0` is the
    /// classic (integral only) controller.
    pub beta: T,
}

impl<T: RealField + Copy> DormandPrinceConfig<T> {
    /// Defaults with the given tolerances: no step limit, automatic initial step,
    /// 100,000 steps per call, safety 0.9, ratios in [0.2, 10], beta 0.04.
    pub fn with_tolerances(rtol: T, atol: T) -> Self {
        Self {
            rtol,
            atol,
            h_max: c(f64::INFINITY),
            h_min: T::zero(),
            h_initial: T::zero(),
            max_steps: 100_000,
            safety: c(0.9),
            fac_min: c(0.2),
            fac_max: c(10.0),
            beta: c(0.04),
        }
    }

    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), IntegrateError> {
        let bad = |name| Err(IntegrateError::InvalidConfig(name));
        if !(self.rtol.is_finite() && self.rtol > T::zero()) {
            return bad("rtol");
        }
        if !(self.atol.is_finite() && self.atol >= T::zero()) {
            return bad("atol");
        }
        // NaN fails every comparison below (infinity is allowed here).
        if self.h_max.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
            return bad("h_max");
        }
        if !(self.h_min.is_finite() && self.h_min >= T::zero() && self.h_min < self.h_max) {
            return bad("h_min");
        }
        if !(self.h_initial.is_finite() && self.h_initial >= T::zero()) {
            return bad("h_initial");
        }
        if self.max_steps == 0 {
            return bad("max_steps");
        }
        if !(self.safety > T::zero() && self.safety < T::one()) {
            return bad("safety");
        }
        if !(self.fac_min > T::zero() && self.fac_min < T::one()) {
            return bad("fac_min");
        }
        if !(self.fac_max > T::one() && self.fac_max.is_finite()) {
            return bad("fac_max");
        }
        if !(self.beta >= T::zero() && self.beta <= c(0.1)) {
            return bad("beta");
        }
        Ok(())
    }
}

impl<T: RealField + Copy> Default for DormandPrinceConfig<T> {
    /// `rtol = 1e-6`, `atol = 1e-9` (see [`DormandPrinceConfig::with_tolerances`]).
    fn default() -> Self {
        Self::with_tolerances(c(1e-6), c(1e-9))
    }
}

/// Adaptive Dormand–Prince 5(4) integrator (local extrapolation: the fifth-order solution is
/// propagated, the embedded fourth-order one only estimates the error).
///
/// The struct holds the settings, the step-size proposal and the PI controller's memory, which
/// carry over from one [`integrate`](Self::integrate) call to the next, and the statistics.
/// The stage buffers are local arrays, so a step never allocates.
///
/// ```
/// use slidercrank_sim::integrate::{DormandPrince, DormandPrinceConfig};
///
/// // y' = y cos t, y(0) = 1: y(t) = exp(sin t). One call per 0.1 s "sample".
/// let mut sys = |t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0] * t.cos();
/// let mut dp = DormandPrince::new(DormandPrinceConfig::with_tolerances(1e-9, 1e-12)).unwrap();
/// let mut y = [1.0];
/// for k in 0..50 {
///     let t0 = 0.1 * k as f64;
///     dp.integrate(&mut sys, t0, t0 + 0.1, &mut y).unwrap();
/// }
/// assert!((y[0] - 5.0f64.sin().exp()).abs() < 1e-8);
/// ```
#[derive(Debug, Clone)]
pub struct DormandPrince<T> {
    config: DormandPrinceConfig<T>,
    /// Step-size proposal for the next step (0 = not known yet).
    h: T,
    /// The previous accepted error norm, at least 1e-4 (PI controller memory).
    err_old: T,
    /// Errors at or below this give a step ratio of at most 1 whatever the memory: a step
    /// shortened to land on a sample time then keeps the longer proposal without the powers
    /// being evaluated (the common case of a plant sampled faster than its dynamics).
    err_ok: T,
    /// Errors at or below this give the largest step ratio whatever the memory, so the
    /// powers need not be evaluated (common when a short sample period limits the step).
    err_tiny: T,
    stats: Stats,
}

impl<T: RealField + Copy> DormandPrince<T> {
    /// A new integrator; fails if the configuration does not validate.
    pub fn new(config: DormandPrinceConfig<T>) -> Result<Self, IntegrateError> {
        config.validate()?;
        let err_floor_lnpow = config.beta * c::<T>(1e-4).ln();
        let expo1 = c::<T>(0.2) - config.beta * c(0.75);
        // err^expo1 / err_old^beta / safety <= 1 / fac_max (resp. <= 1) for every memory once
        // err <= err_tiny (resp. err_ok): the memory is at least the floor's.
        let err_tiny = ((err_floor_lnpow + (config.safety / config.fac_max).ln()) / expo1).exp();
        let err_ok = ((err_floor_lnpow + config.safety.ln()) / expo1).exp();
        Ok(Self {
            config,
            h: config.h_initial,
            err_old: c(1e-4),
            err_ok,
            err_tiny,
            stats: Stats::default(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &DormandPrinceConfig<T> {
        &self.config
    }

    /// Statistics since construction or the last [`reset_stats`](Self::reset_stats).
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Sets the statistics to zero.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// The step size the next step will try (0 before the first call, unless `h_initial` was set).
    pub fn step_size(&self) -> T {
        self.h
    }

    /// Forgets the step-size proposal and the controller memory (keeps the statistics), e.g.
    /// after a jump of the state.
    pub fn reset(&mut self) {
        self.h = self.config.h_initial;
        self.err_old = c(1e-4);
    }

    /// Integrates `y` from `t0` to exactly `t1` (`t1 >= t0`).
    ///
    /// Evaluates `f(t0, y)` first (the system may have changed since the last call, e.g. a new
    /// held input), then uses FSAL within the call. On error `y` holds the state at the last
    /// accepted time, which the error reports.
    pub fn integrate<S: OdeSystem<T, N>, const N: usize>(
        &mut self,
        sys: &mut S,
        t0: T,
        t1: T,
        y: &mut [T; N],
    ) -> Result<(), IntegrateError> {
        if !all_finite(y) {
            return Err(IntegrateError::NonFiniteState { t: to_f64(t0) });
        }
        let mut dy = [T::zero(); N];
        sys.rhs(t0, y, &mut dy);
        self.stats.rhs_evals += 1;
        self.integrate_with_derivative(sys, t0, t1, y, &mut dy)
    }

    /// Like [`integrate`](Self::integrate), but the caller supplies `dy = f(t0, y)` on entry and
    /// gets `f(t1, y(t1))` back in `dy` (FSAL across calls, for a caller who knows how the
    /// system changed between calls). On error `dy` matches the returned `y`.
    pub fn integrate_with_derivative<S: OdeSystem<T, N>, const N: usize>(
        &mut self,
        sys: &mut S,
        t0: T,
        t1: T,
        y: &mut [T; N],
        dy: &mut [T; N],
    ) -> Result<(), IntegrateError> {
        if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
            return Err(IntegrateError::InvalidInterval {
                t0: to_f64(t0),
                t1: to_f64(t1),
            });
        }
        if !all_finite(y) {
            return Err(IntegrateError::NonFiniteState { t: to_f64(t0) });
        }
        if !all_finite(dy) {
            return Err(IntegrateError::NonFiniteDerivative { t: to_f64(t0) });
        }
        if t1 == t0 {
            return Ok(());
        }
        let cfg = self.config;
        let one = T::one();
        let expo1 = c::<T>(0.2) - cfg.beta * c(0.75);
        let inv_fac_min = one / cfg.fac_min;
        let inv_fac_max = one / cfg.fac_max;
        let floor_scale = c::<T>(16.0) * T::default_epsilon() * t0.abs().max(t1.abs());

        let mut h = if self.h > T::zero() {
            self.h
        } else {
            self.initial_step(sys, t0, t1 - t0, y, dy)
        };
        h = h.min(cfg.h_max);

        let mut t = t0;
        let mut steps = 0usize;
        let mut last_rejected = false;
        let mut k2 = [T::zero(); N];
        let mut k3 = [T::zero(); N];
        let mut k4 = [T::zero(); N];
        let mut k5 = [T::zero(); N];
        let mut k6 = [T::zero(); N];
        let mut k7 = [T::zero(); N];
        let mut yt = [T::zero(); N];
        let mut yn = [T::zero(); N];
        loop {
            if steps >= cfg.max_steps {
                self.h = h;
                return Err(IntegrateError::TooManySteps {
                    t: to_f64(t),
                    max_steps: cfg.max_steps,
                });
            }
            let h_min = cfg.h_min.max(floor_scale);
            let remaining = t1 - t;
            let last = h * c(1.01) >= remaining;
            let hs = if last { remaining } else { h };
            if !last && hs < h_min {
                self.h = h;
                return Err(IntegrateError::StepSizeTooSmall {
                    t: to_f64(t),
                    h: to_f64(hs),
                });
            }
            steps += 1;

            // Stage sums with the step folded into the coefficients, newest stage last: the
            // stage that was just evaluated enters through one multiply-add, which keeps the
            // dependency chain from one stage to the next short.
            let k1 = &*dy;
            let hb = |a: f64| hs * c::<T>(a);
            let b21 = hb(A21);
            for i in 0..N {
                yt[i] = y[i] + b21 * k1[i];
            }
            sys.rhs(t + c::<T>(C2) * hs, &yt, &mut k2);
            let (b31, b32) = (hb(A31), hb(A32));
            for i in 0..N {
                yt[i] = y[i] + b31 * k1[i] + b32 * k2[i];
            }
            sys.rhs(t + c::<T>(C3) * hs, &yt, &mut k3);
            let (b41, b42, b43) = (hb(A41), hb(A42), hb(A43));
            for i in 0..N {
                yt[i] = y[i] + b41 * k1[i] + b42 * k2[i] + b43 * k3[i];
            }
            sys.rhs(t + c::<T>(C4) * hs, &yt, &mut k4);
            let (b51, b52, b53, b54) = (hb(A51), hb(A52), hb(A53), hb(A54));
            for i in 0..N {
                yt[i] = y[i] + b51 * k1[i] + b52 * k2[i] + b53 * k3[i] + b54 * k4[i];
            }
            sys.rhs(t + c::<T>(C5) * hs, &yt, &mut k5);
            let (b61, b62, b63, b64, b65) = (hb(A61), hb(A62), hb(A63), hb(A64), hb(A65));
            for i in 0..N {
                yt[i] = y[i] + b61 * k1[i] + b62 * k2[i] + b63 * k3[i] + b64 * k4[i] + b65 * k5[i];
            }
            let t_new = if last { t1 } else { t + hs };
            sys.rhs(t_new, &yt, &mut k6);
            let (b71, b73, b74, b75, b76) = (hb(A71), hb(A73), hb(A74), hb(A75), hb(A76));
            for i in 0..N {
                yn[i] = y[i] + b71 * k1[i] + b73 * k3[i] + b74 * k4[i] + b75 * k5[i] + b76 * k6[i];
            }
            sys.rhs(t_new, &yn, &mut k7);
            self.stats.rhs_evals += 6;

            // Mixed RMS error norm with scale atol + rtol max(|y_old|, |y_new|), over the
            // components the system puts in the norm.
            let mut sum = T::zero();
            let mut count = 0usize;
            for i in 0..N {
                if !sys.in_error_norm(i) {
                    continue;
                }
                count += 1;
                let e = hs
                    * (c::<T>(E1) * k1[i]
                        + c::<T>(E3) * k3[i]
                        + c::<T>(E4) * k4[i]
                        + c::<T>(E5) * k5[i]
                        + c::<T>(E6) * k6[i]
                        + c::<T>(E7) * k7[i]);
                let sk = cfg.atol + cfg.rtol * y[i].abs().max(yn[i].abs());
                let r = e / sk;
                sum += r * r;
            }
            let err = (sum / c::<T>(count.max(1) as f64)).sqrt();
            // Non-finite stages (or a zero scale) make err NaN or infinite: reject.
            let finite = err.is_finite() && all_finite(&k7);

            if finite && err <= one {
                let err_mem = err.max(c(1e-4));
                // The sample-limited case: the step was shortened to land on t1, the proposal
                // is at least fac_max times longer, and the error allows a ratio of at least 1,
                // so the rule below would keep the proposal; no powers needed.
                if last && hs * cfg.fac_max <= h && err <= self.err_ok {
                    *y = yn;
                    *dy = k7;
                    self.stats.accepted += 1;
                    self.err_old = err_mem;
                    self.h = h;
                    return Ok(());
                }
                let fac = if err <= self.err_tiny {
                    inv_fac_max
                } else {
                    // err^alpha / err_old^beta.
                    ((expo1 * err.ln() - cfg.beta * self.err_old.ln()).exp() / cfg.safety)
                        .min(inv_fac_min)
                        .max(inv_fac_max)
                };
                let mut h_new = hs / fac;
                if last_rejected {
                    h_new = h_new.min(hs);
                }
                h_new = h_new.min(cfg.h_max);
                self.err_old = err_mem;
                *y = yn;
                *dy = k7;
                t = t_new;
                self.stats.accepted += 1;
                last_rejected = false;
                if last {
                    // A step shortened to land on t1 says little against the longer proposal:
                    // keep the longer one unless the error asks for a smaller step.
                    self.h = if hs < h && h_new >= hs {
                        h_new.max(h)
                    } else {
                        h_new
                    };
                    return Ok(());
                }
                h = h_new;
            } else {
                self.stats.rejected += 1;
                last_rejected = true;
                h = if finite {
                    let fac11 = err.powf(expo1);
                    hs / (fac11 / cfg.safety).min(inv_fac_min)
                } else {
                    hs * cfg.fac_min
                };
                if !finite && h < h_min {
                    self.h = h;
                    return Err(IntegrateError::NonFiniteDerivative { t: to_f64(t) });
                }
            }
        }
    }

    /// Hairer's automatic initial step (one extra right-hand-side evaluation).
    fn initial_step<S: OdeSystem<T, N>, const N: usize>(
        &mut self,
        sys: &mut S,
        t0: T,
        span: T,
        y0: &[T; N],
        f0: &[T; N],
    ) -> T {
        let cfg = &self.config;
        let n: T = c(N as f64);
        let mut d0 = T::zero();
        let mut d1 = T::zero();
        for i in 0..N {
            let sk = cfg.atol + cfg.rtol * y0[i].abs();
            d0 += (y0[i] / sk) * (y0[i] / sk);
            d1 += (f0[i] / sk) * (f0[i] / sk);
        }
        let d0 = (d0 / n).sqrt();
        let d1 = (d1 / n).sqrt();
        let tiny: T = c(1e-10);
        let mut h0 = if d0 < tiny || d1 < tiny || !(d0.is_finite() && d1.is_finite()) {
            c(1e-6)
        } else {
            c::<T>(0.01) * d0 / d1
        };
        h0 = h0.min(cfg.h_max).min(span);
        let mut y1 = [T::zero(); N];
        for i in 0..N {
            y1[i] = y0[i] + h0 * f0[i];
        }
        let mut f1 = [T::zero(); N];
        sys.rhs(t0 + h0, &y1, &mut f1);
        self.stats.rhs_evals += 1;
        let mut d2 = T::zero();
        for i in 0..N {
            let sk = cfg.atol + cfg.rtol * y0[i].abs();
            let r = (f1[i] - f0[i]) / sk;
            d2 += r * r;
        }
        let d2 = (d2 / n).sqrt() / h0;
        let der12 = d2.max(d1);
        let h1 = if !der12.is_finite() {
            h0
        } else if der12 <= c(1e-15) {
            (h0 * c(1e-3)).max(c(1e-6))
        } else {
            (c::<T>(0.01) / der12).powf(c(0.2))
        };
        (h0 * c(100.0)).min(h1).min(cfg.h_max)
    }
}

/// One classic fourth-order Runge–Kutta step of size `h` from `(t, y)`, in place.
/// Four right-hand-side evaluations, no allocation.
#[inline]
pub fn rk4_step<T, S, const N: usize>(sys: &mut S, t: T, y: &mut [T; N], h: T)
where
    T: RealField + Copy,
    S: OdeSystem<T, N>,
{
    let half: T = c(0.5);
    let sixth: T = c(1.0 / 6.0);
    let two: T = c(2.0);
    let mut k1 = [T::zero(); N];
    let mut k2 = [T::zero(); N];
    let mut k3 = [T::zero(); N];
    let mut k4 = [T::zero(); N];
    let mut yt = [T::zero(); N];
    sys.rhs(t, y, &mut k1);
    for i in 0..N {
        yt[i] = y[i] + half * h * k1[i];
    }
    sys.rhs(t + half * h, &yt, &mut k2);
    for i in 0..N {
        yt[i] = y[i] + half * h * k2[i];
    }
    sys.rhs(t + half * h, &yt, &mut k3);
    for i in 0..N {
        yt[i] = y[i] + h * k3[i];
    }
    sys.rhs(t + h, &yt, &mut k4);
    for i in 0..N {
        y[i] += sixth * h * (k1[i] + two * (k2[i] + k3[i]) + k4[i]);
    }
}

/// Fixed-step RK4 driver: each call splits the interval into the fewest equal steps no longer
/// than `h_max` and lands exactly on the end time.
///
/// ```
/// use slidercrank_sim::integrate::Rk4;
///
/// let mut sys = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -y[0];
/// let mut rk4 = Rk4::new(0.01).unwrap();
/// let mut y = [1.0];
/// rk4.integrate(&mut sys, 0.0, 1.0, &mut y).unwrap();
/// assert!((y[0] - (-1.0f64).exp()).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4<T> {
    h_max: T,
    rhs_evals: u64,
    steps: u64,
}

impl<T: RealField + Copy> Rk4<T> {
    /// A driver with the largest step `h_max` (finite, > 0).
    pub fn new(h_max: T) -> Result<Self, IntegrateError> {
        if !(h_max.is_finite() && h_max > T::zero()) {
            return Err(IntegrateError::InvalidConfig("h_max"));
        }
        Ok(Self {
            h_max,
            rhs_evals: 0,
            steps: 0,
        })
    }

    /// The largest step.
    pub fn h_max(&self) -> T {
        self.h_max
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Right-hand-side evaluations so far (four per step).
    pub fn rhs_evals(&self) -> u64 {
        self.rhs_evals
    }

    /// Integrates from `t0` to `t1` (`t1 >= t0`) in `ceil((t1 - t0) / h_max)` equal steps.
    /// Fails if the interval is invalid, needs more than `u32::MAX` steps, or the state is or
    /// becomes non-finite.
    pub fn integrate<S: OdeSystem<T, N>, const N: usize>(
        &mut self,
        sys: &mut S,
        t0: T,
        t1: T,
        y: &mut [T; N],
    ) -> Result<(), IntegrateError> {
        if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
            return Err(IntegrateError::InvalidInterval {
                t0: to_f64(t0),
                t1: to_f64(t1),
            });
        }
        if !all_finite(y) {
            return Err(IntegrateError::NonFiniteState { t: to_f64(t0) });
        }
        if t1 == t0 {
            return Ok(());
        }
        let span = t1 - t0;
        // Step count, guarded against rounding just above an integer ratio.
        let ratio = span / self.h_max;
        let mut n = (ratio - ratio * T::default_epsilon() * c(4.0)).ceil();
        if n < T::one() {
            n = T::one();
        }
        // At most u32::MAX steps per call (a guard against an absurd h_max / span ratio).
        let n_f64 = to_f64(n);
        if n_f64.is_nan() || n_f64 > f64::from(u32::MAX) {
            return Err(IntegrateError::TooManySteps {
                t: to_f64(t0),
                max_steps: u32::MAX as usize,
            });
        }
        let n_steps = n_f64 as u64;
        let h = span / n;
        for k in 0..n_steps {
            let t = t0 + h * c::<T>(k as f64);
            rk4_step(sys, t, y, h);
            self.steps += 1;
            self.rhs_evals += 4;
            if !all_finite(y) {
                return Err(IntegrateError::NonFiniteDerivative { t: to_f64(t) });
            }
        }
        Ok(())
    }
}
