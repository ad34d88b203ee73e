//! Single-precision kernels for `sin`, `cos`, `asin` and `sqrt` that compute in `f32` only.
//!
//! Why not `libm` (what `RealField` calls for `f32` in this `no_std` crate): its `sinf`,
//! `cosf` and `asinf` evaluate their polynomials and range reduction in `f64` (fdlibm's
//! `k_sinf`/`k_cosf` and `asinf` take `f64` arguments), and `sqrtf` is a bit-by-bit integer
//! loop. On a Cortex-M4F, whose FPU is single precision only, that is software double
//! arithmetic (`__aeabi_dmul`, `__aeabi_dadd`, ...): about half of an f32 controller step.
//! `micromath` computes in `f32` but approximates (errors near 1e-3), and stable `core` has no
//! `f32::sqrt`. So these are written here: Cephes' single-precision polynomials (`sinf.c`,
//! `asinf.c`, coefficients as published) with a Cody-Waite reduction, straight-line code with
//! selects instead of branches (a step's instruction count does not depend on the data).
//!
//! Accuracy, tested in `tests.rs` of this module against the `f64` functions on dense grids:
//!
//! | kernel | range | max error |
//! |---|---|---|
//! | [`sin_cos`], [`sin`], [`cos`] | `\|x\| <= 8192` rad | 2e-7 absolute (about 2 ulp of 1) |
//! | [`asin`] | `[-1, 1]` | 3 ulp relative |
//! | [`sqrt`] | every positive normal `f32` | 2 ulp relative |
//!
//! Outside `|x| <= 8192` rad `sin`/`cos` lose accuracy gradually (the reduction is exact only
//! there) but stay finite and within `[-1, 1]` for every finite input. NaN and infinities give
//! NaN; `asin` of `|x| > 1` and `sqrt` of `x < 0` give NaN; `sqrt(±0) = ±0`,
//! `sqrt(+inf) = +inf`, and subnormal inputs are handled.

/// `pi/2` split in three: `P1` has 8 significant bits, so `n * P1` is exact for `|n| < 2^16`.
const P1: f32 = 1.570_312_5;
const P2: f32 = 4.837_513e-4;
const P3: f32 = 7.549_79e-8;
const TWO_OVER_PI: f32 = core::f32::consts::FRAC_2_PI;
/// Adding then subtracting `1.5 * 2^23` rounds a float of magnitude below `2^22` to an
/// integer, which is then held in the low mantissa bits of the sum.
const SHIFT: f32 = 12_582_912.0;
/// Bound on the reduced argument (pi/4 plus rounding, with room): only reached beyond the
/// reduction's range.
const R_MAX: f32 = 0.8;

/// `|x|` by the bit pattern (`f32::abs` is in `core` only from Rust 1.85).
#[inline(always)]
fn abs(x: f32) -> f32 {
    f32::from_bits(x.to_bits() & 0x7fff_ffff)
}

/// `|x|` with the sign of `s`.
#[inline(always)]
fn copysign(x: f32, s: f32) -> f32 {
    f32::from_bits((x.to_bits() & 0x7fff_ffff) | (s.to_bits() & 0x8000_0000))
}

/// `(sin x, cos x)` in single precision (see the module docs for range and accuracy).
///
/// ```
/// let (s, c) = slidercrank_control::kernels::sin_cos(1.0);
/// assert!((s - 1.0f64.sin() as f32).abs() < 2e-7 && (c - 1.0f64.cos() as f32).abs() < 2e-7);
/// ```
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    // n = round(x 2/pi); r = x - n pi/2 in [-pi/4, pi/4] (Cody-Waite, three parts).
    let t = x * TWO_OVER_PI + SHIFT;
    let quadrant = t.to_bits() & 3;
    let n = t - SHIFT;
    let r = ((x - n * P1) - n * P2) - n * P3;
    // Beyond |x| ~ 6e6 the rounding trick no longer gives an integer: keep r (and so the
    // polynomials) bounded; the result is then only "some value in [-1, 1]". NaN stays NaN.
    let r = if abs(r) > R_MAX {
        copysign(R_MAX, r)
    } else {
        r
    };
    let z = r * r;
    // Cephes sinf.c / cosf.c minimax polynomials on [-pi/4, pi/4].
    let sr = r + r * z * ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1);
    let cr = 1.0 - 0.5 * z + z * z * ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2);
    // sin(r + n pi/2), cos(r + n pi/2) by quadrant, with selects.
    let swap = quadrant & 1 != 0;
    let (s, c) = if swap { (cr, sr) } else { (sr, cr) };
    let s = if quadrant & 2 != 0 { -s } else { s };
    let c = if (quadrant + 1) & 2 != 0 { -c } else { c };
    (s, c)
}

