//! The sliding-mode velocity observer of eq. (7), estimating q and qd from the measured q.
//!
//! Continuous form, per coordinate i (all gains are diagonal, `[T; 4]`):
//!
//! ```text
//! e      = xhat1 - q                                   (eq. 8)
//! xhat1' = xhat2 - lp e                                (eq. 7 with lp = 0)
//! xhat2' = -k0 sw(e) + f(q, xhat2, tau) - k1 e         (eq. 7)
//! ```
//!
//! `sw` is the sign function (paper) or a boundary-layer saturation `sat(e / phi)`; `f` is the
//! nominal constrained (closed-chain, KKT) forward dynamics at the measured position and the
//! estimated velocity ([`ModelTerm::Constrained`], default) or the paper-literal open-chain
//! `D^-1 (tau - C qd - g)` ([`ModelTerm::Unconstrained`]). With the true acceleration
//! `x2' = f(q, x2, tau) + delta` the error obeys
//!
//! ```text
//! e'' + lp e' + k1 e + k0 sw(e) = f(q, xhat2) - f(q, x2) - delta
//! ```
//!
//! so with `lp = 0` (paper-literal) the linear part is undamped; the tuned preset uses
//! `lp = 2 zeta wn`, `k1 = wn^2`. An optional integral injection `ki` (not in eq. 7; preset
//! [`ObserverConfig::tuned_integral`]) adds a disturbance estimate `dhat' = -ki e` to the
//! acceleration and removes the velocity bias `(lp / k1) delta` of a mismatched model.
//!
//! # Discretization (at the controller rate)
//!
//! Call `k` receives `q_k` and the force held over `[t_{k-1}, t_k]`; the state at `t_{k-1}`
//! and the error `e_{k-1}` of the previous call are propagated to `t_k`:
//!
//! ```text
//! inj     = k1 e_{k-1} + k0 sw(e_{k-1})
//! fa      = f(q_{k-1}, xhat2_{k-1}, F_{k-1})
//! xhat2p  = xhat2_{k-1} + dt (fa - inj)                  (predictor)
//! fb      = f(q_k, xhat2p, F_{k-1})                      (at the new measurement)
//! xhat2_k = xhat2_{k-1} + dt ((fa + fb) / 2 - inj)
//! xhat1_k = xhat1_{k-1} + dt (xhat2_{k-1} + xhat2_k) / 2 - dt lp e_{k-1}
//! e_k     = xhat1_k - q_k
//! ```
//!
//! (a Heun-type step on the model term and the trapezoid on the position, so that the
//! estimate is the velocity at `t_k` rather than the interval mean, which would lag by
//! `dt/2 a`; the injection stays explicit, which keeps the error map linear; details and
//! measurements in `docs/controllers.md`).
//! The linear error dynamics per coordinate are `[e; ev]_k = M [e; ev]_{k-1}` with
//! `M = [[1 - dt lp - dt^2 k1 / 2, dt], [-dt k1, 1]]`, trace `2 - dt lp - dt^2 k1/2`,
//! determinant `1 - dt lp + dt^2 k1/2`. By the Jury test both eigenvalues are inside the
//! unit circle if and only if
//!
//! ```text
//! 0 < dt k1 < 2 lp   and   dt lp < 2
//! ```
//!
//! With the boundary layer the switching term adds `k0 / phi` to `k1` inside the layer, and
//! the same condition with `k1 + k0/phi` keeps the discrete loop from chattering. The
//! paper-literal `lp = 0` gives a determinant `1 + dt^2 k1 / 2 > 1`: marginally unstable in
//! discrete time, as the continuous error dynamics are undamped.
//!
//! The first [`Observer::update`] after [`Observer::reset`] does not propagate: the reset
//! state is taken as the estimate at the instant of that first measurement.
//!
//! # Fault policy
//!
//! A NaN/infinite measurement or force, or `dt <= 0`, leaves the state untouched and returns the
//! last finite estimate with [`Fault::NonFiniteInput`]; a non-finite result of the
//! propagation (or a singular model evaluation) does the same with [`Fault::NonFiniteOutput`].
//!
//! ```
//! use nalgebra::Vector4;
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_control::observer::{Observer, ObserverConfig};
//! let mech = SliderCrank::<f64>::paper();
//! let (q0, qd0) = mech.state_from_reduced(1.2, -3.0);
//! let mut obs = Observer::new(ObserverConfig::tuned()).unwrap();
//! obs.reset(&q0, &Vector4::zeros()).unwrap(); // wrong initial velocity
//! let out = obs.update(&q0, 0.0, 1e-3);
//! assert_eq!(out.q_hat, q0);
//! assert!(out.qd_hat.iter().all(|v| v.is_finite()));
//! # let _ = qd0;
//! ```

