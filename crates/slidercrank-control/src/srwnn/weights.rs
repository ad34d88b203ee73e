//! The weight vector `W = [a, m, d, theta, w]` of eq. (24), as named parts and as one flat
//! vector.
//!
//! Stable Rust cannot size an array `[T; NI + 3 NI NW + NW]` from const generics, so the
//! weights are stored as named arrays and the flat view is an index mapping:
//!
//! | flat index                          | part            |
//! |-------------------------------------|-----------------|
//! | `k`                                 | `a[k]`          |
//! | `NI + j NI + k`                     | `m[j][k]`       |
//! | `NI + NI NW + j NI + k`             | `d[j][k]`       |
//! | `NI + 2 NI NW + j NI + k`           | `theta[j][k]`   |
//! | `NI + 3 NI NW + j`                  | `w[j]`          |
//!
//! (j major: `m_11, m_12, m_21, ...` in the paper's one-based notation). The same type holds
//! gradients `dy/dW` and optimizer state, so everything that sees "one vector" agrees on the
//! order.

#![allow(clippy::needless_range_loop)] // index loops over the named parts

use nalgebra::RealField;

use super::SrwnnError;

/// Which group of eq. (27) a flat index belongs to, with its position inside the group.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// `a[k]`: the linear input-to-output weight of input `k`.
    A(usize),
    /// `m[j][k]`: translation of wavelon (j, k).
    M(usize, usize),
    /// `d[j][k]`: dilation of wavelon (j, k).
    D(usize, usize),
    /// `theta[j][k]`: self-feedback gain of wavelon (j, k).
    Theta(usize, usize),
    /// `w[j]`: output weight of product node `j`.
    W(usize),
}

/// The five weight groups of eq. (27).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// Linear weights `a_k`.
    A,
    /// Translations `m_jk`.
    M,
    /// Dilations `d_jk`.
    D,
    /// Self-feedback gains `theta_jk`.
    Theta,
    /// Output weights `w_j`.
    W,
}

impl Slot {
    /// The group of this slot.
    pub fn group(self) -> Group {
        match self {
            Slot::A(_) => Group::A,
            Slot::M(..) => Group::M,
            Slot::D(..) => Group::D,
            Slot::Theta(..) => Group::Theta,
            Slot::W(_) => Group::W,
        }
    }
}

