//! The closed-chain slider-crank mechanism: kinematics, Euler–Lagrange terms in the paper's four
//! coordinates, the holonomic constraints, the constrained (KKT) forward dynamics and the exact
//! reduced one-degree-of-freedom dynamics in the crank angle.
//!
//! Conventions (see `docs/model.md`): q = (theta1, theta2, theta3, a); theta1 is the crank angle
//! from +x (counter-clockwise positive), theta2 the rod angle relative to the crank, theta3 the
//! slider angle relative to the rod (theta1 + theta2 + theta3 = 0), and a the slider displacement,
//! zero at bottom dead centre (theta1 = pi) and `2 l1` at top dead centre (theta1 = 0).
//! Angles are not wrapped. Units: SI (m, kg, kg m^2, rad, N, N m, s).
//!
//! ```
//! use slidercrank_control::model::{Params, SliderCrank};
//! let mech = SliderCrank::<f64>::new(Params::paper()).unwrap();
//! let kin = mech.kinematics(1.0);
//! // The kinematic solution satisfies the three constraints ...
//! assert!(mech.constraints(&kin.q).norm() < 1e-14);
//! // ... and dq/dtheta1 lies in the null space of the constraint Jacobian.
//! assert!((mech.constraint_jacobian(&kin.q) * kin.dq).norm() < 1e-14);
//! ```

use core::fmt;

use nalgebra::{Matrix3x4, Matrix4, SMatrix, SVector, Vector3, Vector4};

use crate::{c, Real};

/// Why a model could not be built or evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelError {
    /// The named argument or parameter is NaN or infinite.
    NonFinite(&'static str),
    /// The named parameter must be strictly positive.
    NotPositive(&'static str),
    /// The named parameter must not be negative.
    Negative(&'static str),
    /// The connecting rod must be longer than the crank (`l2 > l1`), or the mechanism locks.
    RodNotLongerThanCrank,
    /// The slider displacement is outside the stroke `[0, 2 l1]`.
    OutOfStroke,
    /// A linear system of the dynamics was singular (only for non-physical inputs).
    Singular,
    /// The coordinates `q` violate the loop-closure constraints `phi(q) = 0` by more than
    /// [`SliderCrank::constraint_tolerance`].
    OffConstraint,
    /// The named parameter is finite but so large that the dynamics overflow (a mass times
    /// a length squared, or a length squared, is not finite).
    TooLarge(&'static str),
}

impl ModelError {
    /// The name of the offending argument or parameter, where there is one.
    pub fn argument(&self) -> Option<&'static str> {
        match *self {
            ModelError::NonFinite(n)
            | ModelError::NotPositive(n)
            | ModelError::Negative(n)
            | ModelError::TooLarge(n) => Some(n),
            ModelError::RodNotLongerThanCrank => Some("l2"),
            ModelError::OutOfStroke => Some("a"),
            ModelError::OffConstraint => Some("q"),
            ModelError::Singular => None,
        }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ModelError::NonFinite(n) => write!(f, "{n} must be finite (got NaN or infinity)"),
            ModelError::NotPositive(n) => write!(f, "{n} must be strictly positive"),
            ModelError::Negative(n) => write!(f, "{n} must not be negative"),
            ModelError::RodNotLongerThanCrank => {
                write!(
                    f,
                    "l2 must be greater than l1 (the rod must be longer than the crank)"
                )
            }
            ModelError::OutOfStroke => {
                write!(f, "a is outside the stroke [0, 2 l1] of the slider")
            }
            ModelError::Singular => write!(f, "singular system in the dynamics"),
            ModelError::TooLarge(n) => write!(
                f,
                "{n} is too large: the dynamics overflow (masses times lengths squared must \
                 stay finite)"
            ),
            ModelError::OffConstraint => write!(
                f,
                "q violates the loop-closure constraints phi(q) = 0 (build q from a crank \
                 angle with kinematics)"
            ),
        }
    }
}

/// Physical parameters of the mechanism (SI units).
///
/// Lengths and inertias are Table 1 of the paper; the masses are not given there and default to
/// 1 kg each (a documented assumption). `gravity` is the in-plane gravitational acceleration
/// along -y in m/s^2: 0 by default (the mechanism lies in a horizontal plane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params<T> {
    /// Crank mass, kg.
    pub m1: T,
    /// Connecting-rod mass, kg.
    pub m2: T,
    /// Slider mass, kg.
    pub m3: T,
    /// Crank length, m.
    pub l1: T,
    /// Connecting-rod length, m.
    pub l2: T,
    /// Distance from the crank pivot to the crank's centre of mass, m.
    pub lc1: T,
    /// Distance from the crank pin to the rod's centre of mass, m.
    pub lc2: T,
    /// Crank moment of inertia about its centre of mass, kg m^2.
    pub izz1: T,
    /// Rod moment of inertia about its centre of mass, kg m^2.
    pub izz2: T,
    /// Slider moment of inertia, kg m^2 (no effect while the slider does not rotate).
    pub izz3: T,
    /// In-plane gravity along -y, m/s^2 (0: horizontal mechanism; 9.81: vertical).
    pub gravity: T,
}