use nalgebra::Vector4;

use crate::control::{check_non_negative, check_positive, ConfigError, Fault};
use crate::model::SliderCrank;
use crate::{c, Real};

/// The switching function (in [`crate::switching`]; re-exported here, where it was first).
pub use crate::switching::Switching;

/// `a > b`, false if either is NaN (reads better than a negated comparison).
#[inline(always)]
pub(crate) fn gt<T: Real>(a: T, b: T) -> bool {
    a > b
}

/// The model term `f` of eq. (7).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ModelTerm {
    /// Nominal constrained (closed-chain) forward dynamics, the KKT solution, computed by the
    /// null-space method of [`constrained_acceleration`] (default).
    #[default]
    Constrained,
    /// The paper-literal open-chain `D^-1 (tau - C qd - g)` of eq. (5).
    Unconstrained,
    /// No model (`f = 0`): a pure sliding-mode / high-gain differentiator.
    None,
}

/// Optional projection of the velocity estimate onto the constraint tangent space.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VelocityProjection {
    /// Output `xhat2` as it is (default).
    #[default]
    None,
    /// Output `n omega_hat`, with `n` spanning the null space of the constraint Jacobian at
    /// the measured position (`n = Jc = dq/dtheta1` on the chain) and `omega_hat` the
    /// least-squares crank speed `n . xhat2 / n . n`. Only the output is projected; the
    /// observer state is not.
    Tangent,
}

/// Plausibility gates on each measurement (the observer's fault detection).
///
/// A measurement is rejected when it is not finite, when the slider is outside its stroke
/// `[0, 2 l1]` (by more than `closure`), when the slider and the crank disagree with the
/// mechanism's closure `a = a(theta1)` by more than `closure`, or when `theta1` or `a` is
/// further from the observer's one-sample prediction than `innovation_theta` or
/// `innovation_a` (the prediction: `xhat1 + dt xhat2`). A rejected measurement is replaced by
/// the prediction (the observer runs
/// on its model alone and flags the sample); once rejections have lasted `reacquire_after`,
/// the next measurement that passes the stroke and closure checks is accepted whatever its
/// innovation, provided it agrees with the measurement before it (so that an alternating
/// glitch is not taken for the machine), and the observer restarts from it (keeping its
/// velocity estimate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gate<T> {
    /// Whether the gates are applied (off: every finite measurement is used, a non-finite one
    /// holds the last estimate).
    pub enabled: bool,
    /// Largest accepted closure error `|a - a(theta1)|` (and excursion past the stroke), m;
    /// it must cover the model's geometric mismatch.
    pub closure: T,
    /// Largest accepted `|theta1 - theta1_predicted|`, rad.
    pub innovation_theta: T,
    /// Largest accepted `|a - a_predicted|`, m.
    pub innovation_a: T,
    /// How long rejections last before a measurement that passes the stroke and closure checks
    /// is accepted whatever its innovation (re-acquisition), s.
    pub reacquire_after: T,
    /// How long after a (re)start the innovation gates wait before they apply, s: until the
    /// observer has converged its prediction is no measure of a measurement.
    pub arm_after: T,
}

impl<T: Real> Gate<T> {
    /// No gates (the paper's observer).
    pub fn off() -> Self {
        Gate {
            enabled: false,
            closure: T::zero(),
            innovation_theta: T::zero(),
            innovation_a: T::zero(),
            reacquire_after: T::zero(),
            arm_after: T::zero(),
        }
    }

