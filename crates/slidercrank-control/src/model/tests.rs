//! Invariant checks of the model, run in f64 and f32.

use super::*;
use nalgebra::Vector4;

/// Small deterministic generator (tests only): uniform in [lo, hi).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn vec4<T: Real>(&mut self, lo: f64, hi: f64) -> Vector4<T> {
        Vector4::new(
            c(self.next(lo, hi)),
            c(self.next(lo, hi)),
            c(self.next(lo, hi)),
            c(self.next(lo, hi)),
        )
    }
}

fn heavy<T: Real>() -> SliderCrank<T> {
    // Unequal parameters and gravity on, so that no term hides behind a symmetry.
    let mut p = Params::<T>::paper();
    p.m1 = c(1.3);
    p.m2 = c(0.7);
    p.m3 = c(2.1);
    p.izz3 = c(0.05);
    p.gravity = c(9.81);
    SliderCrank::new(p).unwrap()
}

fn mass_matrix_spd<T: Real>(tol: f64) {
    let mech = heavy::<T>();
    let mut rng = Lcg(1);
    for _ in 0..200 {
        let q = rng.vec4::<T>(-7.0, 7.0);
        let d = mech.mass_matrix(&q);
        assert!((d - d.transpose()).norm() <= c(tol));
        assert!(d.cholesky().is_some(), "D not positive definite at {q:?}");
        for j in 0..3 {
            assert_eq!(d[(3, j)], T::zero());
            assert_eq!(d[(j, 3)], T::zero());
        }
        assert_eq!(d[(3, 3)], mech.params().m3);
    }
}

#[test]
fn mass_matrix_spd_f64() {
    mass_matrix_spd::<f64>(0.0);
}
#[test]
fn mass_matrix_spd_f32() {
    mass_matrix_spd::<f32>(0.0);
}

/// dD/dt (by central differences of D along qd) minus 2C is skew-symmetric, and C qd matches
/// the Christoffel form computed independently by differentiating D numerically.
fn skew_symmetry<T: Real>(h: f64, tol: f64) {
    let mech = heavy::<T>();
    let mut rng = Lcg(2);
    for _ in 0..100 {
        let q = rng.vec4::<T>(-4.0, 4.0);
        let qd = rng.vec4::<T>(-3.0, 3.0);
        let hh: T = c(h);
        let ddot =
            (mech.mass_matrix(&(q + qd * hh)) - mech.mass_matrix(&(q - qd * hh))) / (hh + hh);
        let n = ddot - mech.coriolis(&q, &qd) * c::<T>(2.0);
        let skew_err = (n + n.transpose()).norm();
        assert!(skew_err <= c(tol), "dD/dt - 2C not skew: {skew_err:?}");
        // Independent Christoffel: (C qd)_k = sum_ij (d_i D_kj - 1/2 d_k D_ij) qd_i qd_j.
        let mut dd = [Matrix4::<T>::zeros(); 4];
        for (i, ddi) in dd.iter_mut().enumerate() {
            let mut e = Vector4::<T>::zeros();
            e[i] = hh;
            *ddi = (mech.mass_matrix(&(q + e)) - mech.mass_matrix(&(q - e))) / (hh + hh);
        }
        let cqd = mech.coriolis(&q, &qd) * qd;
        for k in 0..4 {
            let mut v = T::zero();
            for i in 0..4 {
                for j in 0..4 {
                    v += (dd[i][(k, j)] - c::<T>(0.5) * dd[k][(i, j)]) * qd[i] * qd[j];
                }
            }
            assert!(
                (v - cqd[k]).abs() <= c(tol),
                "C qd row {k}: {v:?} vs {:?}",
                cqd[k]
            );
        }
    }
}

#[test]
fn skew_symmetry_f64() {
    skew_symmetry::<f64>(1e-5, 1e-8);
}
#[test]
fn skew_symmetry_f32() {
    skew_symmetry::<f32>(1e-2, 2e-3);
}