/// `sin x` in single precision (see [`sin_cos`]).
#[inline]
pub fn sin(x: f32) -> f32 {
    sin_cos(x).0
}

/// `cos x` in single precision (see [`sin_cos`]).
#[inline]
pub fn cos(x: f32) -> f32 {
    sin_cos(x).1
}

/// `sqrt x` in single precision: an initial estimate of `1/sqrt x` from the bit pattern, three
/// Newton steps, then `x / sqrt x` with one correction (within 2 ulp; see the module docs for
/// special values).
///
/// ```
/// assert_eq!(slidercrank_control::kernels::sqrt(4.0), 2.0);
/// ```
#[inline]
pub fn sqrt(x: f32) -> f32 {
    // Subnormals: scale by 2^24 (sqrt by 2^12) so that the estimate below sees a normal.
    let tiny = x < f32::MIN_POSITIVE;
    let xs = if tiny { x * 16_777_216.0 } else { x };
    // 1/sqrt estimate (relative error < 3.5e-2), Newton y <- y (3 - x y^2) / 2 three times
    // (error squares each time: < 1e-7 after three).
    let mut y = f32::from_bits(0x5f37_5a86_u32.wrapping_sub(xs.to_bits() >> 1));
    let h = 0.5 * xs;
    y *= 1.5 - h * y * y;
    y *= 1.5 - h * y * y;
    y *= 1.5 - h * y * y;
    // s = x / sqrt x, then one Newton step on s itself: s + (x - s^2) / (2 s) ~ s + (x - s^2) y / 2.
    let s = xs * y;
    let s = s + (xs - s * s) * (0.5 * y);
    let s = if tiny { s * (1.0 / 4096.0) } else { s };
    // Special values: 0 and -0 (the estimate gives NaN-free garbage), +inf, negatives, NaN.
    if x == 0.0 || x == f32::INFINITY {
        x
    } else if x < 0.0 || x.is_nan() {
        f32::NAN
    } else {
        s
    }
}

/// `asin x` in single precision (Cephes asinf.c; see the module docs).
///
/// ```
/// let y = slidercrank_control::kernels::asin(0.5);
/// assert!((y - core::f32::consts::FRAC_PI_6).abs() < 1e-7);
/// ```
#[inline]
pub fn asin(x: f32) -> f32 {
    let a = abs(x);
    // Near 0: asin a = a + a z P(z), z = a^2. Near 1: asin a = pi/2 - 2 asin(sqrt((1 - a)/2)).
    let big = a > 0.5;
    let z_big = 0.5 * (1.0 - a);
    let z = if big { z_big } else { a * a };
    let w = if big { sqrt(z_big) } else { a };
    let p = (((4.216_32e-2 * z + 2.418_131e-2) * z + 4.547_002_6e-2) * z + 7.495_300_3e-2) * z
        + 1.666_675_2e-1;
    let small_part = w + w * z * p;
    let r = if big {
        core::f32::consts::FRAC_PI_2 - 2.0 * small_part
    } else {
        small_part
    };
    // |x| > 1 and NaN give NaN (sqrt of a negative z already does for |x| > 1).
    if a > 1.0 || x.is_nan() {
        f32::NAN
    } else {
        copysign(r, x)
    }
}

#[cfg(test)]
mod tests;