impl<T: Real> Params<T> {
    /// Table 1 of the paper with the project's defaults: masses 1 kg, in-plane gravity 0.
    pub fn paper() -> Self {
        Params {
            m1: c(1.0),
            m2: c(1.0),
            m3: c(1.0),
            l1: c(0.3),
            l2: c(0.5),
            lc1: c(0.15),
            lc2: c(0.25),
            izz1: c(0.18),
            izz2: c(0.18),
            izz3: c(0.18),
            gravity: c(0.0),
        }
    }

    /// The same parameters with all masses and moments of inertia scaled by `factor`
    /// (for model-mismatch studies: `factor = 1.3` is "30% heavier").
    pub fn scaled_inertia(mut self, factor: T) -> Self {
        self.m1 *= factor;
        self.m2 *= factor;
        self.m3 *= factor;
        self.izz1 *= factor;
        self.izz2 *= factor;
        self.izz3 *= factor;
        self
    }

    /// Checks that every parameter is finite and physically meaningful.
    pub fn validate(&self) -> Result<(), ModelError> {
        let all = [
            (self.m1, "m1"),
            (self.m2, "m2"),
            (self.m3, "m3"),
            (self.l1, "l1"),
            (self.l2, "l2"),
            (self.lc1, "lc1"),
            (self.lc2, "lc2"),
            (self.izz1, "izz1"),
            (self.izz2, "izz2"),
            (self.izz3, "izz3"),
            (self.gravity, "gravity"),
        ];
        for (v, name) in all {
            if !v.is_finite() {
                return Err(ModelError::NonFinite(name));
            }
        }
        let zero = T::zero();
        for (v, name) in [
            (self.m1, "m1"),
            (self.m2, "m2"),
            (self.m3, "m3"),
            (self.l1, "l1"),
        ] {
            if v <= zero {
                return Err(ModelError::NotPositive(name));
            }
        }
        for (v, name) in [
            (self.lc1, "lc1"),
            (self.lc2, "lc2"),
            (self.izz1, "izz1"),
            (self.izz2, "izz2"),
            (self.izz3, "izz3"),
        ] {
            if v < zero {
                return Err(ModelError::Negative(name));
            }
        }
        if self.l2 <= self.l1 {
            return Err(ModelError::RodNotLongerThanCrank);
        }
        // The mass matrix holds products m l^2 (and the gravity terms m g l): finite inputs
        // whose products overflow would give infinite dynamics.
        let mass = self.m1 + self.m2 + self.m3;
        for (l, name) in [
            (self.l1, "l1"),
            (self.l2, "l2"),
            (self.lc1, "lc1"),
            (self.lc2, "lc2"),
        ] {
            if !(mass * l * l).is_finite() || !(mass * self.gravity * l).is_finite() {
                return Err(ModelError::TooLarge(name));
            }
        }
        for (v, name) in [(mass, "m1"), (self.izz1 + self.izz2 + self.izz3, "izz1")] {
            if !(v * self.l2 * self.l2).is_finite() || !v.is_finite() {
                return Err(ModelError::TooLarge(name));
            }
        }
        Ok(())
    }
}

impl<T: Real> Default for Params<T> {
    fn default() -> Self {
        Self::paper()
    }
}

/// Closed-chain kinematics at one crank angle: the four coordinates and their first two
/// derivatives with respect to the crank angle theta1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics<T: Real> {
    /// q = (theta1, theta2, theta3, a).
    pub q: Vector4<T>,
    /// dq/dtheta1 (the constraint Jacobian's null space, often written Jc).
    pub dq: Vector4<T>,
    /// d^2 q / dtheta1^2.
    pub ddq: Vector4<T>,
}