/// The gravity vector is the gradient of the potential energy.
fn gravity_is_gradient<T: Real>(h: f64, tol: f64) {
    let mech = heavy::<T>();
    let mut rng = Lcg(3);
    for _ in 0..50 {
        let q = rng.vec4::<T>(-4.0, 4.0);
        let g = mech.gravity_vector(&q);
        for i in 0..4 {
            let mut e = Vector4::<T>::zeros();
            e[i] = c(h);
            let fd = (mech.potential_energy(&(q + e)) - mech.potential_energy(&(q - e)))
                / c::<T>(2.0 * h);
            assert!((fd - g[i]).abs() <= c(tol), "g[{i}]");
        }
    }
}

#[test]
fn gravity_is_gradient_f64() {
    gravity_is_gradient::<f64>(1e-5, 1e-8);
}
#[test]
fn gravity_is_gradient_f32() {
    gravity_is_gradient::<f32>(1e-2, 2e-2);
}

/// Kinematics: constraints hold, dq and ddq are the derivatives of q (central differences),
/// A dq = 0, and A ddq + dA/dt(dq) dq = 0 (the constraint acceleration for thetad = 1).
fn kinematics_consistent<T: Real>(h: f64, tol_fd: f64, tol: f64) {
    let mech = heavy::<T>();
    let mut rng = Lcg(4);
    for _ in 0..200 {
        let th: T = c(rng.next(-10.0, 10.0));
        let k = mech.kinematics(th);
        assert!(mech.constraints(&k.q).norm() <= c(tol));
        let a = mech.constraint_jacobian(&k.q);
        assert!((a * k.dq).norm() <= c(tol));
        assert!((a * k.ddq + mech.constraint_bias(&k.q, &k.dq)).norm() <= c(tol));
        let hh: T = c(h);
        let kp = mech.kinematics(th + hh);
        let km = mech.kinematics(th - hh);
        assert!(((kp.q - km.q) / (hh + hh) - k.dq).norm() <= c(tol_fd));
        assert!(((kp.dq - km.dq) / (hh + hh) - k.ddq).norm() <= c(tol_fd));
        assert!((mech.slider_position(th) - k.q[3]).abs() <= c(tol));
        // Slider stays within the stroke, rod angle within asin(l1/l2).
        assert!(k.q[3] >= c(-1e-6) && k.q[3] <= mech.stroke() + c(1e-6));
    }
}

#[test]
fn kinematics_consistent_f64() {
    kinematics_consistent::<f64>(1e-5, 1e-8, 1e-13);
}
#[test]
fn kinematics_consistent_f32() {
    kinematics_consistent::<f32>(1e-2, 1e-2, 1e-5);
}

/// The crank angle recovered from the slider position on the right branch, including exactly
/// at and very near the dead centres.
fn theta_from_slider_roundtrip<T: Real>(tol: f64) {
    let mech = SliderCrank::<T>::paper();
    let pi = core::f64::consts::PI;
    for i in 0..=1000 {
        let th = pi * (i as f64) / 1000.0;
        for (theta, upper) in [(th, true), (-th, false)] {
            let a = mech.slider_position(c(theta));
            let back = mech.theta_from_slider(a, upper).unwrap();
            // Compare slider positions (the angle itself is ill-conditioned at dead centres).
            assert!((mech.slider_position(back) - a).abs() <= c(tol));
            if upper {
                assert!(back >= T::zero() && back <= T::pi());
            } else {
                assert!(back <= T::zero() && back >= -T::pi());
            }
        }
    }
    assert!((mech.theta_from_slider(mech.stroke(), true).unwrap()).abs() <= c(tol));
    assert!((mech.theta_from_slider(T::zero(), true).unwrap() - T::pi()).abs() <= c(tol));
    assert_eq!(
        mech.theta_from_slider(c(-1e-3), true),
        Err(ModelError::OutOfStroke)
    );
    assert_eq!(
        mech.theta_from_slider(mech.stroke() + c(1e-3), false),
        Err(ModelError::OutOfStroke)
    );
    assert_eq!(
        mech.theta_from_slider(c::<T>(f64::NAN), true),
        Err(ModelError::NonFinite("a"))
    );
}

