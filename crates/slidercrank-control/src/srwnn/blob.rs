//! The weight blob: an SRWNN's weights and configuration as little-endian bytes, so that a
//! network trained on a PC goes into flash (`include_bytes!`, a flash partition) without hand
//! copying.
//!
//! Layout (all integers and floats little-endian; `s` = 4 for `f32`, 8 for `f64`;
//! `LEN = NI + 3 NI NW + NW`):
//!
//! | offset          | size    | field                                                   |
//! |-----------------|---------|---------------------------------------------------------|
//! | 0               | 4       | magic `b"SRWN"`                                         |
//! | 4               | 2       | format version, `u16`: 1, or 2 ([`BLOB_VERSION`])       |
//! | 6               | 1       | dtype: bytes per scalar, `4` (`f32`) or `8` (`f64`)     |
//! | 7               | 1       | reserved, `0`                                           |
//! | 8               | 2       | `NI`, `u16`                                             |
//! | 10              | 2       | `NW`, `u16`                                             |
//! | 12              | 4       | `LEN`, `u32` (redundant: a cross-check of the sizes)    |
//! | 16              | `s`     | `d_min` ([`SrwnnConfig`])                               |
//! | 16 + s          | `s`     | `sensitivity_limit`                                     |
//! | 16 + 2s         | `LEN s` | the weights in flat order `[a_k, m_jk, d_jk, theta_jk, w_j]`, j major |
//! | 16 + (2+LEN) s  | 4       | CRC-32 (IEEE, as zlib's `crc32`) of all bytes before it |
//!
//! Version 2 (a hybrid's network with its normalization, [`encode_normalized`]) inserts the
//! network's input spec and output scale before the checksum (`p = 16 + (2+LEN) s`):
//!
//! | offset              | size    | field                                                 |
//! |---------------------|---------|-------------------------------------------------------|
//! | p                   | `s`     | output scale `c_y`, N per network unit                |
//! | p + s               | `NI s`  | input offsets                                         |
//! | p + (1+NI) s        | `NI s`  | input scales                                          |
//! | p + (1+2NI) s       | `NI`    | input features, one `u8` code each ([`Feature::code`])|
//! | p + (1+2NI) s + NI  | 4       | CRC-32 of all bytes before it                         |
//!
//! A version-1 blob has no normalization: a loader gives the preset's (`InputSpec::paper` for
//! two inputs, `InputSpec::extended` for five, [`v1_normalization`]).
//!
//! The blob holds a network's value at reset: weights and configuration, no recurrent state.
//! Reading checks, in this order, the length of the header, the magic, the version, the dtype
//! code, the reserved byte, the sizes against `LEN`, the total length, the checksum, then the
//! dtype and sizes the caller expects, then the values (finite; `d_min`, `sensitivity_limit`
//! positive). Every failure is a [`BlobError`]; nothing panics and nothing allocates.
//!
//! ```
//! use slidercrank_control::srwnn::{blob_len, Dtype, Srwnn, Weights};
//! let net = Srwnn::<f32, 2, 2>::paper();
//! let mut buf = [0u8; blob_len(Dtype::F32, 2, 2)];
//! let n = net.write_le_bytes(&mut buf).unwrap();
//! assert_eq!(n, buf.len());
//! let back = Srwnn::<f32, 2, 2>::from_le_bytes(&buf).unwrap();
//! assert_eq!(back, net);
//! // A blob of another type or size is refused:
//! assert!(Weights::<f64, 2, 2>::from_le_bytes(&buf).is_err());
//! assert!(Weights::<f32, 2, 3>::from_le_bytes(&buf).is_err());
//! ```

use core::fmt;

use nalgebra::RealField;

use super::{Srwnn, SrwnnConfig, Weights};
use crate::hybrid::normalization::Normalization;
use crate::hybrid::{Feature, InputSpec};