/// Terms of the exact reduced equation of motion in the crank angle,
/// `J thetadd + 1/2 J' thetad^2 + V' = F1 a' + tau`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reduced<T> {
    /// Slider displacement a(theta1), m.
    pub a: T,
    /// a'(theta1) = da/dtheta1, m/rad (zero at the dead centres).
    pub da: T,
    /// a''(theta1), m/rad^2.
    pub dda: T,
    /// Generalized inertia J(theta1) = Jc^T D Jc, kg m^2.
    pub j: T,
    /// J'(theta1) = dJ/dtheta1, kg m^2/rad.
    pub dj: T,
    /// V'(theta1) = dV/dtheta1, N m (zero without in-plane gravity).
    pub dv: T,
    /// Potential energy V(theta1), J (zero without in-plane gravity).
    pub v: T,
}

/// The slider-crank mechanism with validated parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliderCrank<T> {
    p: Params<T>,
    k: Derived<T>,
}

/// Parameter products the reduced terms use, computed once at construction.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Derived<T> {
    /// l1 / l2.
    lam: T,
    /// lc2 l1 / l2.
    lc2_lam: T,
    /// m1 lc1^2 + izz1.
    j0: T,
    /// 2 m2, 2 m3, 2 izz2.
    m2x2: T,
    m3x2: T,
    izz2x2: T,
    /// gravity m1 lc1 and gravity m2.
    gm1: T,
    gm2: T,
    /// lam^2, lam (1 - lam^2), lc2 lam^2.
    lam2: T,
    lam_1m: T,
    lc2_lam2: T,
    /// kappa = l1 - lc2 lam (the rod's centre of mass is at height kappa sin theta1), and
    /// m2 kappa^2, izz2 lam^2.
    kap: T,
    m2_kap2: T,
    izz2_lam2: T,
    /// V' = gv cos theta1 with gv = gravity (m1 lc1 + m2 kappa).
    gv: T,
}

impl<T: Real> Derived<T> {
    fn new(p: &Params<T>) -> Self {
        let lam = p.l1 / p.l2;
        let kap = p.l1 - p.lc2 * lam;
        Derived {
            lam,
            lc2_lam: p.lc2 * lam,
            j0: p.m1 * p.lc1 * p.lc1 + p.izz1,
            m2x2: p.m2 + p.m2,
            m3x2: p.m3 + p.m3,
            izz2x2: p.izz2 + p.izz2,
            gm1: p.gravity * p.m1 * p.lc1,
            gm2: p.gravity * p.m2,
            lam2: lam * lam,
            lam_1m: lam * (T::one() - lam * lam),
            lc2_lam2: p.lc2 * lam * lam,
            kap,
            m2_kap2: p.m2 * kap * kap,
            izz2_lam2: p.izz2 * lam * lam,
            gv: p.gravity * (p.m1 * p.lc1 + p.m2 * kap),
        }
    }
}

/// The constrained accelerations and the constraint forces of the KKT system.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstrainedAccel<T: Real> {
    /// qdd in the four coordinates.
    pub qdd: Vector4<T>,
    /// Lagrange multipliers lambda (the generalized constraint forces are A^T lambda).
    pub lambda: Vector3<T>,
}

/// Intermediate angle terms shared by several functions: the absolute rod angle
/// eps = theta1 + theta2 and its derivatives with respect to theta1.
#[derive(Clone, Copy)]
struct RodAngle<T> {
    s: T,
    c: T,
    se: T,
    ce: T,
    de: T,
    dde: T,
}

impl<T: Real> SliderCrank<T> {
    /// Builds the model after validating the parameters.
    pub fn new(params: Params<T>) -> Result<Self, ModelError> {
        params.validate()?;
        Ok(SliderCrank {
            p: params,
            k: Derived::new(&params),
        })
    }