#[test]
fn theta_from_slider_f64() {
    theta_from_slider_roundtrip::<f64>(1e-14);
    // Angle accuracy away from the dead centres.
    let mech = SliderCrank::<f64>::paper();
    let a = mech.slider_position(1.234);
    assert!((mech.theta_from_slider(a, true).unwrap() - 1.234).abs() < 1e-13);
    // Given the distance to the top dead centre exactly, the angle keeps full relative
    // accuracy where acos would lose half the digits: 2 l1 - a = l1 th^2 (1 + l1/l2)/2 + O(th^4).
    let th = 1e-7;
    let to_top = 0.3 * th * th * (1.0 + 0.3 / 0.5) / 2.0;
    let back = mech.theta_from_slider_parts(0.6 - to_top, to_top, true);
    assert!((back - th).abs() < 1e-20);
    // The sine and cosine of the same construction, on both branches and at the dead centres.
    let (b2, s, co) = mech.theta_from_slider_parts_sin_cos(0.6 - to_top, to_top, true);
    assert_eq!(b2, back);
    assert!((s - th.sin()).abs() < 1e-20 && (co - th.cos()).abs() < 1e-15);
    for k in 0..=400 {
        let theta = -std::f64::consts::PI + k as f64 * std::f64::consts::PI / 200.0;
        let upper = theta >= 0.0;
        let a = mech.slider_position(theta);
        let to_top = mech.stroke() - a;
        let (t1, s1, c1) = mech.theta_from_slider_parts_sin_cos(a, to_top, upper);
        assert_eq!(t1, mech.theta_from_slider_parts(a, to_top, upper));
        assert!((s1 - t1.sin()).abs() < 1e-15, "sin at {theta}");
        assert!((c1 - t1.cos()).abs() < 1e-15, "cos at {theta}");
    }
}
#[test]
fn theta_from_slider_f32() {
    theta_from_slider_roundtrip::<f32>(2e-6);
}

/// J = Jc^T D Jc, J' = dJ/dtheta, V' = dV/dtheta, a' from the reduced terms.
fn reduced_terms<T: Real>(h: f64, tol: f64, tol_fd: f64, tol_rt: f64) {
    let mech = heavy::<T>();
    let mut rng = Lcg(5);
    for _ in 0..200 {
        let th: T = c(rng.next(-10.0, 10.0));
        let k = mech.kinematics(th);
        let r = mech.reduced(th);
        let jd = k.dq.dot(&(mech.mass_matrix(&k.q) * k.dq));
        assert!((jd - r.j).abs() <= c::<T>(tol) * r.j);
        assert!((r.da - k.dq[3]).abs() <= c(tol));
        assert!((r.dda - k.ddq[3]).abs() <= c(tol));
        let hh: T = c(h);
        let (rp, rm) = (mech.reduced(th + hh), mech.reduced(th - hh));
        assert!(((rp.j - rm.j) / (hh + hh) - r.dj).abs() <= c(tol_fd));
        let vp = mech.potential_energy(&mech.kinematics(th + hh).q);
        let vm = mech.potential_energy(&mech.kinematics(th - hh).q);
        assert!(((vp - vm) / (hh + hh) - r.dv).abs() <= c(tol_fd * 10.0));
        let v = mech.potential_energy(&k.q);
        assert!((r.v - v).abs() <= c::<T>(tol) * (T::one() + v.abs()));
        // The sin/cos entry points agree with the angle ones.
        let (s, co) = th.native_sin_cos();
        assert_eq!(mech.reduced_sin_cos(s, co), r);
        assert_eq!(mech.kinematics_sin_cos(th, s, co), k);
        // The polynomial form with the rod's secant carried along agrees to round-off.
        let sec = mech.rod_secant(s);
        let rs = mech.reduced_sin_cos_sec(s, co, sec);
        let close = |x: T, y: T, scale: T| (x - y).abs() <= c::<T>(tol_rt) * scale;
        assert!(close(rs.a, r.a, T::one()), "a at {th}");
        assert!(close(rs.da, r.da, T::one()), "da at {th}");
        assert!(close(rs.dda, r.dda, T::one()), "dda at {th}");
        assert!(close(rs.j, r.j, r.j), "j at {th}");
        assert!(close(rs.dj, r.dj, r.j), "dj at {th}");
        assert!(close(rs.dv, r.dv, T::one() + r.dv.abs()), "dv at {th}");
        assert!(close(rs.v, r.v, T::one() + r.v.abs()), "v at {th}");
        // sec eps = 1 / cos(rod angle), and its rate is the derivative along theta1.
        let ks = mech.kinematics_sin_cos_sec(th, s, co, sec);
        for i in 0..4 {
            let scale = T::one() + k.q[i].abs();
            assert!(close(ks.q[i], k.q[i], scale), "q[{i}] at {th}");
            assert!(close(ks.dq[i], k.dq[i], T::one()), "dq[{i}] at {th}");
            assert!(close(ks.ddq[i], k.ddq[i], T::one()), "ddq[{i}] at {th}");
        }
        let eps = k.q[0] + k.q[1];
        assert!(close(sec * eps.cos(), T::one(), T::one()));
        let omega: T = c(1.7);
        let (sp, _) = (th + hh).sin_cos();
        let (sm, _) = (th - hh).sin_cos();
        let fd = (mech.rod_secant(sp) - mech.rod_secant(sm)) / (hh + hh) * omega;
        assert!((fd - mech.rod_secant_rate(s, co, sec, omega)).abs() <= c(tol_fd));
    }
}