    /// The project's gates for the paper's mechanism at 1 kHz: closure 60 mm (a tenth of the
    /// stroke: a 5% longer rod moves `a(theta1)` by up to 30 mm), innovations 0.05 rad and
    /// 5 mm (the one-sample prediction is good to micrometres in normal operation, the
    /// encoder and noise settings of the scenarios stay below 2 mrad and 0.1 mm),
    /// re-acquisition after 50 ms, innovation gates armed 0.2 s after a start (ten time
    /// constants `1 / wn` of the tuned observer: from a zero velocity estimate at the
    /// reference's 0.75 m/s the position estimate lags the measurement by `v / lp = 7.5 mm`
    /// at first).
    pub fn tuned() -> Self {
        Gate {
            enabled: true,
            closure: c(0.06),
            innovation_theta: c(0.05),
            innovation_a: c(5e-3),
            reacquire_after: c(0.05),
            arm_after: c(0.2),
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        if self.enabled {
            check_positive(self.closure, "gate.closure")?;
            check_positive(self.innovation_theta, "gate.innovation_theta")?;
            check_positive(self.innovation_a, "gate.innovation_a")?;
            check_non_negative(self.reacquire_after, "gate.reacquire_after")?;
            check_non_negative(self.arm_after, "gate.arm_after")?;
        }
        Ok(())
    }
}

/// Observer configuration (kept apart from the state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverConfig<T> {
    /// The nominal model used for `f`.
    pub model: SliderCrank<T>,
    /// Switching gain of eq. (7), per coordinate (rad/s^2 for the angles, m/s^2 for a); `>= 0`.
    pub k0: [T; 4],
    /// Position-error gain on the velocity equation (eq. 7's `-k1 e`), 1/s^2; `>= 0`.
    pub k1: [T; 4],
    /// Position-error gain on the position equation, `xhat1' = xhat2 - lp e`, 1/s; `>= 0`
    /// (0 is paper-literal).
    pub lp: [T; 4],
    /// Switching function of the `k0` term.
    pub switching: Switching<T>,
    /// Model term `f`.
    pub model_term: ModelTerm,
    /// Velocity output projection.
    pub projection: VelocityProjection,
    /// Integral (disturbance) injection gain, 1/s^3; `>= 0`, 0 in the paper and tuned presets.
    /// Not in eq. (7): an extra state `dhat' = -ki e` is added to the acceleration
    /// (`xhat2' = ... + dhat`), which estimates a slowly varying model error `delta` and
    /// removes the velocity bias `(lp / k1) delta` that a mismatched model leaves otherwise.
    pub ki: [T; 4],
    /// Plausibility gates on the measurement (not in the paper: off in its preset).
    pub gate: Gate<T>,
}

impl<T: Real> ObserverConfig<T> {
    /// The paper's observer, eqs. (56)–(57): `k0 = k1 = 1e-5`, `lp = 0`, sign switching,
    /// constrained model term, no projection.
    ///
    /// ```
    /// let cfg = slidercrank_control::observer::ObserverConfig::<f64>::paper();
    /// assert_eq!(cfg.k1, [1e-5; 4]);
    /// ```
    pub fn paper() -> Self {
        ObserverConfig {
            model: SliderCrank::paper(),
            k0: [c(1e-5); 4],
            k1: [c(1e-5); 4],
            lp: [T::zero(); 4],
            switching: Switching::Sign,
            model_term: ModelTerm::Constrained,
            projection: VelocityProjection::None,
            ki: [T::zero(); 4],
            gate: Gate::off(),
        }
    }

    /// The project's tuning for a 1 kHz controller: linear error dynamics with
    /// `wn = 50 rad/s` and damping `zeta = 1` (`lp = 2 zeta wn = 100 /s`,
    /// `k1 = wn^2 = 2500 /s^2`), a small switching term `k0 = 0.5` with a boundary layer of
    /// `1e-3` (rad or m), constrained model term, projection onto the tangent space.
    ///
    /// Reasoning: from a zero initial velocity estimate the error decays like
    /// `(1 + wn t) exp(-wn t)`, about `4e-10` of its initial value at 0.5 s; a model mismatch
    /// `delta` in the acceleration leaves a velocity error of about `lp / k1 delta = 0.04 s
    /// delta`; the discrete condition `dt (k1 + k0/phi) = 3 < 2 lp = 200` and `dt lp = 0.1 < 2`
    /// holds with a wide margin up to `dt` of about 10 ms; `wn` is kept well below the
    /// sample rate so that measurement noise is not amplified more than needed.
    ///
    /// ```
    /// let cfg = slidercrank_control::observer::ObserverConfig::<f32>::tuned();
    /// assert!(cfg.stable_for(1e-3));
    /// ```
    pub fn tuned() -> Self {
        let wn = 50.0;
        let zeta = 1.0;
        ObserverConfig {
            model: SliderCrank::paper(),
            k0: [c(0.5); 4],
            k1: [c(wn * wn); 4],
            lp: [c(2.0 * zeta * wn); 4],
            switching: Switching::Saturation {
                boundary_layer: c(1e-3),
            },
            model_term: ModelTerm::Constrained,
            projection: VelocityProjection::Tangent,
            ki: [T::zero(); 4],
            gate: Gate::tuned(),
        }
    }

