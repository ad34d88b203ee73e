use super::*;

#[test]
fn gaussian_moments() {
    let mut g = Gaussian::new(42);
    let n = 200_000;
    let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
    for _ in 0..n {
        let z = g.sample();
        s1 += z;
        s2 += z * z;
        s4 += z * z * z * z;
    }
    let nf = n as f64;
    let mean = s1 / nf;
    let var = s2 / nf - mean * mean;
    assert!(mean.abs() < 0.01, "mean {mean}");
    assert!((var - 1.0).abs() < 0.015, "var {var}");
    assert!((s4 / nf - 3.0).abs() < 0.08, "kurtosis {}", s4 / nf);
    // Same seed, same stream.
    let (mut a, mut b) = (Gaussian::new(7), Gaussian::new(7));
    for _ in 0..10 {
        assert_eq!(a.sample().to_bits(), b.sample().to_bits());
    }
}

#[test]
fn quantize_rounds_to_resolution() {
    assert_eq!(quantize(0.123_456, 0.0), 0.123_456);
    assert!((quantize(0.123_456, 1e-3) - 0.123).abs() < 1e-15);
    assert!((quantize(-0.1236, 1e-3) + 0.124).abs() < 1e-15);
}

#[test]
fn config_errors_name_the_setting() {
    let mut c = ClosedLoopConfig::paper();
    c.dt = 0.0;
    assert_eq!(
        c.validate(),
        Err(ClosedLoopError::Setting("dt", "must be > 0"))
    );
    let mut c = ClosedLoopConfig::paper();
    c.noise_std[3] = f64::NAN;
    assert_eq!(
        c.validate(),
        Err(ClosedLoopError::Setting("noise_std", "must be finite"))
    );
    let mut c = ClosedLoopConfig::paper();
    c.force_limit = Some(-1.0);
    assert_eq!(
        c.validate(),
        Err(ClosedLoopError::Setting("force_limit", "must be > 0"))
    );
    let mut c = ClosedLoopConfig::paper();
    c.t_final = 1e-5;
    assert_eq!(c.validate(), Err(ClosedLoopError::OutOfRange("t_final")));
    assert!(ClosedLoopConfig::paper().validate().is_ok());
    assert_eq!(ClosedLoopConfig::paper().steps(), 10_000);
}