#[test]
fn reduced_terms_f64() {
    reduced_terms::<f64>(1e-5, 1e-13, 1e-8, 1e-14);
}
#[test]
fn reduced_terms_f32() {
    reduced_terms::<f32>(1e-2, 1e-5, 1e-2, 2e-6);
}

/// On the constraint manifold the KKT accelerations equal Jc thetadd + dJc/dtheta thetad^2, with
/// thetadd from the reduced equation; the multipliers make the constraint forces do no work.
fn kkt_matches_reduced<T: Real>(tol: f64) {
    let mech = heavy::<T>();
    let mut rng = Lcg(6);
    for _ in 0..300 {
        let th: T = c(rng.next(-10.0, 10.0));
        let om: T = c(rng.next(-6.0, 6.0));
        let f: T = c(rng.next(-50.0, 50.0));
        let k = mech.kinematics(th);
        let qd = k.dq * om;
        let tau = Vector4::new(T::zero(), T::zero(), T::zero(), f);
        let sol = mech.forward_dynamics_kkt(&k.q, &qd, &tau).unwrap();
        let thdd = mech.reduced_acceleration(th, om, f, T::zero());
        let expect = k.dq * thdd + k.ddq * om * om;
        let scale = T::one() + expect.norm();
        assert!(
            (sol.qdd - expect).norm() <= c::<T>(tol) * scale,
            "KKT {:?} vs reduced {:?}",
            sol.qdd,
            expect
        );
        // Constraint forces A^T lambda are orthogonal to admissible velocities.
        let a = mech.constraint_jacobian(&k.q);
        let work = (a.transpose() * sol.lambda).dot(&qd);
        assert!(work.abs() <= c::<T>(tol * 100.0) * (T::one() + sol.lambda.norm()));
    }
}

#[test]
fn kkt_matches_reduced_f64() {
    kkt_matches_reduced::<f64>(1e-9);
}
#[test]
fn kkt_matches_reduced_f32() {
    kkt_matches_reduced::<f32>(2e-3);
}