    /// [`ObserverConfig::tuned`] with the integral (disturbance) injection: the linear error
    /// dynamics `e''' + lp e'' + k1 e' + ki e = 0` with a triple pole at `-wn`, `wn = 50 rad/s`
    /// (`lp = 3 wn = 150 /s`, `k1 = 3 wn^2 = 7500 /s^2`, `ki = wn^3 = 125000 /s^3`). For a
    /// model that is wrong by a slowly varying `delta` (a heavier plant) the velocity bias of
    /// [`ObserverConfig::tuned`], about `0.04 s delta`, goes to zero; the price is a slower
    /// start and more noise gain (see `docs/controllers.md`).
    ///
    /// ```
    /// let cfg = slidercrank_control::observer::ObserverConfig::<f64>::tuned_integral();
    /// assert_eq!(cfg.ki, [125000.0; 4]);
    /// ```
    pub fn tuned_integral() -> Self {
        let wn = 50.0;
        let mut cfg = Self::tuned();
        cfg.lp = [c(3.0 * wn); 4];
        cfg.k1 = [c(3.0 * wn * wn); 4];
        cfg.ki = [c(wn * wn * wn); 4];
        cfg
    }

    /// The same configuration with another nominal model.
    pub fn with_model(mut self, model: SliderCrank<T>) -> Self {
        self.model = model;
        self
    }

    /// Checks every gain (finite, `>= 0`) and the boundary layer.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for i in 0..4 {
            check_non_negative(self.k0[i], "k0")?;
            check_non_negative(self.k1[i], "k1")?;
            check_non_negative(self.lp[i], "lp")?;
            check_non_negative(self.ki[i], "ki")?;
        }
        self.switching.validate("boundary_layer")?;
        self.gate.validate()?;
        self.model.params().validate()?;
        Ok(())
    }

    /// Whether the discretized linear error dynamics are stable at sample time `dt` in every
    /// coordinate, with `k1_eff = k1 + k0 / phi` for the boundary layer (`k1` for the sign
    /// function). Without integral injection: `0 < dt k1_eff < 2 lp` and `dt lp < 2`. With
    /// `ki > 0`: Jury's test on the characteristic polynomial of the 3 x 3 error map (see
    /// `docs/controllers.md`).
    pub fn stable_for(&self, dt: T) -> bool {
        let two = c::<T>(2.0);
        let half = c::<T>(0.5);
        (0..4).all(|i| {
            let k1 = match self.switching {
                Switching::Sign => self.k1[i],
                Switching::Saturation { boundary_layer } => {
                    self.k1[i] + self.k0[i] / boundary_layer
                }
            };
            let (lp, ki, h) = (self.lp[i], self.ki[i], dt);
            if !(h > T::zero() && k1 > T::zero()) {
                return false;
            }
            if ki == T::zero() {
                return h * k1 < two * lp && h * lp < two;
            }
            let m11 = T::one() - h * lp - half * h * h * k1;
            let h3ki = h * h * h * ki;
            let a2 = -(m11 + two);
            let a1 = two * m11 + h * h * k1 + half * h3ki + T::one();
            let a0 = -(m11 + h * h * k1 - half * h3ki);
            let p1 = T::one() + a2 + a1 + a0;
            let pm1 = -T::one() + a2 - a1 + a0;
            p1 > T::zero()
                && pm1 < T::zero()
                && a0.abs() < T::one()
                && (a0 * a0 - T::one()).abs() > (a0 * a2 - a1).abs()
        })
    }
}