/// The first four bytes of every blob.
pub const BLOB_MAGIC: [u8; 4] = *b"SRWN";
/// The newest format version (written with a normalization; [`encode`] writes version 1,
/// which has none). This crate reads versions 1 and 2.
pub const BLOB_VERSION: u16 = 2;
/// Length of the header before the scalars, bytes.
pub const BLOB_HEADER_LEN: usize = 16;
/// Length of the trailing checksum, bytes.
pub const BLOB_CHECKSUM_LEN: usize = 4;

/// The scalar type of a blob.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// IEEE 754 binary32.
    F32,
    /// IEEE 754 binary64.
    F64,
}

impl Dtype {
    /// Bytes per scalar (also the dtype's code in the header).
    pub const fn size(self) -> usize {
        match self {
            Dtype::F32 => 4,
            Dtype::F64 => 8,
        }
    }

    /// The dtype of a header code, `None` for an unknown code.
    pub const fn from_code(code: u8) -> Option<Self> {
        match code {
            4 => Some(Dtype::F32),
            8 => Some(Dtype::F64),
            _ => None,
        }
    }

    /// `"f32"` or `"f64"`.
    pub const fn name(self) -> &'static str {
        match self {
            Dtype::F32 => "f32",
            Dtype::F64 => "f64",
        }
    }
}

