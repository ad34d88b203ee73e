//! Tests of the references: consistency with the kinematics, derivatives against central
//! differences, the branch rule and the validation.

use super::*;
use crate::model::{Params, SliderCrank};

/// Central-difference check of a reference's slider and crank derivatives over `[t0, t1]`,
/// away from the instants in `skip` (kinks of the hold phases). Tolerances are for f64 with
/// step `h`.
fn check_derivatives<R: Reference<f64>>(r: &R, mech: &SliderCrank<f64>, t0: f64, t1: f64) {
    let h = 1e-5;
    let n = 4000;
    for i in 0..=n {
        let t = t0 + (t1 - t0) * i as f64 / n as f64;
        let s = r.sample(mech, t);
        let (sp, sm) = (r.sample(mech, t + h), r.sample(mech, t - h));
        let scale_v = 1.0 + s.da.abs();
        let scale_a = 1.0 + s.dda.abs();
        assert!(
            (mech.slider_position(s.theta1) - s.a).abs() < 1e-12,
            "a at t={t}"
        );
        assert!(
            ((sp.a - sm.a) / (2.0 * h) - s.da).abs() < 1e-6 * scale_v,
            "da at t={t}"
        );
        assert!(
            ((sp.da - sm.da) / (2.0 * h) - s.dda).abs() < 1e-5 * scale_a,
            "dda at t={t}: {} vs {}",
            (sp.da - sm.da) / (2.0 * h),
            s.dda
        );
        let w_fd = (sp.theta1 - sm.theta1) / (2.0 * h);
        let al_fd = (sp.omega1 - sm.omega1) / (2.0 * h);
        assert!(
            (w_fd - s.omega1).abs() < 1e-6 * (1.0 + s.omega1.abs()),
            "omega1 at t={t}: {w_fd} vs {}",
            s.omega1
        );
        assert!(
            (al_fd - s.alpha1).abs() < 1e-3 * (1.0 + s.alpha1.abs()),
            "alpha1 at t={t}: {al_fd} vs {}",
            s.alpha1
        );
    }
}

/// The crank reference reproduces the slider reference, is continuous through whole turns
/// (one clockwise turn per period), and its speed and acceleration match central
/// differences of the angle, including across the dead centres.
#[test]
fn crank_reference_consistent_f64() {
    let mech = SliderCrank::<f64>::paper();
    let r = SineReference::<f64>::paper();
    let period = 2.0 * core::f64::consts::PI / r.omega;
    let h = 1e-5;
    let mut prev = r.sample(&mech, 0.0).theta1;
    let n = 20_000;
    for i in 1..=n {
        let t = 10.0 * i as f64 / n as f64;
        let s = r.sample(&mech, t);
        assert!(
            (mech.slider_position(s.theta1) - s.a).abs() < 1e-12,
            "t={t}"
        );
        // Continuity: the crank moves by at most max|omega| * dt per sample.
        assert!(
            (s.theta1 - prev).abs() < 4.0 * 10.0 / n as f64,
            "jump at t={t}"
        );
        prev = s.theta1;
        let (sp, sm) = (r.sample(&mech, t + h), r.sample(&mech, t - h));
        let w_fd = (sp.theta1 - sm.theta1) / (2.0 * h);
        let a_fd = (sp.omega1 - sm.omega1) / (2.0 * h);
        assert!(
            (w_fd - s.omega1).abs() < 1e-6,
            "omega at t={t}: {w_fd} vs {}",
            s.omega1
        );
        assert!(
            (a_fd - s.alpha1).abs() < 1e-3,
            "alpha at t={t}: {a_fd} vs {}",
            s.alpha1
        );
        assert!(s.omega1 < 0.0);
    }
    // One clockwise turn per period.
    let turn = r.sample(&mech, period).theta1 - r.sample(&mech, 0.0).theta1;
    assert!((turn + 2.0 * core::f64::consts::PI).abs() < 1e-9);
}