    /// The model with the paper's parameters ([`Params::paper`]); cannot fail.
    pub fn paper() -> Self {
        let p = Params::paper();
        SliderCrank {
            p,
            k: Derived::new(&p),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &Params<T> {
        &self.p
    }

    /// The slider stroke `2 l1`, m.
    pub fn stroke(&self) -> T {
        self.p.l1 + self.p.l1
    }

    fn rod_angle(&self, theta1: T) -> RodAngle<T> {
        let (s, c) = theta1.native_sin_cos();
        self.rod_angle_sin_cos(s, c)
    }

    fn rod_angle_sin_cos(&self, s: T, c: T) -> RodAngle<T> {
        let lam = self.k.lam;
        let se = -lam * s;
        // l2 > l1 keeps the radicand >= 1 - lam^2 > 0.
        let ce = (T::one() - se * se).native_sqrt();
        let de = -lam * c / ce;
        let dde = (lam * s + se * de * de) / ce;
        RodAngle {
            s,
            c,
            se,
            ce,
            de,
            dde,
        }
    }

    /// Slider displacement a(theta1) = l1 cos theta1 + l2 cos eps - (l2 - l1), m.
    pub fn slider_position(&self, theta1: T) -> T {
        let r = self.rod_angle(theta1);
        self.p.l1 * r.c + self.p.l2 * r.ce - (self.p.l2 - self.p.l1)
    }

    /// The four coordinates and their derivatives with respect to the crank angle.
    pub fn kinematics(&self, theta1: T) -> Kinematics<T> {
        let (s, cth) = theta1.native_sin_cos();
        self.kinematics_sin_cos(theta1, s, cth)
    }

    /// The paper-coordinate state (q, qd) for a crank angle and crank speed.
    pub fn state_from_reduced(&self, theta1: T, omega: T) -> (Vector4<T>, Vector4<T>) {
        let k = self.kinematics(theta1);
        (k.q, k.dq * omega)
    }

    /// Crank angle for a slider displacement `a` in `[0, 2 l1]`: in `[0, pi]` on the upper
    /// branch (`upper = true`), in `[-pi, 0]` otherwise.
    ///
    /// Uses the half-angle form of the law of cosines, which stays accurate at the dead centres
    /// where `acos` loses half the digits.
    pub fn theta_from_slider(&self, a: T, upper: bool) -> Result<T, ModelError> {
        if !a.is_finite() {
            return Err(ModelError::NonFinite("a"));
        }
        // Accept a few ulps of rounding beyond the stroke (slider_position(0) may round up).
        let tol = c::<T>(8.0) * T::default_epsilon() * self.stroke();
        if a < -tol || a > self.stroke() + tol {
            return Err(ModelError::OutOfStroke);
        }
        let a = a.max(T::zero()).min(self.stroke());
        Ok(self.theta_from_slider_parts(a, self.stroke() - a, upper))
    }

    /// [`SliderCrank::theta_from_slider`] from `a` and `2 l1 - a` given separately, so that a
    /// caller who knows the distance to the top dead centre more accurately than `2 l1 - a`
    /// (for instance from a phase) keeps that accuracy. Both must be in `[0, 2 l1]`.
    pub fn theta_from_slider_parts(&self, a: T, to_top: T, upper: bool) -> T {
        let (one_minus, one_plus) = self.half_angle_parts(a, to_top);
        let theta = c::<T>(2.0) * one_minus.native_sqrt().atan2(one_plus.native_sqrt());
        if upper {
            theta
        } else {
            -theta
        }
    }

    /// [`SliderCrank::theta_from_slider_parts`] with the sine and cosine of the crank angle,
    /// from the same half-angle construction (tan(theta1/2) = sqrt(1 - cos) / sqrt(1 + cos)
    /// up to a common factor): `(theta1, sin theta1, cos theta1)` without further trigonometry.
    pub fn theta_from_slider_parts_sin_cos(&self, a: T, to_top: T, upper: bool) -> (T, T, T) {
        let two = c::<T>(2.0);
        let (one_minus, one_plus) = self.half_angle_parts(a, to_top);
        let (rm, rp) = (one_minus.native_sqrt(), one_plus.native_sqrt());
        let theta = two * rm.atan2(rp);
        // one_minus + one_plus = 4 l1 (a + l2 - l1) > 0 for l2 > l1.
        let inv = T::one() / (one_minus + one_plus);
        let (s, cth) = (two * rm * rp * inv, (one_plus - one_minus) * inv);
        if upper {
            (theta, s, cth)
        } else {
            (-theta, -s, cth)
        }
    }

    /// With the wrist pin at x = a + l2 - l1 > 0, the law of cosines gives
    /// 2 l1 x (1 - cos theta1) and 2 l1 x (1 + cos theta1) as products without cancellation.
    fn half_angle_parts(&self, a: T, to_top: T) -> (T, T) {
        let (l1, l2) = (self.p.l1, self.p.l2);
        let (zero, two) = (T::zero(), c::<T>(2.0));
        let one_minus = to_top.max(zero) * (a + two * (l2 - l1));
        let one_plus = a.max(zero) * (a + two * l2);
        (one_minus, one_plus)
    }

    /// Inertia matrix D(q) of the four unconstrained bodies (symmetric positive definite).
    ///
    /// Only theta2 enters (through cos theta2); D4j = 0 for j != 4 and D44 = m3.
    pub fn mass_matrix(&self, q: &Vector4<T>) -> Matrix4<T> {
        let p = &self.p;
        let c2 = q[1].native_cos();
        let i3 = p.izz3;
        let i23 = p.izz2 + i3;
        let d22 = p.m2 * p.lc2 * p.lc2 + i23;
        let d12 = d22 + p.m2 * p.l1 * p.lc2 * c2;
        let d11 = p.m1 * p.lc1 * p.lc1
            + p.m2 * (p.l1 * p.l1 + p.lc2 * p.lc2 + c::<T>(2.0) * p.l1 * p.lc2 * c2)
            + p.izz1
            + i23;
        let z = T::zero();
        Matrix4::new(
            d11, d12, i3, z, //
            d12, d22, i3, z, //
            i3, i3, i3, z, //
            z, z, z, p.m3,
        )
    }

    /// dD/dtheta2, the only non-zero partial derivative of D.
    fn mass_matrix_dtheta2(&self, q: &Vector4<T>) -> Matrix4<T> {
        let h = self.p.m2 * self.p.l1 * self.p.lc2 * q[1].native_sin();
        let mut d = Matrix4::zeros();
        d[(0, 0)] = -(h + h);
        d[(0, 1)] = -h;
        d[(1, 0)] = -h;
        d
    }

    /// Coriolis/centrifugal matrix C(q, qd) from the Christoffel symbols of D, so that
    /// dD/dt - 2C is skew-symmetric.
    pub fn coriolis(&self, q: &Vector4<T>, qd: &Vector4<T>) -> Matrix4<T> {
        // c_ijk = 1/2 (d_i D_kj + d_j D_ki - d_k D_ij), with only d_2 D non-zero:
        // C = 1/2 [qd2 dD + (dD qd) e2^T - e2 (dD qd)^T].
        let dd = self.mass_matrix_dtheta2(q);
        let v = dd * qd;
        let half = c::<T>(0.5);
        let mut cm = dd * (half * qd[1]);
        for k in 0..4 {
            cm[(k, 1)] += half * v[k];
            cm[(1, k)] -= half * v[k];
        }
        cm
    }

    /// Potential energy V(q), J (zero in the default horizontal plane).
    pub fn potential_energy(&self, q: &Vector4<T>) -> T {
        let p = &self.p;
        let s1 = q[0].native_sin();
        let s12 = (q[0] + q[1]).native_sin();
        p.gravity * (p.m1 * p.lc1 * s1 + p.m2 * (p.l1 * s1 + p.lc2 * s12))
    }

    /// Gravity vector g(q) = dV/dq; g3 = g4 = 0.
    pub fn gravity_vector(&self, q: &Vector4<T>) -> Vector4<T> {
        let p = &self.p;
        let c1 = q[0].native_cos();
        let c12 = (q[0] + q[1]).native_cos();
        let g2 = p.gravity * p.m2 * p.lc2 * c12;
        let g1 = p.gravity * (p.m1 * p.lc1 * c1 + p.m2 * p.l1 * c1) + g2;
        Vector4::new(g1, g2, T::zero(), T::zero())
    }

    /// The constraint vector phi(q) (zero on the closed chain):
    /// wrist pin on the rail, wrist pin on the slider, slider not rotating.
    pub fn constraints(&self, q: &Vector4<T>) -> Vector3<T> {
        let (l1, l2) = (self.p.l1, self.p.l2);
        let e = q[0] + q[1];
        Vector3::new(
            l1 * q[0].native_sin() + l2 * e.native_sin(),
            l1 * q[0].native_cos() + l2 * e.native_cos() - (q[3] + l2 - l1),
            q[0] + q[1] + q[2],
        )
    }

    /// Constraint Jacobian A(q) = dphi/dq (3 x 4).
    pub fn constraint_jacobian(&self, q: &Vector4<T>) -> Matrix3x4<T> {
        let (l1, l2) = (self.p.l1, self.p.l2);
        let (s1, c1) = q[0].native_sin_cos();
        let (s12, c12) = (q[0] + q[1]).native_sin_cos();
        let (z, one) = (T::zero(), T::one());
        Matrix3x4::new(
            l1 * c1 + l2 * c12,
            l2 * c12,
            z,
            z,
            -l1 * s1 - l2 * s12,
            -l2 * s12,
            z,
            -one,
            one,
            one,
            one,
            z,
        )
    }

    /// The velocity-product term dA/dt qd of the constraint acceleration A qdd + dA/dt qd = 0.
    pub fn constraint_bias(&self, q: &Vector4<T>, qd: &Vector4<T>) -> Vector3<T> {
        let (l1, l2) = (self.p.l1, self.p.l2);
        let (s1, c1) = q[0].native_sin_cos();
        let (s12, c12) = (q[0] + q[1]).native_sin_cos();
        let w1 = qd[0] * qd[0];
        let w12 = (qd[0] + qd[1]) * (qd[0] + qd[1]);
        Vector3::new(
            -l1 * s1 * w1 - l2 * s12 * w12,
            -l1 * c1 * w1 - l2 * c12 * w12,
            T::zero(),
        )
    }

    /// Constrained forward dynamics in the four coordinates: solves the KKT system
    /// `[D A^T; A 0] [qdd; -lambda] = [tau - C qd - g; -dA/dt qd]`.
    ///
    /// `tau` is the generalized force (the paper's is `(0, 0, 0, F1)`).
    pub fn forward_dynamics_kkt(
        &self,
        q: &Vector4<T>,
        qd: &Vector4<T>,
        tau: &Vector4<T>,
    ) -> Result<ConstrainedAccel<T>, ModelError> {
        let d = self.mass_matrix(q);
        let a = self.constraint_jacobian(q);
        let rhs4 = tau - self.coriolis(q, qd) * qd - self.gravity_vector(q);
        let bias = self.constraint_bias(q, qd);
        let mut m = SMatrix::<T, 7, 7>::zeros();
        m.fixed_view_mut::<4, 4>(0, 0).copy_from(&d);
        m.fixed_view_mut::<3, 4>(4, 0).copy_from(&a);
        m.fixed_view_mut::<4, 3>(0, 4).copy_from(&a.transpose());
        let mut b = SVector::<T, 7>::zeros();
        b.fixed_rows_mut::<4>(0).copy_from(&rhs4);
        b.fixed_rows_mut::<3>(4).copy_from(&(-bias));
        let x = m.lu().solve(&b).ok_or(ModelError::Singular)?;
        if !x.iter().all(|v| v.is_finite()) {
            return Err(ModelError::Singular);
        }
        Ok(ConstrainedAccel {
            qdd: x.fixed_rows::<4>(0).into_owned(),
            lambda: -x.fixed_rows::<3>(4).into_owned(),
        })
    }

    /// The largest constraint residual `max_i |phi_i(q)|` that [`SliderCrank::forward_dynamics`]
    /// accepts: `max(1e-9, 100 eps) (l1 + l2)` (in m for the two position equations, rad for
    /// the angle sum), about 1e-9 m for the paper's mechanism in f64. Coordinates from
    /// [`SliderCrank::kinematics`] are a few ulps off; anything beyond this is not a
    /// configuration of the mechanism, and the KKT solve would quietly return the
    /// accelerations of a different, unphysical state.
    pub fn constraint_tolerance(&self) -> T {
        let rel = T::default_epsilon() * c::<T>(100.0);
        rel.max(c(1e-9)) * (self.p.l1 + self.p.l2)
    }

    /// Constrained accelerations qdd (see [`SliderCrank::forward_dynamics_kkt`]), after
    /// checking that `q` satisfies the constraints within
    /// [`SliderCrank::constraint_tolerance`] (else [`ModelError::OffConstraint`]; NaN or
    /// infinity in `q`: [`ModelError::NonFinite`]`("q")`).
    ///
    /// ```
    /// use nalgebra::Vector4;
    /// use slidercrank_control::model::{ModelError, SliderCrank};
    /// let mech = SliderCrank::<f64>::paper();
    /// let kin = mech.kinematics(1.0);
    /// let tau = Vector4::new(0.0, 0.0, 0.0, 2.0);
    /// assert!(mech.forward_dynamics(&kin.q, &kin.dq, &tau).is_ok());
    /// let mut off = kin.q;
    /// off[3] += 1e-3; // the slider 1 mm away from where the crank puts it
    /// assert_eq!(mech.forward_dynamics(&off, &kin.dq, &tau), Err(ModelError::OffConstraint));
    /// ```
    pub fn forward_dynamics(
        &self,
        q: &Vector4<T>,
        qd: &Vector4<T>,
        tau: &Vector4<T>,
    ) -> Result<Vector4<T>, ModelError> {
        if !q.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite("q"));
        }
        if self.constraints(q).amax() > self.constraint_tolerance() {
            return Err(ModelError::OffConstraint);
        }
        self.forward_dynamics_kkt(q, qd, tau).map(|r| r.qdd)
    }