impl fmt::Display for Dtype {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a blob was refused (or could not be written).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlobError {
    /// Fewer bytes than the header.
    TooShort {
        /// Bytes given.
        len: usize,
    },
    /// The first four bytes are not [`BLOB_MAGIC`].
    BadMagic,
    /// A format version this crate does not read.
    UnsupportedVersion {
        /// The version in the blob.
        found: u16,
    },
    /// A dtype code other than 4 or 8.
    UnknownDtype {
        /// The code in the blob.
        code: u8,
    },
    /// The reserved byte is not zero.
    BadReserved,
    /// The stored `LEN` does not match `NI + 3 NI NW + NW`, or the sizes are zero or too large.
    InconsistentSizes,
    /// The number of bytes does not match the header.
    BadLength {
        /// Bytes the header implies.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// The checksum does not match (the blob is corrupted).
    Checksum {
        /// CRC-32 stored in the blob.
        stored: u32,
        /// CRC-32 of the bytes.
        computed: u32,
    },
    /// The blob holds another scalar type than the one asked for.
    WrongDtype {
        /// The type asked for.
        expected: Dtype,
        /// The type in the blob.
        found: Dtype,
    },
    /// The blob holds a network of other sizes.
    WrongSizes {
        /// `(NI, NW)` asked for.
        expected: (usize, usize),
        /// `(NI, NW)` in the blob.
        found: (usize, usize),
    },
    /// A weight is NaN or infinite (its flat index).
    NonFiniteWeight {
        /// Flat index of the weight.
        index: usize,
    },
    /// A configuration value is not finite and positive (its name).
    InvalidConfig(&'static str),
    /// Version 2: an input feature code this build does not know.
    UnknownFeature {
        /// The code in the blob.
        code: u8,
    },
    /// Version 2: an invalid normalization value (its name: `output_scale`, `inputs.offset`,
    /// `inputs.scale`; finite, scales and output scale non-zero).
    InvalidNormalization(&'static str),
    /// The output buffer of a writer is too small.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
}

impl fmt::Display for BlobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BlobError::TooShort { len } => write!(
                f,
                "{len} bytes is shorter than the {BLOB_HEADER_LEN}-byte header"
            ),
            BlobError::BadMagic => write!(f, "does not start with the magic bytes \"SRWN\""),
            BlobError::UnsupportedVersion { found } => write!(
                f,
                "has format version {found}; this build reads versions 1 and {BLOB_VERSION}"
            ),
            BlobError::UnknownDtype { code } => {
                write!(f, "has unknown dtype code {code} (4: f32, 8: f64)")
            }
            BlobError::BadReserved => write!(f, "has a non-zero reserved header byte"),
            BlobError::InconsistentSizes => write!(
                f,
                "has inconsistent sizes (n_weights != n_inputs + 3 n_inputs n_wavelons + n_wavelons, or a size of 0)"
            ),
            BlobError::BadLength { expected, got } => {
                write!(f, "has {got} bytes; its header implies {expected}")
            }
            BlobError::Checksum { stored, computed } => write!(
                f,
                "is corrupted: CRC-32 {computed:#010x} of the bytes, {stored:#010x} stored"
            ),
            BlobError::WrongDtype { expected, found } => {
                write!(f, "holds {found} weights; {expected} was asked for")
            }
            BlobError::WrongSizes { expected, found } => write!(
                f,
                "holds a network with (n_inputs, n_wavelons) = ({}, {}); ({}, {}) was asked for",
                found.0, found.1, expected.0, expected.1
            ),
            BlobError::NonFiniteWeight { index } => {
                write!(f, "holds a non-finite weight (flat index {index})")
            }
            BlobError::InvalidConfig(name) => {
                write!(f, "holds an invalid {name} (must be finite and > 0)")
            }
            BlobError::UnknownFeature { code } => {
                write!(f, "holds an unknown input feature code {code}")
            }
            BlobError::InvalidNormalization(name) => {
                write!(f, "holds an invalid {name} (must be finite and non-zero)")
            }
            BlobError::BufferTooSmall { needed, got } => {
                write!(f, "needs {needed} bytes, the buffer has {got}")
            }
        }
    }
}

/// A scalar type a blob can hold: `f32` or `f64` (sealed).
pub trait BlobScalar: RealField + Copy + sealed::Sealed {
    /// The dtype of this type.
    const DTYPE: Dtype;
    /// Reads one scalar from `Self::DTYPE.size()` little-endian bytes.
    fn read_le(bytes: &[u8]) -> Self;
    /// Writes one scalar into `Self::DTYPE.size()` bytes, little-endian.
    fn write_le(self, out: &mut [u8]);
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl BlobScalar for f32 {
    const DTYPE: Dtype = Dtype::F32;
    fn read_le(bytes: &[u8]) -> Self {
        let mut b = [0u8; 4];
        b.copy_from_slice(&bytes[..4]);
        f32::from_le_bytes(b)
    }
    fn write_le(self, out: &mut [u8]) {
        out[..4].copy_from_slice(&self.to_le_bytes());
    }
}

impl BlobScalar for f64 {
    const DTYPE: Dtype = Dtype::F64;
    fn read_le(bytes: &[u8]) -> Self {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[..8]);
        f64::from_le_bytes(b)
    }
    fn write_le(self, out: &mut [u8]) {
        out[..8].copy_from_slice(&self.to_le_bytes());
    }
}

/// Length in bytes of the blob of an `(ni, nw)` network of `dtype` (usable in a `const` to
/// size a buffer). Saturates at `usize::MAX` for sizes no blob can have.
pub const fn blob_len(dtype: Dtype, ni: usize, nw: usize) -> usize {
    match n_weights(ni, nw) {
        Some(len) => match (len + 2).checked_mul(dtype.size()) {
            Some(b) => match b.checked_add(BLOB_HEADER_LEN + BLOB_CHECKSUM_LEN) {
                Some(t) => t,
                None => usize::MAX,
            },
            None => usize::MAX,
        },
        None => usize::MAX,
    }
}

/// Length in bytes of the version-2 blob (with the normalization) of an `(ni, nw)` network
/// of `dtype`. Saturates at `usize::MAX` for sizes no blob can have.
pub const fn blob_len_v2(dtype: Dtype, ni: usize, nw: usize) -> usize {
    let base = blob_len(dtype, ni, nw);
    let Some(extra) = ni.checked_mul(2 * dtype.size() + 1) else {
        return usize::MAX;
    };
    match base.checked_add(extra + dtype.size()) {
        Some(t) if base != usize::MAX => t,
        _ => usize::MAX,
    }
}

/// `ni + 3 ni nw + nw` without overflow (`None` if it would overflow; 32-bit targets).
const fn n_weights(ni: usize, nw: usize) -> Option<usize> {
    let Some(nn) = ni.checked_mul(nw) else {
        return None;
    };
    let Some(nn3) = nn.checked_mul(3) else {
        return None;
    };
    let Some(s) = nn3.checked_add(ni) else {
        return None;
    };
    s.checked_add(nw)
}

/// CRC-32 (IEEE 802.3, reflected polynomial `0xEDB88320`, initial value and final xor
/// `0xFFFFFFFF`), the checksum of zlib, PNG and Python's `zlib.crc32`. Bit by bit: a blob is a
/// kilobyte read once at start-up, so the 1 KiB lookup table is not worth its flash.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !crc
}

