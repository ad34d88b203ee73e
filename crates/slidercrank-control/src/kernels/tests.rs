//! Accuracy of the f32 kernels against the f64 functions of `std`, on dense grids over the
//! ranges the controllers use (and the special values).
use super::*;

/// Largest |kernel(x) - f64 reference(x)| over `xs`, as (error, worst x).
fn max_abs_err(
    xs: impl Iterator<Item = f32>,
    k: impl Fn(f32) -> f32,
    r: impl Fn(f64) -> f64,
) -> (f64, f32) {
    xs.map(|x| ((f64::from(k(x)) - r(f64::from(x))).abs(), x))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

/// Largest error in ulps of the reference (ulp of the f32 nearest to it).
fn max_ulp_err(
    xs: impl Iterator<Item = f32>,
    k: impl Fn(f32) -> f32,
    r: impl Fn(f64) -> f64,
) -> (f64, f32) {
    xs.map(|x| {
        let want = r(f64::from(x));
        let w32 = want as f32;
        let ulp = f64::from(f32::from_bits(w32.abs().to_bits() + 1) - w32.abs());
        ((f64::from(k(x)) - want).abs() / ulp, x)
    })
    .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

fn grid(lo: f32, hi: f32, n: usize) -> impl Iterator<Item = f32> {
    (0..=n).map(move |i| lo + (hi - lo) * (i as f32 / n as f32))
}

#[test]
fn sin_cos_within_2e7_over_8192_rad() {
    // 4 million points over [-8192, 8192] rad (spacing 4e-3) plus a fine grid near 0.
    let xs = || grid(-8192.0, 8192.0, 4_000_000).chain(grid(-4.0, 4.0, 400_000));
    let (es, xs_) = max_abs_err(xs(), sin, f64::sin);
    let (ec, xc) = max_abs_err(xs(), cos, f64::cos);
    assert!(es < 2e-7, "sin: {es:e} at {xs_}");
    assert!(ec < 2e-7, "cos: {ec:e} at {xc}");
    // Relative accuracy near the zeros at small arguments (where absolute error hides it).
    let (eu, xu) = max_ulp_err(
        grid(-0.78, 0.78, 200_000).filter(|x| *x != 0.0),
        sin,
        f64::sin,
    );
    assert!(eu < 2.0, "sin near 0: {eu} ulp at {xu}");
}

#[test]
fn sin_cos_bounded_and_nan_outside_range() {
    for x in [1e4f32, -3e5, 6.1e6, 1e7, -1e20, 3.4e38, f32::MAX, -f32::MAX] {
        let (s, c) = sin_cos(x);
        assert!(
            s.is_finite() && c.is_finite() && s.abs() <= 1.0 && c.abs() <= 1.0,
            "{x}: {s} {c}"
        );
    }
    for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let (s, c) = sin_cos(x);
        assert!(s.is_nan() && c.is_nan(), "{x}: {s} {c}");
    }
    assert_eq!(sin(0.0), 0.0);
    assert_eq!(cos(0.0), 1.0);
}

#[test]
fn asin_within_3_ulp() {
    let (e, x) = max_ulp_err(
        grid(-1.0, 1.0, 2_000_000).filter(|x| *x != 0.0),
        asin,
        f64::asin,
    );
    assert!(e < 3.0, "asin: {e} ulp at {x}");
    assert_eq!(asin(1.0), core::f32::consts::FRAC_PI_2);
    assert_eq!(asin(-0.0).to_bits(), (-0.0f32).to_bits());
    for x in [1.000_001f32, -1.5, f32::INFINITY, f32::NAN] {
        assert!(asin(x).is_nan(), "{x}");
    }
}

#[test]
fn sqrt_within_2_ulp_over_all_exponents() {
    // Every 1021st positive bit pattern: all exponents, subnormals included.
    let xs = (1u32..0x7f80_0000).step_by(1021).map(f32::from_bits);
    let (e, x) = max_ulp_err(xs, sqrt, f64::sqrt);
    assert!(e < 2.0, "sqrt: {e} ulp at {x:e}");
    assert_eq!(sqrt(4.0), 2.0);
    assert_eq!(sqrt(0.0).to_bits(), 0);
    assert_eq!(sqrt(-0.0).to_bits(), (-0.0f32).to_bits());
    assert_eq!(sqrt(f32::INFINITY), f32::INFINITY);
    assert!(sqrt(-1.0).is_nan() && sqrt(f32::NAN).is_nan() && sqrt(f32::NEG_INFINITY).is_nan());
}