    /// The paper-literal open-chain dynamics `D^-1 (tau - C qd - g)` (eq. 5), ignoring the
    /// constraints: the bodies as if they were not joined into a closed chain.
    pub fn unconstrained_dynamics(
        &self,
        q: &Vector4<T>,
        qd: &Vector4<T>,
        tau: &Vector4<T>,
    ) -> Result<Vector4<T>, ModelError> {
        let rhs = tau - self.coriolis(q, qd) * qd - self.gravity_vector(q);
        let chol = self.mass_matrix(q).cholesky().ok_or(ModelError::Singular)?;
        Ok(chol.solve(&rhs))
    }

    /// Terms of the exact reduced dynamics at a crank angle.
    #[inline]
    pub fn reduced(&self, theta1: T) -> Reduced<T> {
        let (s, cth) = theta1.native_sin_cos();
        self.reduced_sin_cos(s, cth)
    }

    /// [`SliderCrank::reduced`] from the sine and cosine of the crank angle, for callers that
    /// carry them (the plant integrates them as states, so its stages need no trigonometry).
    ///
    /// With se = sin eps = -lam s (lam = l1/l2) the expressions simplify to
    /// a' = -l1 s (1 - eps') and eps'' = lam s (1 - eps'^2) / cos eps.
    #[inline]
    pub(crate) fn reduced_sin_cos(&self, s: T, cth: T) -> Reduced<T> {
        let p = &self.p;
        let k = &self.k;
        let one = T::one();
        let (l1, l2, lc2, lam) = (p.l1, p.l2, p.lc2, k.lam);
        let se = -lam * s;
        // l2 > l1 keeps the radicand >= 1 - lam^2 > 0; 1/ce = ce/x lets the square root and
        // the division run in parallel.
        let x = one - se * se;
        let ce = x.native_sqrt();
        let inv_ce = ce * (one / x);
        let de = -lam * cth * inv_ce;
        let de2 = de * de;
        let dde = lam * s * (one - de2) * inv_ce;
        let a = l1 * cth + l2 * ce - (l2 - l1);
        let da = -l1 * s * (one - de);
        let u = se * dde + ce * de2;
        let dda = -l1 * cth - l2 * u;
        // Rod centre of mass p2 = l1 e(theta1) + lc2 e(eps): first and second derivatives.
        let p2x1 = -s * (l1 - k.lc2_lam * de);
        let p2y1 = l1 * cth + lc2 * ce * de;
        let p2x2 = -l1 * cth - lc2 * u;
        let p2y2 = -l1 * s + lc2 * (ce * dde - se * de2);
        let j = k.j0 + p.m2 * (p2x1 * p2x1 + p2y1 * p2y1) + p.izz2 * de2 + p.m3 * da * da;
        let dj = k.m2x2 * (p2x1 * p2x2 + p2y1 * p2y2) + k.izz2x2 * de * dde + k.m3x2 * da * dda;
        Reduced {
            a,
            da,
            dda,
            j,
            dj,
            dv: k.gm1 * cth + k.gm2 * p2y1,
            v: k.gm1 * s + k.gm2 * (l1 * s + lc2 * se),
        }
    }