/// What the header of a structurally valid blob says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlobHeader {
    /// Format version.
    pub version: u16,
    /// Scalar type.
    pub dtype: Dtype,
    /// Number of inputs `NI`.
    pub n_inputs: usize,
    /// Number of product nodes `NW`.
    pub n_wavelons: usize,
    /// Number of weights `LEN`.
    pub n_weights: usize,
}

impl BlobHeader {
    /// Parses and checks a whole blob's structure (header, length, checksum), not its values
    /// and not what type or sizes a caller wants. This is what a loader of any size (the
    /// Python bindings) reads first to choose the network type.
    pub fn parse(bytes: &[u8]) -> Result<Self, BlobError> {
        if bytes.len() < BLOB_HEADER_LEN {
            return Err(BlobError::TooShort { len: bytes.len() });
        }
        if bytes[0..4] != BLOB_MAGIC {
            return Err(BlobError::BadMagic);
        }
        let version = u16::from_le_bytes([bytes[4], bytes[5]]);
        if version != 1 && version != 2 {
            return Err(BlobError::UnsupportedVersion { found: version });
        }
        let dtype = Dtype::from_code(bytes[6]).ok_or(BlobError::UnknownDtype { code: bytes[6] })?;
        if bytes[7] != 0 {
            return Err(BlobError::BadReserved);
        }
        let ni = usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
        let nw = usize::from(u16::from_le_bytes([bytes[10], bytes[11]]));
        let stored = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]);
        let len = match n_weights(ni, nw) {
            Some(len) if ni > 0 && nw > 0 && u32::try_from(len) == Ok(stored) => len,
            _ => return Err(BlobError::InconsistentSizes),
        };
        let expected = if version == 1 {
            blob_len(dtype, ni, nw)
        } else {
            blob_len_v2(dtype, ni, nw)
        };
        if bytes.len() != expected {
            return Err(BlobError::BadLength {
                expected,
                got: bytes.len(),
            });
        }
        let body = expected - BLOB_CHECKSUM_LEN;
        let crc = &bytes[body..];
        let stored_crc = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
        let computed = crc32(&bytes[..body]);
        if stored_crc != computed {
            return Err(BlobError::Checksum {
                stored: stored_crc,
                computed,
            });
        }
        Ok(BlobHeader {
            version,
            dtype,
            n_inputs: ni,
            n_wavelons: nw,
            n_weights: len,
        })
    }
}

/// Reads the weights and the configuration of an `(NI, NW)` network of type `T` from a blob.
/// The weights are returned as stored (the dilation guard is the network's business:
/// [`Srwnn::from_le_bytes`] applies it).
pub fn decode<T: BlobScalar, const NI: usize, const NW: usize>(
    bytes: &[u8],
) -> Result<(Weights<T, NI, NW>, SrwnnConfig<T>), BlobError> {
    decode_normalized(bytes).map(|(w, c, _)| (w, c))
}