#[test]
fn crank_reference_exactly_at_dead_centre() {
    let mech = SliderCrank::<f64>::paper();
    let r = SineReference::<f64>::paper();
    // Top dead centre at omega t = pi/2, bottom at 3 pi/2.
    for (phase, theta) in [(0.5, 0.0), (1.5, -core::f64::consts::PI)] {
        let t = phase * core::f64::consts::PI / r.omega;
        let s = r.sample(&mech, t);
        assert!((s.theta1 - theta).abs() < 1e-6);
        assert!(s.omega1.is_finite() && s.omega1 < 0.0 && s.alpha1.is_finite());
    }
}

#[test]
fn crank_reference_f32() {
    let mech = SliderCrank::<f32>::paper();
    let r = SineReference::<f32>::paper();
    for i in 0..2000 {
        let t = i as f32 * 0.005;
        let s = r.sample(&mech, t);
        assert!((mech.slider_position(s.theta1) - s.a).abs() < 1e-5);
        assert!(s.omega1.is_finite() && s.alpha1.is_finite());
    }
}

#[test]
fn paper_initial_state() {
    let mech = SliderCrank::<f64>::paper();
    let r = SineReference::<f64>::paper();
    let (th, om) = r.initial_state(&mech);
    assert!(th > 0.0 && th < core::f64::consts::PI);
    assert!((mech.slider_position(th) - 0.3).abs() < 1e-14);
    let da = mech.reduced(th).da * om;
    assert!((da - 0.3 * 2.5133).abs() < 1e-12);
    assert!(om < 0.0);
}

#[test]
fn bad_reference_parameters() {
    assert_eq!(
        SineReference::new(0.3, 0.3, 0.0),
        Err(ReferenceError::NotPositive("omega"))
    );
    assert_eq!(
        SineReference::new(f64::NAN, 0.3, 1.0),
        Err(ReferenceError::NonFinite("offset"))
    );
    assert_eq!(
        SineReference::new(0.3, -0.1, 1.0),
        Err(ReferenceError::Negative("amplitude"))
    );
}

/// Derivatives of every reference type against central differences.
#[test]
fn derivatives_match_finite_differences() {
    let mech = SliderCrank::<f64>::paper();
    // The paper's (both dead centres) was checked above; a small sine inside the stroke.
    check_derivatives(
        &SineReference::new(0.3, 0.1, 1.5).unwrap(),
        &mech,
        0.0,
        10.0,
    );
    check_derivatives(
        &PointToPoint::new(0.1, 0.5, 0.5, 1.5).unwrap(),
        &mech,
        0.0,
        3.0,
    );
    check_derivatives(
        &MultiSine::new(0.3, [0.1, 0.05, 0.02], [1.0, 2.7, 6.1], [0.0, 0.4, 1.0]).unwrap(),
        &mech,
        0.0,
        8.0,
    );
    let table: [f64; 41] = core::array::from_fn(|k| 0.3 + 0.15 * (0.3 * k as f64).sin());
    let r = Sampled::new(1.0, 0.1, &table).unwrap();
    check_derivatives(&r, &mech, 1.0 + 1e-4, 5.0 - 1e-4);
}

/// The sampled spline goes through its samples, reproduces a quadratic exactly (second-order
/// derivative estimates) and is C2 across the samples.
#[test]
fn sampled_interpolates_and_is_c2() {
    let q = |t: f64| 0.2 + 0.05 * t + 0.01 * t * t;
    let table: [f64; 21] = core::array::from_fn(|k| q(0.25 * k as f64));
    let r = Sampled::new(0.0, 0.25, &table).unwrap();
    for (k, &v) in table.iter().enumerate() {
        assert_eq!(r.slider(0.25 * k as f64).0, v);
    }
    // Inside the table (outside it the reference holds at rest).
    for i in 1..500 {
        let t = 5.0 * i as f64 / 500.0;
        let (a, da, dda) = r.slider(t);
        assert!((a - q(t)).abs() < 1e-14, "t={t}");
        assert!((da - (0.05 + 0.02 * t)).abs() < 1e-12, "t={t}");
        assert!((dda - 0.02).abs() < 1e-10, "t={t}");
    }
    let wavy: [f64; 11] = core::array::from_fn(|k| 0.3 + 0.1 * (k as f64).sin());
    let r = Sampled::new(0.0, 1.0, &wavy).unwrap();
    for k in 1..10 {
        let t = k as f64;
        let (lo, hi) = (r.slider(t - 1e-9), r.slider(t + 1e-9));
        assert!(
            (lo.1 - hi.1).abs() < 1e-7 && (lo.2 - hi.2).abs() < 1e-7,
            "knot {k}"
        );
    }
    // Held at rest outside the table.
    assert_eq!(r.slider(-3.0), (wavy[0], 0.0, 0.0));
    assert_eq!(r.slider(30.0), (wavy[10], 0.0, 0.0));
    assert_eq!(r.slider(f64::NAN), (wavy[0], 0.0, 0.0));
}