    /// `sec eps = 1 / cos eps = 1 / sqrt(1 - (l1/l2)^2 sin^2 theta1)` from `sin theta1`: the
    /// third argument of [`SliderCrank::reduced_sin_cos_sec`].
    #[inline]
    pub fn rod_secant(&self, s: T) -> T {
        let ls = self.k.lam * s;
        T::one() / (T::one() - ls * ls).native_sqrt()
    }

    /// The time derivative of [`SliderCrank::rod_secant`] along a motion with crank speed
    /// `omega`: `(sec eps)' = lam^2 sin theta1 cos theta1 sec^3 eps omega`.
    #[inline]
    pub fn rod_secant_rate(&self, s: T, cth: T, sec_eps: T, omega: T) -> T {
        self.k.lam2 * s * cth * omega * (sec_eps * sec_eps * sec_eps)
    }

    /// [`SliderCrank::reduced`] from `sin theta1`, `cos theta1` and the secant of the rod
    /// angle ([`SliderCrank::rod_secant`]): with the secant given, every term is a polynomial
    /// in the three, so no square root and no division is needed except for `a` (which
    /// callers that do not read it do not pay for once inlined). A plant that integrates the
    /// three as states evaluates its right-hand side with one division (`1/J`) per stage.
    ///
    /// With w = cos theta1 sec eps: eps' = -lam w, eps'' = lam (1 - lam^2) sin theta1 sec^3 eps,
    /// a' = -l1 sin theta1 (1 + lam w), and the rod's centre of mass at
    /// (l1 cos theta1 + lc2 cos eps, kappa sin theta1) with kappa = l1 - lc2 lam.
    #[inline]
    pub fn reduced_sin_cos_sec(&self, s: T, cth: T, sec_eps: T) -> Reduced<T> {
        let p = &self.p;
        let k = &self.k;
        let one = T::one();
        let r = sec_eps;
        let w = cth * r;
        let (de, dde) = self.rod_rates_sec(s, cth, r);
        let g = one + k.lam * w;
        let da = -p.l1 * s * g;
        let dda = -p.l1 * cth * g + p.l1 * s * dde;
        let qx = p.l1 + k.lc2_lam2 * w;
        let p2x1 = -s * qx;
        let p2x2 = -cth * qx + k.lc2_lam * s * dde;
        let j = k.j0
            + k.m2_kap2 * cth * cth
            + p.m2 * p2x1 * p2x1
            + k.izz2_lam2 * w * w
            + p.m3 * da * da;
        let half_dj =
            p.m2 * p2x1 * p2x2 - k.m2_kap2 * s * cth + p.izz2 * de * dde + p.m3 * da * dda;
        Reduced {
            a: p.l1 * cth + p.l2 / r - (p.l2 - p.l1),
            da,
            dda,
            j,
            dj: half_dj + half_dj,
            dv: k.gv * cth,
            v: k.gv * s,
        }
    }

