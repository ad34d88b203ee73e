use super::*;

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
        Err(ModelError::NotPositive("omega"))
    );
    assert_eq!(
        SineReference::new(f64::NAN, 0.3, 1.0),
        Err(ModelError::NonFinite("offset"))
    );
    assert_eq!(
        SineReference::new(0.3, -0.1, 1.0),
        Err(ModelError::Negative("amplitude"))
    );
}
