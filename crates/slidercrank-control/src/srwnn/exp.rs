//! A branch-free, inlinable `exp` for the wavelet `phi(z) = -z exp(-z^2/2)`.
//!
//! Why not `libm::exp` (what `RealField::exp` calls in this `no_std` crate) or another crate:
//!
//! * `libm::exp` (and glibc's, which a `std` build links instead) is an out-of-line scalar
//!   call with branches for the special cases, so a loop over the `NI NW` wavelons cannot be
//!   vectorized; in the 5 x 8 network the 40 calls were about 15% of a hybrid controller step.
//! * The maintained `no_std` crate that has vectorized `exp` (`wide`, `f64x2::exp`,
//!   `f32x4::exp`; already in the dependency tree through `simba`) works on fixed SIMD types,
//!   not on a scalar `T: RealField`: using it would mean separate f32 and f64 code paths that
//!   pack the wavelons into lanes by hand, plus a direct dependency. `micromath` is f32-only
//!   and approximate (about 1e-3 to 1e-4 relative for `exp`).
//!
//! So this module writes the classic algorithm as straight-line scalar code (no calls, no
//! branches, only selects and integer adds/shifts on the bit pattern), which LLVM vectorizes
//! over the wavelons when the caller's loop is simple:
//!
//! ```text
//! n = round(x / ln 2)          (by adding and subtracting 1.5 * 2^52, or 1.5 * 2^23 in f32)
//! r = x - n ln 2               (Cody-Waite: ln 2 split into a high part exact in n * hi and a low part)
//! exp(x) = 2^n exp(r),  |r| <= ln(2)/2
//! ```
//!
//! with `exp(r)` by fdlibm's rational form in f64 (`e_exp.c`: `1 - ((lo - r c/(2 - c)) - hi)`,
//! `c = r - r^2 (P1 + r^2 (P2 + ... + r^2 P5))`, Remez error below 2^-59) and by Cephes'
//! degree-7 polynomial `expf` in f32, and `2^n` built in the exponent field. Outside the range
//! where `2^n` is a normal number the result is flushed: `0` below -708.5 (f64) / -87.5 (f32)
//! (the true value is below 3.3e-308 / 1.1e-38 there), `+inf` above 709.4 / 88.3. NaN gives
//! NaN, `-inf` gives 0.
//!
//! Accuracy, tested in `tests.rs` (`exp_poly_accuracy_*`) against `std`'s `exp` (f64) and
//! against `(x as f64).exp()` (f32) on dense grids: maximal relative error over
//! `[-708, 0]` below 2 ulp in f64 (measured 2.2e-16, i.e. 1 ulp) and over `[-87, 0]` below
//! 2 ulp in f32 (measured 1.2e-7).

use core::any::Any;

use nalgebra::RealField;

/// `exp(x)`, branch-free and inlinable (see the module docs for the algorithm, its range and
/// its accuracy). For `f64` and `f32` it runs the code of this module; any other `RealField`
/// falls back to its own `exp`. The type dispatch is resolved at compile time.
#[inline(always)]
pub fn exp_poly<T: RealField + Copy>(x: T) -> T {
    let any = &x as &dyn Any;
    if let Some(v) = any.downcast_ref::<f64>() {
        return nalgebra::convert::<f64, T>(exp_f64(*v));
    }
    if let Some(v) = any.downcast_ref::<f32>() {
        return nalgebra::convert::<f32, T>(exp_f32(*v));
    }
    x.exp()
}

/// The f64 kernel of [`exp_poly`].
#[inline(always)]
pub(crate) fn exp_f64(x: f64) -> f64 {
    // 1.5 * 2^52: adding it rounds to an integer held in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const LOG2E: f64 = core::f64::consts::LOG2_E;
    // fdlibm e_exp.c, written as the shortest decimals that give the same doubles (bit
    // patterns 3fe62e42fee00000, 3dea39ef35793c76; P1..P5 3fc555555555553e, bf66c16c16bebd93,
    // 3f11566aaf25de2c, bebbbd41c5d26bf1, 3e66376972bea4d0). ln2_hi has its low 21 bits
    // zero, so n * LN2_HI is exact for |n| < 2^21.
    const LN2_HI: f64 = 0.6931471803691238;
    const LN2_LO: f64 = 1.9082149292705877e-10;
    const P1: f64 = 0.16666666666666602;
    const P2: f64 = -0.0027777777777015593;
    const P3: f64 = 6.613756321437934e-05;
    const P4: f64 = -1.6533902205465252e-06;
    const P5: f64 = 4.1381367970572385e-08;
    let t = x * LOG2E + SHIFT;
    let n = t - SHIFT;
    let hi = x - n * LN2_HI;
    let lo = n * LN2_LO;
    let r = hi - lo;
    let r2 = r * r;
    let c = r - r2 * (P1 + r2 * (P2 + r2 * (P3 + r2 * (P4 + r2 * P5))));
    let er = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // 2^n: the low bits of t's pattern are n (two's complement); move n + 1023 into the
    // exponent field (the shift drops everything above it).
    let scale = f64::from_bits(t.to_bits().wrapping_add(1023) << 52);
    let v = er * scale;
    // Selects, not branches; NaN fails both comparisons and stays NaN.
    let v = if x < -708.5 { 0.0 } else { v };
    if x > 709.4 {
        f64::INFINITY
    } else {
        v
    }
}

/// The f32 kernel of [`exp_poly`].
#[inline(always)]
pub(crate) fn exp_f32(x: f32) -> f32 {
    // 1.5 * 2^23.
    const SHIFT: f32 = 12_582_912.0;
    const LOG2E: f32 = core::f32::consts::LOG2_E;
    // Cephes expf.c (the same floats, shortest decimals). C1 has 9 significant bits, so
    // n * C1 is exact for |n| < 2^15.
    const C1: f32 = 0.693_359_4; // = 0.693359375 exactly (0x3f318000)
    const C2: f32 = -2.1219444e-4;
    const Q0: f32 = 1.9875691e-4;
    const Q1: f32 = 1.3981999e-3;
    const Q2: f32 = 8.333452e-3;
    const Q3: f32 = 4.1665796e-2;
    const Q4: f32 = 0.166_666_66;
    const Q5: f32 = 0.5;
    let t = x * LOG2E + SHIFT;
    let n = t - SHIFT;
    let r = (x - n * C1) - n * C2;
    let r2 = r * r;
    let p = ((((Q0 * r + Q1) * r + Q2) * r + Q3) * r + Q4) * r + Q5;
    let er = p * r2 + r + 1.0;
    let scale = f32::from_bits(t.to_bits().wrapping_add(127) << 23);
    let v = er * scale;
    let v = if x < -87.5 { 0.0 } else { v };
    if x > 88.3 {
        f32::INFINITY
    } else {
        v
    }
}