    /// [`SliderCrank::kinematics`] from the crank angle, its sine and cosine and the rod's
    /// secant ([`SliderCrank::rod_secant`]), as [`SliderCrank::reduced_sin_cos_sec`] does for
    /// the reduced terms (one `asin` for the rod angle, one division for `cos eps`).
    pub fn kinematics_sin_cos_sec(&self, theta1: T, s: T, cth: T, sec_eps: T) -> Kinematics<T> {
        let one = T::one();
        // |eps| < pi/2, so asin is well conditioned (|sin eps| <= l1/l2 < 1).
        let eps = (-self.k.lam * s).native_asin();
        let (de, dde) = self.rod_rates_sec(s, cth, sec_eps);
        let r = self.reduced_sin_cos_sec(s, cth, sec_eps);
        Kinematics {
            q: Vector4::new(theta1, eps - theta1, -eps, r.a),
            dq: Vector4::new(one, de - one, -de, r.da),
            ddq: Vector4::new(T::zero(), dde, -dde, r.dda),
        }
    }

    /// eps' = -lam cos theta1 sec eps and eps'' = lam (1 - lam^2) sin theta1 sec^3 eps.
    #[inline(always)]
    fn rod_rates_sec(&self, s: T, cth: T, sec_eps: T) -> (T, T) {
        let k = &self.k;
        (
            -k.lam * (cth * sec_eps),
            k.lam_1m * s * (sec_eps * sec_eps * sec_eps),
        )
    }