/// The point-to-point move: holds, reaches the end, its peak speed, and rest at both ends.
#[test]
fn point_to_point_profile() {
    let r = PointToPoint::<f64>::new(0.1, 0.5, 1.0, 1.5).unwrap();
    assert_eq!(r.slider(0.0), (0.1, 0.0, 0.0));
    assert_eq!(r.slider(2.5), (0.5, 0.0, 0.0));
    let (a, da, dda) = r.slider(1.75);
    assert!((a - 0.3).abs() < 1e-15 && dda.abs() < 1e-12);
    assert!((da - r.peak_speed()).abs() < 1e-12);
    let near = r.slider(1.0 + 1e-6);
    assert!(near.1.abs() < 1e-9 && near.2.abs() < 1e-3);
}

/// Branch rule: a sine inside the stroke keeps the crank on the upper branch.
#[test]
fn inside_sine_stays_on_upper_branch() {
    let mech = SliderCrank::<f64>::paper();
    let r = SineReference::new(0.3, 0.1, 1.5).unwrap();
    r.validate(&mech).unwrap();
    for i in 0..5000 {
        let s = r.sample(&mech, 0.01 * i as f64);
        assert!(
            s.theta1 > 0.0 && s.theta1 < core::f64::consts::PI,
            "t={}",
            s.t
        );
    }
    // The other references too.
    let p = PointToPoint::new(0.1, 0.5, 0.0, 1.5).unwrap();
    for i in 0..300 {
        let s = p.sample(&mech, 0.01 * i as f64);
        assert!(s.theta1 > 0.0 && s.theta1 < core::f64::consts::PI);
    }
}

/// Branch rule: a sine reaching one dead centre passes through it onto the other branch and
/// back, continuously, with derivatives matching central differences through the passage.
#[test]
fn sine_reaching_one_dead_centre_passes_through() {
    let mech = SliderCrank::<f64>::paper();
    let pi = core::f64::consts::PI;
    for (offset, top) in [(0.45, true), (0.15, false)] {
        let r = SineReference::new(offset, 0.15, 2.0).unwrap();
        r.validate(&mech).unwrap();
        assert!(!r.is_full_stroke(&mech));
        let mut prev = r.sample(&mech, 0.0).theta1;
        let (mut below, mut above) = (false, false);
        for i in 1..=20_000 {
            let t = 8.0 * i as f64 / 20_000.0;
            let s = r.sample(&mech, t);
            assert!((s.theta1 - prev).abs() < 2e-3, "jump at t={t} ({offset})");
            prev = s.theta1;
            if top {
                below |= s.theta1 < -0.1;
                above |= s.theta1 > 0.1;
                assert!(s.theta1.abs() < pi);
            } else {
                below |= s.theta1 < pi - 0.1;
                above |= s.theta1 > pi + 0.1;
                assert!(s.theta1 > 0.0 && s.theta1 < 2.0 * pi);
            }
        }
        assert!(below && above, "the crank visits both sides ({offset})");
        // Exactly at a passage (the dead-centre limit of the speed), either direction.
        let first = if top { 0.5 * pi } else { 1.5 * pi };
        for j in 0..3 {
            let tp = (first + 2.0 * pi * j as f64) / r.omega;
            let s = r.sample(&mech, tp);
            let near = r.sample(&mech, tp + 1e-4);
            assert!(
                (s.omega1 - near.omega1).abs() < 1e-2 * near.omega1.abs(),
                "passage {j} ({offset}): {} vs {}",
                s.omega1,
                near.omega1
            );
            assert!(s.alpha1.is_finite());
        }
        check_derivatives(&r, &mech, 0.0, 8.0);
    }
}