impl<T: Real> Default for ObserverConfig<T> {
    fn default() -> Self {
        Self::tuned()
    }
}

/// One observer output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverOutput<T: Real> {
    /// Position estimate xhat1 at the time of the measurement.
    pub q_hat: Vector4<T>,
    /// Velocity estimate (xhat2, or its tangent-space projection).
    pub qd_hat: Vector4<T>,
    /// Fault status of this sample ([`Fault::MeasurementRejected`]: the gates rejected the
    /// measurement and the estimate is the model's prediction).
    pub fault: Fault,
}

/// The sliding-mode observer of eq. (7).
#[derive(Clone, Copy, Debug)]
pub struct Observer<T: Real> {
    cfg: ObserverConfig<T>,
    x1: Vector4<T>,
    x2: Vector4<T>,
    /// Disturbance estimate of the integral injection (zero unless `ki > 0`).
    dhat: Vector4<T>,
    q_prev: Vector4<T>,
    /// Position-only terms of the constrained model at `q_prev` (if that model term is used).
    geo_prev: Option<ChainGeometry<T>>,
    primed: bool,
    last: ObserverOutput<T>,
    /// How long the gates have been rejecting without a break, s.
    rejected_for: T,
    /// The last measurement given (re-acquisition asks two in a row to agree).
    raw_prev: Vector4<T>,
    /// Time since the last (re)start, s (saturates once the innovation gates are armed).
    running_for: T,
}

/// Constrained forward dynamics by the null-space method: the KKT solution of
/// `[D A^T; A 0] [qdd; -lambda] = [tau - C qd - g; -dA/dt qd]`, `tau = (0, 0, 0, force)`,
/// for any `qd` (also off the constraint tangent space).
///
/// With `n` spanning the null space of `A(q)` (`n = (1, -A11/A12, A11/A12 - 1, A21 - A22 A11/A12)`,
/// equal to `Jc` on the chain) and a particular solution `p` of `A p = -dA/dt qd` with
/// `p1 = 0`, `qdd = n thetadd + p` where `thetadd = n . (rhs - D p) / (n . D n)`, because
/// `D qdd - rhs` must lie in the range of `A^T`, which is orthogonal to `n`. This costs one
/// scalar division instead of a 7 x 7 LU. `A12 = l2 cos(theta1 + theta2)` is at least
/// `sqrt(l2^2 - l1^2)` on the assembly branch; returns `None` if it is not usable or the
/// result is not finite.
pub fn constrained_acceleration<T: Real>(
    model: &SliderCrank<T>,
    q: &Vector4<T>,
    qd: &Vector4<T>,
    force: T,
) -> Option<Vector4<T>> {
    ChainGeometry::new(model, q)?.acceleration(qd, force)
}

/// Everything of the constrained dynamics that depends on the position only (two
/// `sin_cos` evaluations), so that the two model evaluations per observer step at the same
/// measured position share it. `D`, `C qd` and `g` follow `SliderCrank::mass_matrix`,
/// `coriolis` and `gravity_vector` (checked against the KKT solution in the tests).
#[derive(Clone, Copy, Debug)]
struct ChainGeometry<T: Real> {
    /// Null-space vector of A(q), first component 1.
    n: Vector4<T>,
    /// D n.
    dn: Vector4<T>,
    /// 1 / (n . D n).
    inv_den: T,
    /// Non-zero entries of D: d11, d12, d22, Izz3 (rows/cols 1..3), m3.
    d11: T,
    d12: T,
    d22: T,
    i3: T,
    m3: T,
    /// m2 l1 lc2 sin(theta2) (the only dD/dq entry scale).
    h: T,
    /// Gravity components g1, g2.
    g1: T,
    g2: T,
    s1: T,
    c1: T,
    s12: T,
    c12: T,
    a12: T,
    a22: T,
    l1: T,
    l2: T,
}