    /// [`SliderCrank::kinematics`] with the sine and cosine of `theta1` given (they must be
    /// those of `theta1`; see [`SliderCrank::reduced_sin_cos`]).
    pub(crate) fn kinematics_sin_cos(&self, theta1: T, s: T, cth: T) -> Kinematics<T> {
        let (l1, l2) = (self.p.l1, self.p.l2);
        let r = self.rod_angle_sin_cos(s, cth);
        // |eps| < pi/2, so asin is well conditioned (|sin eps| <= l1/l2 < 1).
        let eps = r.se.native_asin();
        let a = l1 * r.c + l2 * r.ce - (l2 - l1);
        let da = -l1 * r.s - l2 * r.se * r.de;
        let dda = -l1 * r.c - l2 * r.ce * r.de * r.de - l2 * r.se * r.dde;
        let one = T::one();
        Kinematics {
            q: Vector4::new(theta1, eps - theta1, -eps, a),
            dq: Vector4::new(one, r.de - one, -r.de, da),
            ddq: Vector4::new(T::zero(), r.dde, -r.dde, dda),
        }
    }

    /// Crank acceleration from the reduced equation
    /// `J thetadd + 1/2 J' thetad^2 + V' = F1 a' + tau_extra`
    /// (`tau_extra`: friction, load or other torques on the crank, N m).
    pub fn reduced_acceleration(&self, theta1: T, omega: T, force: T, tau_extra: T) -> T {
        let r = self.reduced(theta1);
        (force * r.da + tau_extra - c::<T>(0.5) * r.dj * omega * omega - r.dv) / r.j
    }

    /// Total energy (kinetic plus potential) in the four coordinates, J.
    pub fn energy(&self, q: &Vector4<T>, qd: &Vector4<T>) -> T {
        c::<T>(0.5) * qd.dot(&(self.mass_matrix(q) * qd)) + self.potential_energy(q)
    }

    /// Total energy from the reduced state, `1/2 J omega^2 + V`, J.
    pub fn reduced_energy(&self, theta1: T, omega: T) -> T {
        let r = self.reduced(theta1);
        c::<T>(0.5) * r.j * omega * omega + r.v
    }
}

impl<T: Real> Default for SliderCrank<T> {
    fn default() -> Self {
        Self::paper()
    }
}

#[cfg(test)]
mod tests;