#[test]
fn energy_forms_agree() {
    let mech = heavy::<f64>();
    let mut rng = Lcg(7);
    for _ in 0..100 {
        let th = rng.next(-10.0, 10.0);
        let om = rng.next(-6.0, 6.0);
        let (q, qd) = mech.state_from_reduced(th, om);
        let e4 = mech.energy(&q, &qd);
        let e1 = mech.reduced_energy(th, om);
        assert!((e4 - e1).abs() <= 1e-12 * (1.0 + e1.abs()));
    }
}

/// The unconstrained (paper-literal) dynamics solve D qdd = tau - C qd - g.
#[test]
fn unconstrained_dynamics_solves_eq1() {
    let mech = heavy::<f64>();
    let mut rng = Lcg(8);
    for _ in 0..50 {
        let q = rng.vec4::<f64>(-4.0, 4.0);
        let qd = rng.vec4::<f64>(-3.0, 3.0);
        let tau = rng.vec4::<f64>(-10.0, 10.0);
        let qdd = mech.unconstrained_dynamics(&q, &qd, &tau).unwrap();
        let res =
            mech.mass_matrix(&q) * qdd + mech.coriolis(&q, &qd) * qd + mech.gravity_vector(&q)
                - tau;
        assert!(res.norm() < 1e-11);
    }
}

#[test]
fn params_validation() {
    let ok = Params::<f64>::paper();
    assert!(SliderCrank::new(ok).is_ok());
    let mut p = ok;
    p.m2 = -1.0;
    assert_eq!(SliderCrank::new(p), Err(ModelError::NotPositive("m2")));
    let mut p = ok;
    p.l2 = 0.3;
    assert_eq!(SliderCrank::new(p), Err(ModelError::RodNotLongerThanCrank));
    let mut p = ok;
    p.izz1 = f64::NAN;
    assert_eq!(SliderCrank::new(p), Err(ModelError::NonFinite("izz1")));
    let mut p = ok;
    p.lc2 = -0.1;
    assert_eq!(SliderCrank::new(p), Err(ModelError::Negative("lc2")));
    assert_eq!(ModelError::NotPositive("m2").argument(), Some("m2"));
}

#[test]
fn paper_defaults_and_stroke() {
    let mech = SliderCrank::<f64>::paper();
    assert_eq!(mech.stroke(), 0.6);
    assert!((mech.slider_position(0.0) - 0.6).abs() < 1e-15);
    assert!(mech.slider_position(core::f64::consts::PI).abs() < 1e-15);
    // a' vanishes at both dead centres.
    assert!(mech.reduced(0.0).da.abs() < 1e-15);
    assert!(mech.reduced(core::f64::consts::PI).da.abs() < 1e-15);
}

/// `forward_dynamics` accepts coordinates on the constraints (to rounding) and rejects any
/// that are off by more than the documented tolerance, in both precisions.
#[test]
fn forward_dynamics_checks_the_constraint_residual() {
    fn case<T: crate::Real>(step: f64) {
        let mech = SliderCrank::<T>::paper();
        let tau = Vector4::new(T::zero(), T::zero(), T::zero(), crate::c(3.0));
        for k in 0..50 {
            let kin = mech.kinematics(crate::c(-3.0 + step * k as f64));
            assert!(mech.forward_dynamics(&kin.q, &kin.dq, &tau).is_ok());
            for i in 0..4 {
                let mut off = kin.q;
                off[i] += mech.constraint_tolerance() * crate::c(4.0);
                assert_eq!(
                    mech.forward_dynamics(&off, &kin.dq, &tau),
                    Err(ModelError::OffConstraint),
                    "coordinate {i}"
                );
            }
        }
        let mut nan = mech.kinematics(T::one()).q;
        nan[2] = T::zero() / T::zero();
        assert_eq!(
            mech.forward_dynamics(&nan, &Vector4::zeros(), &tau),
            Err(ModelError::NonFinite("q"))
        );
        assert_eq!(ModelError::OffConstraint.argument(), Some("q"));
    }
    case::<f64>(0.123);
    case::<f32>(0.123);
}