impl<T: Real> ChainGeometry<T> {
    fn new(model: &SliderCrank<T>, q: &Vector4<T>) -> Option<Self> {
        let p = model.params();
        let (l1, l2) = (p.l1, p.l2);
        let (s1, c1) = q[0].native_sin_cos();
        let (s2, c2) = q[1].native_sin_cos();
        // Angle addition instead of a third sin_cos (q0 + q1 = eps stays in (-0.65, 0.65)).
        let s12 = s1 * c2 + c1 * s2;
        let c12 = c1 * c2 - s1 * s2;
        let a11 = l1 * c1 + l2 * c12;
        let a12 = l2 * c12;
        let a21 = -l1 * s1 - l2 * s12;
        let a22 = -l2 * s12;
        if !gt(a12.abs(), c::<T>(1e-6) * l2) {
            return None;
        }
        let r = a11 / a12;
        let n = Vector4::new(T::one(), -r, r - T::one(), a21 - a22 * r);
        let i3 = p.izz3;
        let i23 = p.izz2 + i3;
        let d22 = p.m2 * p.lc2 * p.lc2 + i23;
        let d12 = d22 + p.m2 * p.l1 * p.lc2 * c2;
        let d11 = p.m1 * p.lc1 * p.lc1
            + p.m2 * (l1 * l1 + p.lc2 * p.lc2 + c::<T>(2.0) * l1 * p.lc2 * c2)
            + p.izz1
            + i23;
        let g2 = p.gravity * p.m2 * p.lc2 * c12;
        let g1 = p.gravity * (p.m1 * p.lc1 * c1 + p.m2 * l1 * c1) + g2;
        let mut geo = ChainGeometry {
            n,
            dn: n,
            inv_den: T::one(),
            d11,
            d12,
            d22,
            i3,
            m3: p.m3,
            h: p.m2 * l1 * p.lc2 * s2,
            g1,
            g2,
            s1,
            c1,
            s12,
            c12,
            a12,
            a22,
            l1,
            l2,
        };
        geo.dn = geo.d_times(&n);
        geo.inv_den = T::one() / n.dot(&geo.dn);
        Some(geo)
    }

    #[inline]
    fn d_times(&self, v: &Vector4<T>) -> Vector4<T> {
        let i3s = self.i3 * (v[0] + v[1] + v[2]);
        Vector4::new(
            self.d11 * v[0] + self.d12 * v[1] + self.i3 * v[2],
            self.d12 * v[0] + self.d22 * v[1] + self.i3 * v[2],
            i3s,
            self.m3 * v[3],
        )
    }

    /// The constrained acceleration at velocity `qd` and slider force `force`.
    #[inline]
    fn acceleration(&self, qd: &Vector4<T>, force: T) -> Option<Vector4<T>> {
        let (l1, l2) = (self.l1, self.l2);
        let w1 = qd[0] * qd[0];
        let w12 = (qd[0] + qd[1]) * (qd[0] + qd[1]);
        let b1 = -l1 * self.s1 * w1 - l2 * self.s12 * w12;
        let b2 = -l1 * self.c1 * w1 - l2 * self.c12 * w12;
        let p2 = -b1 / self.a12;
        let part = Vector4::new(T::zero(), p2, -p2, self.a22 * p2 + b2);
        // C qd = dD/dt qd - 1/2 d/dq (qd^T D qd), with dD/dtheta2 = -h [[2, 1], [1, 0]].
        let v0 = -self.h * (qd[0] + qd[0] + qd[1]);
        let v1 = -self.h * qd[0];
        let half = c::<T>(0.5);
        let rhs = Vector4::new(
            -(qd[1] * v0) - self.g1,
            -(qd[1] * v1 - half * (v0 * qd[0] + v1 * qd[1])) - self.g2,
            T::zero(),
            force,
        );
        let thdd = (self.n.dot(&rhs) - self.dn.dot(&part)) * self.inv_den;
        let qdd = self.n * thdd + part;
        qdd.iter().all(|v| v.is_finite()).then_some(qdd)
    }
}