/// A network's weights, configuration and, for a version-2 blob, its normalization (`None`
/// for version 1: the caller's preset supplies it, see [`v1_normalization`]).
pub type Decoded<T, const NI: usize, const NW: usize> = (
    Weights<T, NI, NW>,
    SrwnnConfig<T>,
    Option<Normalization<T, NI>>,
);

/// [`decode`], and the normalization of a version-2 blob (checked: known feature codes,
/// finite offsets, finite non-zero scales and output scale).
pub fn decode_normalized<T: BlobScalar, const NI: usize, const NW: usize>(
    bytes: &[u8],
) -> Result<Decoded<T, NI, NW>, BlobError> {
    let h = BlobHeader::parse(bytes)?;
    if h.dtype != T::DTYPE {
        return Err(BlobError::WrongDtype {
            expected: T::DTYPE,
            found: h.dtype,
        });
    }
    if (h.n_inputs, h.n_wavelons) != (NI, NW) {
        return Err(BlobError::WrongSizes {
            expected: (NI, NW),
            found: (h.n_inputs, h.n_wavelons),
        });
    }
    let s = T::DTYPE.size();
    // The length was checked against the header, so every chunk below exists.
    let mut scalars = bytes[BLOB_HEADER_LEN..bytes.len() - BLOB_CHECKSUM_LEN].chunks_exact(s);
    let mut next = || scalars.next().map(T::read_le).unwrap_or_else(T::zero);
    let d_min = next();
    let sensitivity_limit = next();
    let config = SrwnnConfig {
        d_min,
        sensitivity_limit,
    };
    if !(d_min.is_finite() && d_min > T::zero()) {
        return Err(BlobError::InvalidConfig("d_min"));
    }
    if !(sensitivity_limit.is_finite() && sensitivity_limit > T::zero()) {
        return Err(BlobError::InvalidConfig("sensitivity_limit"));
    }
    let mut w = Weights::<T, NI, NW>::zeros();
    for v in w.iter_mut() {
        *v = next();
    }
    if let Some(index) = w.first_non_finite() {
        return Err(BlobError::NonFiniteWeight { index });
    }
    if h.version == 1 {
        return Ok((w, config, None));
    }
    let output_scale = next();
    let offset: [T; NI] = core::array::from_fn(|_| next());
    let scale: [T; NI] = core::array::from_fn(|_| next());
    let codes = &bytes[bytes.len() - BLOB_CHECKSUM_LEN - NI..bytes.len() - BLOB_CHECKSUM_LEN];
    let mut features = [Feature::E4; NI];
    for (f, &code) in features.iter_mut().zip(codes) {
        *f = Feature::from_code(code).ok_or(BlobError::UnknownFeature { code })?;
    }
    let norm = Normalization {
        inputs: InputSpec {
            features,
            offset,
            scale,
        },
        output_scale,
    };
    check_normalization(&norm)?;
    Ok((w, config, Some(norm)))
}

/// The normalization a version-1 blob of `NI` inputs loads with: the paper's (`(e4, de4)`,
/// SI units, 1 N) for two inputs, `InputSpec::extended` with the tuned 10 N for five, `None`
/// for other sizes (no preset has them).
pub fn v1_normalization<T: crate::Real, const NI: usize>() -> Option<Normalization<T, NI>> {
    let (inputs, output_scale): (InputSpec<T, NI>, T) = match NI {
        2 => {
            let p = InputSpec::<T, 2>::paper();
            (spec_of(&p.features, &p.offset, &p.scale)?, T::one())
        }
        5 => {
            let e = InputSpec::<T, 5>::extended();
            (
                spec_of(&e.features, &e.offset, &e.scale)?,
                crate::c(crate::hybrid::TUNED_OUTPUT_SCALE),
            )
        }
        _ => return None,
    };
    Some(Normalization {
        inputs,
        output_scale,
    })
}