/// Weights (or anything shaped like them: gradients, optimizer moments) of an SRWNN with
/// `NI` inputs and `NW` product nodes.
///
/// ```
/// use slidercrank_control::srwnn::Weights;
/// let mut w = Weights::<f64, 2, 2>::zeros();
/// assert_eq!(Weights::<f64, 2, 2>::LEN, 2 + 3 * 4 + 2);
/// w.set(2, 3.7).unwrap(); // m_11
/// assert_eq!(w.m[0][0], 3.7);
/// let mut flat = [0.0; 16];
/// w.copy_to_slice(&mut flat).unwrap();
/// assert_eq!(flat[2], 3.7);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights<T, const NI: usize, const NW: usize> {
    /// Linear input weights `a_k` (eq. 23).
    pub a: [T; NI],
    /// Translations `m_jk` (eq. 20), `m[j][k]`.
    pub m: [[T; NI]; NW],
    /// Dilations `d_jk` (eq. 20), `d[j][k]`.
    pub d: [[T; NI]; NW],
    /// Self-feedback gains `theta_jk` (eq. 21), `theta[j][k]`.
    pub theta: [[T; NI]; NW],
    /// Output weights `w_j` (eq. 23).
    pub w: [T; NW],
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Default for Weights<T, NI, NW> {
    fn default() -> Self {
        Self::zeros()
    }
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Weights<T, NI, NW> {
    /// Number of scalars in the flat vector: `NI + 3 NI NW + NW`.
    pub const LEN: usize = NI + 3 * NI * NW + NW;

    /// All zeros.
    pub fn zeros() -> Self {
        Self::splat(T::zero())
    }

    /// Every entry equal to `v`.
    pub(crate) fn splat(v: T) -> Self {
        Self {
            a: [v; NI],
            m: [[v; NI]; NW],
            d: [[v; NI]; NW],
            theta: [[v; NI]; NW],
            w: [v; NW],
        }
    }

    /// Number of scalars in the flat vector (same as [`Self::LEN`]).
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        Self::LEN
    }

    /// Which part the flat index `i` addresses, `None` if `i >= LEN`.
    pub fn slot(i: usize) -> Option<Slot> {
        let nn = NI * NW;
        if i < NI {
            Some(Slot::A(i))
        } else if i < NI + nn {
            let r = i - NI;
            Some(Slot::M(r / NI, r % NI))
        } else if i < NI + 2 * nn {
            let r = i - NI - nn;
            Some(Slot::D(r / NI, r % NI))
        } else if i < NI + 3 * nn {
            let r = i - NI - 2 * nn;
            Some(Slot::Theta(r / NI, r % NI))
        } else if i < Self::LEN {
            Some(Slot::W(i - NI - 3 * nn))
        } else {
            None
        }
    }

    /// The flat index of a slot (inverse of [`Self::slot`]); `None` if out of range.
    pub fn index(slot: Slot) -> Option<usize> {
        let nn = NI * NW;
        let ok = |j: usize, k: usize| j < NW && k < NI;
        match slot {
            Slot::A(k) if k < NI => Some(k),
            Slot::M(j, k) if ok(j, k) => Some(NI + j * NI + k),
            Slot::D(j, k) if ok(j, k) => Some(NI + nn + j * NI + k),
            Slot::Theta(j, k) if ok(j, k) => Some(NI + 2 * nn + j * NI + k),
            Slot::W(j) if j < NW => Some(NI + 3 * nn + j),
            _ => None,
        }
    }

    /// The value at flat index `i`, `None` if out of range.
    pub fn get(&self, i: usize) -> Option<T> {
        Self::slot(i).map(|s| match s {
            Slot::A(k) => self.a[k],
            Slot::M(j, k) => self.m[j][k],
            Slot::D(j, k) => self.d[j][k],
            Slot::Theta(j, k) => self.theta[j][k],
            Slot::W(j) => self.w[j],
        })
    }

    /// A mutable reference to the value at flat index `i`, `None` if out of range.
    pub(crate) fn get_mut(&mut self, i: usize) -> Option<&mut T> {
        Self::slot(i).map(move |s| match s {
            Slot::A(k) => &mut self.a[k],
            Slot::M(j, k) => &mut self.m[j][k],
            Slot::D(j, k) => &mut self.d[j][k],
            Slot::Theta(j, k) => &mut self.theta[j][k],
            Slot::W(j) => &mut self.w[j],
        })
    }

    /// Sets the value at flat index `i` (no validation here: the network validates when it
    /// receives weights).
    pub fn set(&mut self, i: usize, v: T) -> Result<(), SrwnnError> {
        match self.get_mut(i) {
            Some(r) => {
                *r = v;
                Ok(())
            }
            None => Err(SrwnnError::IndexOutOfRange {
                index: i,
                len: Self::LEN,
            }),
        }
    }

    /// The five groups as contiguous slices, in flat order: `[a, m, d, theta, w]` (`m`, `d`,
    /// `theta` j major). For loops that the compiler should vectorize.
    pub fn parts(&self) -> [&[T]; 5] {
        [
            &self.a,
            self.m.as_flattened(),
            self.d.as_flattened(),
            self.theta.as_flattened(),
            &self.w,
        ]
    }

    /// Mutable version of [`Self::parts`].
    pub(crate) fn parts_mut(&mut self) -> [&mut [T]; 5] {
        [
            &mut self.a,
            self.m.as_flattened_mut(),
            self.d.as_flattened_mut(),
            self.theta.as_flattened_mut(),
            &mut self.w,
        ]
    }

    /// Squared Euclidean norm of the flat vector, summed with four partial sums per group (so
    /// it vectorizes; the rounding differs from `dot`'s sequential sum in the last
    /// bits). NaN or infinity in any entry, or an overflowing sum, gives a non-finite result.
    pub fn norm_squared(&self) -> T {
        let mut acc = T::zero();
        for part in self.parts() {
            acc += sum_sq(part);
        }
        acc
    }

    /// Iterates over the entries in flat order `[a_k, m_jk, d_jk, theta_jk, w_j]`.
    pub fn iter(&self) -> impl Iterator<Item = T> + '_ {
        self.a
            .iter()
            .copied()
            .chain(self.m.iter().flatten().copied())
            .chain(self.d.iter().flatten().copied())
            .chain(self.theta.iter().flatten().copied())
            .chain(self.w.iter().copied())
    }

    /// Mutable iteration in flat order.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = &mut T> + '_ {
        self.a
            .iter_mut()
            .chain(self.m.iter_mut().flatten())
            .chain(self.d.iter_mut().flatten())
            .chain(self.theta.iter_mut().flatten())
            .chain(self.w.iter_mut())
    }

    /// Writes the flat vector into `out` (which must have length [`Self::LEN`]).
    pub fn copy_to_slice(&self, out: &mut [T]) -> Result<(), SrwnnError> {
        if out.len() != Self::LEN {
            return Err(SrwnnError::BadLength {
                expected: Self::LEN,
                got: out.len(),
            });
        }
        for (o, v) in out.iter_mut().zip(self.iter()) {
            *o = v;
        }
        Ok(())
    }

    /// Builds weights from a flat vector of length [`Self::LEN`].
    pub fn from_slice(src: &[T]) -> Result<Self, SrwnnError> {
        let mut w = Self::zeros();
        w.copy_from_slice(src)?;
        Ok(w)
    }

    /// Overwrites all entries from a flat vector of length [`Self::LEN`]; on a length error
    /// nothing is changed.
    pub fn copy_from_slice(&mut self, src: &[T]) -> Result<(), SrwnnError> {
        if src.len() != Self::LEN {
            return Err(SrwnnError::BadLength {
                expected: Self::LEN,
                got: src.len(),
            });
        }
        for (o, v) in self.iter_mut().zip(src.iter()) {
            *o = *v;
        }
        Ok(())
    }

    /// `true` if every entry is finite.
    pub fn is_finite(&self) -> bool {
        // NaN and infinity propagate into a sum; only a sum that overflows from finite
        // entries needs the entry-by-entry look.
        let mut acc = T::zero();
        for k in 0..NI {
            acc += self.a[k];
        }
        for j in 0..NW {
            for k in 0..NI {
                acc += self.m[j][k] + self.d[j][k] + self.theta[j][k];
            }
            acc += self.w[j];
        }
        acc.is_finite() || self.iter().all(|v| v.is_finite())
    }

    /// Flat index of the first non-finite entry, if any.
    pub fn first_non_finite(&self) -> Option<usize> {
        if self.is_finite() {
            None
        } else {
            self.iter().position(|v| !v.is_finite())
        }
    }

    /// Applies `f` to every entry.
    pub fn map(&self, mut f: impl FnMut(T) -> T) -> Self {
        let mut out = *self;
        for v in out.iter_mut() {
            *v = f(*v);
        }
        out
    }

    /// Applies `f(group, value)` to every entry (for per-group scaling).
    pub(crate) fn map_grouped(&self, mut f: impl FnMut(Group, T) -> T) -> Self {
        let mut out = *self;
        for (i, v) in out.iter_mut().enumerate() {
            // `i < LEN` always, so `slot` never fails here; fall back to W to stay total.
            let g = Self::slot(i).map(Slot::group).unwrap_or(Group::W);
            *v = f(g, *v);
        }
        out
    }

    /// `self *= s`, entrywise, in place (flat loops over the five parts, which vectorize; the
    /// chained iterator of [`Weights::map`] does not, and a hybrid step scales its gradient).
    pub fn scale(&mut self, s: T) {
        for part in self.parts_mut() {
            for v in part.iter_mut() {
                *v *= s;
            }
        }
    }

    /// `self += s * other`, entrywise.
    pub(crate) fn axpy(&mut self, s: T, other: &Self) {
        for k in 0..NI {
            self.a[k] += s * other.a[k];
        }
        for j in 0..NW {
            for k in 0..NI {
                self.m[j][k] += s * other.m[j][k];
                self.d[j][k] += s * other.d[j][k];
                self.theta[j][k] += s * other.theta[j][k];
            }
            self.w[j] += s * other.w[j];
        }
    }

    /// Euclidean inner product of the flat vectors.
    pub(crate) fn dot(&self, other: &Self) -> T {
        let mut acc = T::zero();
        for k in 0..NI {
            acc += self.a[k] * other.a[k];
        }
        for j in 0..NW {
            for k in 0..NI {
                acc += self.m[j][k] * other.m[j][k]
                    + self.d[j][k] * other.d[j][k]
                    + self.theta[j][k] * other.theta[j][k];
            }
            acc += self.w[j] * other.w[j];
        }
        acc
    }

    /// Euclidean norm of the flat vector.
    pub fn norm(&self) -> T {
        self.dot(self).sqrt()
    }

    /// Largest absolute entry.
    pub fn max_abs(&self) -> T {
        self.iter().fold(T::zero(), |acc, v| acc.max(v.abs()))
    }
}

/// `sum v_i^2` with four partial sums (vectorizes; plain sequential FP sums do not).
#[inline(always)]
pub(crate) fn sum_sq<T: RealField + Copy>(v: &[T]) -> T {
    let mut acc = [T::zero(); 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            acc[l] += c[l] * c[l];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for r in chunks.remainder() {
        s += *r * *r;
    }
    s
}