impl<T: Real> Observer<T> {
    /// An observer with a validated configuration, state zero (call [`Observer::reset`]).
    pub fn new(cfg: ObserverConfig<T>) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let z = Vector4::zeros();
        Ok(Observer {
            cfg,
            x1: z,
            x2: z,
            dhat: z,
            q_prev: z,
            geo_prev: None,
            primed: false,
            last: ObserverOutput {
                q_hat: z,
                qd_hat: z,
                fault: Fault::None,
            },
            rejected_for: T::zero(),
            raw_prev: z,
            running_for: T::zero(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ObserverConfig<T> {
        &self.cfg
    }

    /// Replaces the configuration after validating it; the state is kept.
    pub fn set_config(&mut self, cfg: ObserverConfig<T>) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }

    /// Sets the estimate `(q0, qd0)` for the instant of the next measurement (the next
    /// [`Observer::update`] does not propagate). Non-finite values are rejected and nothing
    /// changes.
    pub fn reset(&mut self, q0: &Vector4<T>, qd0: &Vector4<T>) -> Result<(), ConfigError> {
        if !q0.iter().all(|v| v.is_finite()) {
            return Err(ConfigError::NonFinite("q0"));
        }
        if !qd0.iter().all(|v| v.is_finite()) {
            return Err(ConfigError::NonFinite("qd0"));
        }
        self.x1 = *q0;
        self.x2 = *qd0;
        self.dhat = Vector4::zeros();
        self.q_prev = *q0;
        self.geo_prev = None;
        self.primed = false;
        self.rejected_for = T::zero();
        self.raw_prev = *q0;
        self.running_for = T::zero();
        self.last = ObserverOutput {
            q_hat: *q0,
            qd_hat: *qd0,
            fault: Fault::None,
        };
        Ok(())
    }

    /// The last output (finite).
    pub fn last(&self) -> &ObserverOutput<T> {
        &self.last
    }

    /// The raw state `(xhat1, xhat2)` (before any output projection).
    pub fn state(&self) -> (Vector4<T>, Vector4<T>) {
        (self.x1, self.x2)
    }

    fn model_term(
        &self,
        geo: Option<&ChainGeometry<T>>,
        q: &Vector4<T>,
        v: &Vector4<T>,
        force: T,
    ) -> Option<Vector4<T>> {
        match self.cfg.model_term {
            ModelTerm::Constrained => match geo {
                Some(g) => g.acceleration(v, force),
                None => constrained_acceleration(&self.cfg.model, q, v, force),
            },
            ModelTerm::Unconstrained => {
                let tau = Vector4::new(T::zero(), T::zero(), T::zero(), force);
                self.cfg.model.unconstrained_dynamics(q, v, &tau).ok()
            }
            ModelTerm::None => Some(Vector4::zeros()),
        }
    }

    fn hold(&mut self, fault: Fault) -> ObserverOutput<T> {
        let mut out = self.last;
        out.fault = fault;
        out
    }

    /// Whether `q` passes the stroke and closure checks of the gates.
    fn consistent(&self, q: &Vector4<T>) -> bool {
        let g = &self.cfg.gate;
        let a = q[3];
        q.iter().all(|v| v.is_finite())
            && a >= -g.closure
            && a <= self.cfg.model.stroke() + g.closure
            && (a - self.cfg.model.slider_position(q[0])).abs() <= g.closure
    }

    /// The one-sample prediction of the measurement: each coordinate of the estimate advanced
    /// by its estimated rate (the observer's own estimate of every coordinate, so that a
    /// mismatch of the model's geometry does not count against a measurement).
    fn prediction(&self, dt: T) -> Vector4<T> {
        self.x1 + self.x2 * dt
    }

    /// One sample: `q_measured` at `t_k`, `force` the slider force held over
    /// `[t_{k-1}, t_k]`, `dt = t_k - t_{k-1}`. Returns the estimate at `t_k`. With the
    /// [`Gate`]s on, an implausible measurement is replaced by the prediction and the output
    /// flagged [`Fault::MeasurementRejected`].
    pub fn update(&mut self, q_measured: &Vector4<T>, force: T, dt: T) -> ObserverOutput<T> {
        if !(self.cfg.gate.enabled && self.primed && dt.is_finite() && dt > T::zero()) {
            return self.update_with(q_measured, force, dt);
        }
        let g = self.cfg.gate;
        let pred = self.prediction(dt);
        let consistent = self.consistent(q_measured);
        let near = |p: &Vector4<T>| {
            (q_measured[0] - p[0]).abs() <= g.innovation_theta
                && (q_measured[3] - p[3]).abs() <= g.innovation_a
        };
        let steady = near(&self.raw_prev);
        self.raw_prev = *q_measured;
        let armed = self.running_for >= g.arm_after;
        if !armed {
            self.running_for += dt;
        }
        if consistent && (!armed || near(&pred)) {
            self.rejected_for = T::zero();
            return self.update_with(q_measured, force, dt);
        }
        if consistent && steady && self.rejected_for >= g.reacquire_after {
            // Re-acquisition: the prediction has drifted or the machine moved while the
            // sensor was out; restart from the measurement, keeping the velocity estimate.
            let qd = self.last.qd_hat;
            if self.reset(q_measured, &qd).is_ok() {
                return self.update_with(q_measured, force, dt);
            }
        }
        self.rejected_for += dt;
        let mut out = self.update_with(&pred, force, dt);
        if out.fault == Fault::None {
            out.fault = Fault::MeasurementRejected;
            self.last.fault = Fault::MeasurementRejected;
        }
        out
    }

    fn update_with(&mut self, q_measured: &Vector4<T>, force: T, dt: T) -> ObserverOutput<T> {
        if !(q_measured.iter().all(|v| v.is_finite())
            && force.is_finite()
            && dt.is_finite()
            && dt > T::zero())
        {
            return self.hold(Fault::NonFiniteInput);
        }
        // Position-only model terms at the new measurement: used for the end of this interval
        // and (cached) for the start of the next one, and for the tangent projection.
        let need_geo = self.cfg.model_term == ModelTerm::Constrained
            || self.cfg.projection == VelocityProjection::Tangent;
        let geo = if need_geo {
            match ChainGeometry::new(&self.cfg.model, q_measured) {
                Some(g) => Some(g),
                None => return self.hold(Fault::NonFiniteOutput),
            }
        } else {
            None
        };
        let (x1, x2, dhat) = if self.primed {
            let e = self.x1 - self.q_prev;
            let fa = match self.model_term(self.geo_prev.as_ref(), &self.q_prev, &self.x2, force) {
                Some(f) => f,
                None => return self.hold(Fault::NonFiniteOutput),
            };
            let half = c::<T>(0.5);
            let mut inj = Vector4::zeros();
            for i in 0..4 {
                inj[i] = self.cfg.k1[i] * e[i] + self.cfg.k0[i] * self.cfg.switching.apply(e[i])
                    - self.dhat[i];
            }
            // Predictor (explicit Euler), then the model term at the end of the interval,
            // at the measured q_k: trapezoid on f.
            let x2p = self.x2 + (fa - inj) * dt;
            let fb = match self.model_term(geo.as_ref(), q_measured, &x2p, force) {
                Some(f) => f,
                None => return self.hold(Fault::NonFiniteOutput),
            };
            let mut x1 = self.x1;
            let mut x2 = self.x2;
            let mut dhat = self.dhat;
            for i in 0..4 {
                dhat[i] -= dt * self.cfg.ki[i] * e[i];
                let v_new = self.x2[i] + dt * (half * (fa[i] + fb[i]) - inj[i]);
                x1[i] = self.x1[i] + dt * (half * (self.x2[i] + v_new) - self.cfg.lp[i] * e[i]);
                x2[i] = v_new;
            }
            (x1, x2, dhat)
        } else {
            (self.x1, self.x2, self.dhat)
        };
        let qd_hat = match self.cfg.projection {
            VelocityProjection::None => x2,
            VelocityProjection::Tangent => match geo.as_ref() {
                Some(g) => g.n * (g.n.dot(&x2) / g.n.dot(&g.n)),
                None => return self.hold(Fault::NonFiniteOutput),
            },
        };
        if !(x1.iter().all(|v| v.is_finite())
            && x2.iter().all(|v| v.is_finite())
            && dhat.iter().all(|v| v.is_finite())
            && qd_hat.iter().all(|v| v.is_finite()))
        {
            return self.hold(Fault::NonFiniteOutput);
        }
        self.x1 = x1;
        self.x2 = x2;
        self.dhat = dhat;
        self.q_prev = *q_measured;
        self.geo_prev = geo;
        self.primed = true;
        self.last = ObserverOutput {
            q_hat: x1,
            qd_hat,
            fault: Fault::None,
        };
        self.last
    }
}

#[cfg(test)]
mod tests;