/// An input spec of `NI` inputs from slices of that length.
fn spec_of<T: Copy, const NI: usize>(
    features: &[Feature],
    offset: &[T],
    scale: &[T],
) -> Option<InputSpec<T, NI>> {
    Some(InputSpec {
        features: features.try_into().ok()?,
        offset: offset.try_into().ok()?,
        scale: scale.try_into().ok()?,
    })
}

fn check_normalization<T: RealField + Copy, const NI: usize>(
    n: &Normalization<T, NI>,
) -> Result<(), BlobError> {
    if !(n.output_scale.is_finite() && n.output_scale != T::zero()) {
        return Err(BlobError::InvalidNormalization("output_scale"));
    }
    if n.inputs.offset.iter().any(|v| !v.is_finite()) {
        return Err(BlobError::InvalidNormalization("inputs.offset"));
    }
    if n.inputs
        .scale
        .iter()
        .any(|v| !(v.is_finite() && *v != T::zero()))
    {
        return Err(BlobError::InvalidNormalization("inputs.scale"));
    }
    Ok(())
}

/// Writes the blob of `weights` and `config` into the front of `out`; returns its length
/// ([`blob_len`]). Refuses non-finite weights and an invalid configuration (nothing a reader
/// would accept is written otherwise); `out` is untouched on an error.
pub fn encode<T: BlobScalar, const NI: usize, const NW: usize>(
    weights: &Weights<T, NI, NW>,
    config: &SrwnnConfig<T>,
    out: &mut [u8],
) -> Result<usize, BlobError> {
    encode_any(weights, config, None, out)
}

/// Writes the version-2 blob of `weights`, `config` and the network's normalization `norm`
/// (input spec and output scale) into the front of `out`; returns its length
/// ([`blob_len_v2`]). Refuses what [`encode`] refuses and an invalid normalization.
pub fn encode_normalized<T: BlobScalar, const NI: usize, const NW: usize>(
    weights: &Weights<T, NI, NW>,
    config: &SrwnnConfig<T>,
    norm: &Normalization<T, NI>,
    out: &mut [u8],
) -> Result<usize, BlobError> {
    encode_any(weights, config, Some(norm), out)
}

fn encode_any<T: BlobScalar, const NI: usize, const NW: usize>(
    weights: &Weights<T, NI, NW>,
    config: &SrwnnConfig<T>,
    norm: Option<&Normalization<T, NI>>,
    out: &mut [u8],
) -> Result<usize, BlobError> {
    let needed = match norm {
        None => blob_len(T::DTYPE, NI, NW),
        Some(_) => blob_len_v2(T::DTYPE, NI, NW),
    };
    let (Ok(ni), Ok(nw), Ok(len)) = (
        u16::try_from(NI),
        u16::try_from(NW),
        u32::try_from(Weights::<T, NI, NW>::LEN),
    ) else {
        return Err(BlobError::InconsistentSizes);
    };
    if NI == 0 || NW == 0 {
        return Err(BlobError::InconsistentSizes);
    }
    if out.len() < needed {
        return Err(BlobError::BufferTooSmall {
            needed,
            got: out.len(),
        });
    }
    if !(config.d_min.is_finite() && config.d_min > T::zero()) {
        return Err(BlobError::InvalidConfig("d_min"));
    }
    if !(config.sensitivity_limit.is_finite() && config.sensitivity_limit > T::zero()) {
        return Err(BlobError::InvalidConfig("sensitivity_limit"));
    }
    if let Some(index) = weights.first_non_finite() {
        return Err(BlobError::NonFiniteWeight { index });
    }
    if let Some(n) = norm {
        check_normalization(n)?;
    }
    let version: u16 = if norm.is_some() { 2 } else { 1 };
    let out = &mut out[..needed];
    out[0..4].copy_from_slice(&BLOB_MAGIC);
    out[4..6].copy_from_slice(&version.to_le_bytes());
    // The dtype code is its size in bytes (4 or 8), which fits in a byte.
    out[6] = if T::DTYPE == Dtype::F32 { 4 } else { 8 };
    out[7] = 0;
    out[8..10].copy_from_slice(&ni.to_le_bytes());
    out[10..12].copy_from_slice(&nw.to_le_bytes());
    out[12..16].copy_from_slice(&len.to_le_bytes());
    let s = T::DTYPE.size();
    let body = needed - BLOB_CHECKSUM_LEN;
    let values = [config.d_min, config.sensitivity_limit]
        .into_iter()
        .chain(weights.iter());
    let codes_at = match norm {
        None => body,
        Some(_) => body - NI,
    };
    let mut chunks = out[BLOB_HEADER_LEN..codes_at].chunks_exact_mut(s);
    // The values drive the zip, so that no chunk is taken after the last value.
    for (v, chunk) in values.zip(chunks.by_ref()) {
        v.write_le(chunk);
    }
    if let Some(n) = norm {
        let extra = core::iter::once(n.output_scale)
            .chain(n.inputs.offset)
            .chain(n.inputs.scale);
        for (chunk, v) in chunks.zip(extra) {
            v.write_le(chunk);
        }
        for (b, f) in out[codes_at..body].iter_mut().zip(n.inputs.features) {
            *b = f.code();
        }
    }
    let crc = crc32(&out[..body]);
    out[body..].copy_from_slice(&crc.to_le_bytes());
    Ok(needed)
}