/// Validation against the mechanism: leaving the stroke names the reference; the paper's sine
/// does not fit a crank of 0.2 m; only the sine may reach a dead centre.
#[test]
fn validation_against_the_stroke() {
    let paper = SliderCrank::<f64>::paper();
    let mut p = Params::paper();
    p.l1 = 0.2;
    let short = SliderCrank::new(p).unwrap();
    let sine = SineReference::<f64>::paper();
    assert!(sine.validate(&paper).is_ok());
    let e = sine.validate(&short).unwrap_err();
    assert!(
        matches!(
            e,
            ReferenceError::LeavesStroke {
                reference: "sine",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with("sine reference leaves the stroke"),
        "{e}"
    );
    let p2p = PointToPoint::new(0.1, 0.7, 0.0, 1.0).unwrap();
    assert_eq!(
        p2p.validate(&paper).unwrap_err().argument(),
        "point_to_point"
    );
    let p2p = PointToPoint::new(0.0, 0.5, 0.0, 1.0).unwrap();
    assert_eq!(
        p2p.validate(&paper),
        Err(ReferenceError::ReachesDeadCentre("point_to_point"))
    );
    let ms = MultiSine::new(0.3, [0.2, 0.15], [1.0, 2.0], [0.0, 0.0]).unwrap();
    assert_eq!(ms.validate(&paper).unwrap_err().argument(), "multi_sine");
    let table = [0.3, 0.4, 0.61];
    let s = Sampled::new(0.0, 0.1, &table).unwrap();
    assert_eq!(s.validate(&paper).unwrap_err().argument(), "sampled");
    assert_eq!(
        Sampled::new(0.0, 0.1, &[0.3]),
        Err(ReferenceError::TooShort("values"))
    );
    assert_eq!(
        Sampled::new(0.0, 0.0, &[0.3, 0.3]),
        Err(ReferenceError::NotPositive("dt"))
    );
    assert_eq!(
        PointToPoint::new(0.1, 0.2, 0.0, 0.0),
        Err(ReferenceError::NotPositive("duration"))
    );
    assert_eq!(
        MultiSine::new(0.3, [0.1], [-1.0], [0.0]),
        Err(ReferenceError::NotPositive("omegas"))
    );
}

/// f32: every reference stays finite and consistent with the kinematics.
#[test]
fn references_f32() {
    let mech = SliderCrank::<f32>::paper();
    let p2p = PointToPoint::<f32>::new(0.1, 0.5, 0.0, 1.5).unwrap();
    let ms = MultiSine::<f32, 2>::new(0.3, [0.1, 0.05], [1.0, 3.0], [0.0, 0.5]).unwrap();
    let table = [0.2f32, 0.25, 0.3, 0.35, 0.3];
    let sm = Sampled::new(0.0f32, 0.5, &table).unwrap();
    let top = SineReference::<f32>::new(0.45, 0.15, 2.0).unwrap();
    for i in 0..2000 {
        let t = i as f32 * 0.005;
        for s in [
            p2p.sample(&mech, t),
            ms.sample(&mech, t),
            sm.sample(&mech, t),
            top.sample(&mech, t),
        ] {
            assert!((mech.slider_position(s.theta1) - s.a).abs() < 2e-5, "t={t}");
            assert!(s.omega1.is_finite() && s.alpha1.is_finite());
        }
    }
}

#[test]
fn an_overflowing_acceleration_amplitude_is_refused() {
    // 1e-100 m at 1e205 rad/s: amplitude * omega^2 = 1e310 overflows f64, so the sample at
    // t = 0 would be -inf * sin(0) = NaN.
    assert_eq!(
        SineReference::new(0.0_f64, 1e-100, 1e205).map(|_| ()),
        Err(ReferenceError::AccelerationOverflows("omega"))
    );
    assert!(SineReference::new(0.0_f64, 1e-100, 1e200).is_ok());
    assert_eq!(
        MultiSine::<f64, 1>::new(0.0, [1.0], [1e160], [0.0]).map(|_| ()),
        Err(ReferenceError::AccelerationOverflows("omegas"))
    );
    let e = ReferenceError::AccelerationOverflows("omega");
    assert_eq!(e.argument(), "omega");
}