impl<T: BlobScalar, const NI: usize, const NW: usize> Weights<T, NI, NW> {
    /// Length of the blob of these sizes in `T` (layout: `docs/srwnn.md`).
    pub const BLOB_LEN: usize = blob_len(T::DTYPE, NI, NW);

    /// The weights of a blob written for this type and these sizes (by
    /// `slidercrank.SRWNN.to_bytes` or [`Weights::write_le_bytes`]). A blob of another dtype
    /// or sizes, a corrupted or truncated one, or one with non-finite values is refused.
    /// The configuration in the blob is checked but not returned (see [`decode`]).
    pub fn from_le_bytes(bytes: &[u8]) -> Result<Self, BlobError> {
        decode(bytes).map(|(w, _)| w)
    }

    /// Writes the blob of these weights with `config` into `out`; returns its length.
    pub fn write_le_bytes(
        &self,
        config: &SrwnnConfig<T>,
        out: &mut [u8],
    ) -> Result<usize, BlobError> {
        encode(self, config, out)
    }
}

impl<T: BlobScalar, const NI: usize, const NW: usize> Srwnn<T, NI, NW> {
    /// The network of a blob (weights and configuration; memory reset, dilation guard
    /// applied). Refused as in [`Weights::from_le_bytes`].
    ///
    /// ```
    /// use slidercrank_control::srwnn::Srwnn;
    /// static BLOB: &[u8] = &[0u8; 3]; // in firmware: include_bytes!("trained.srwnn")
    /// assert!(Srwnn::<f32, 5, 8>::from_le_bytes(BLOB).is_err());
    /// ```
    pub fn from_le_bytes(bytes: &[u8]) -> Result<Self, BlobError> {
        let (w, cfg) = decode(bytes)?;
        Srwnn::new(w, cfg).map_err(|e| match e {
            super::SrwnnError::NonFiniteWeight { index } => BlobError::NonFiniteWeight { index },
            super::SrwnnError::InvalidConfig(n) => BlobError::InvalidConfig(n),
            // `new` reports nothing else; keep the match total without a panic path.
            _ => BlobError::InvalidConfig("weights"),
        })
    }

    /// Writes the blob of the network's weights and configuration (not its memory) into
    /// `out`; returns its length.
    pub fn write_le_bytes(&self, out: &mut [u8]) -> Result<usize, BlobError> {
        encode(self.weights(), self.config(), out)
    }
}
