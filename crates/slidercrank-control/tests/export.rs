//! The weight blob and the exported Rust constants: round trips in both dtypes, every refusal
//! of a bad blob (without a panic), and a network trained and exported by the Python package
//! (the fixtures in `tests/fixtures/`, written by `tests/test_export.py --write-fixtures`)
//! giving bit-for-bit the outputs Python recorded.

use proptest::prelude::*;
use slidercrank_control::srwnn::{
    blob_len, crc32, decode, BlobError, BlobHeader, Dtype, Srwnn, SrwnnConfig, Weights,
    BLOB_HEADER_LEN,
};

mod exported {
    // What `SRWNN.to_rust("TRAINED")` printed for the fixture network (compiled here, so a
    // change of the generator or of `Weights` that breaks the source fails this build).
    include!("fixtures/trained_3x4.rs");
}

/// The fixture network's blobs as `SRWNN.to_bytes("f64")` and `to_bytes("f32")` wrote them.
const BLOB_F64: &[u8] = include_bytes!("fixtures/trained_3x4_f64.srwnn");
const BLOB_F32: &[u8] = include_bytes!("fixtures/trained_3x4_f32.srwnn");
/// Inputs and the outputs Python computed with the network, as f64 bit patterns in hex: one
/// line per sample, `x_0 x_1 x_2 y`.
const IO: &str = include_str!("fixtures/trained_3x4_io.txt");

fn blob<T, const NI: usize, const NW: usize>(net: &Srwnn<T, NI, NW>) -> Vec<u8>
where
    T: slidercrank_control::srwnn::BlobScalar,
{
    let mut out = vec![0u8; Weights::<T, NI, NW>::BLOB_LEN];
    let n = net.write_le_bytes(&mut out).unwrap();
    assert_eq!(n, out.len());
    out
}

/// Rewrites the checksum after an edit, so that a test reaches the check behind it.
fn fix_crc(b: &mut [u8]) {
    let body = b.len() - 4;
    let crc = crc32(&b[..body]);
    b[body..].copy_from_slice(&crc.to_le_bytes());
}

fn inputs(n: usize, ni: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| {
            (0..ni)
                .map(|k| (0.013 * i as f64 * (1.0 + k as f64) + 0.5 * k as f64).sin())
                .collect()
        })
        .collect()
}

#[test]
fn crc32_is_the_ieee_checksum() {
    // The standard check value of CRC-32/ISO-HDLC (zlib, PNG).
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    assert_eq!(crc32(b""), 0);
}

#[test]
fn layout_of_the_header() {
    let net = Srwnn::<f64, 2, 2>::paper();
    let b = blob(&net);
    assert_eq!(b.len(), 16 + (2 + 16) * 8 + 4);
    assert_eq!(&b[0..4], b"SRWN");
    assert_eq!(u16::from_le_bytes([b[4], b[5]]), 1);
    assert_eq!(b[6], 8);
    assert_eq!(b[7], 0);
    assert_eq!(u16::from_le_bytes([b[8], b[9]]), 2);
    assert_eq!(u16::from_le_bytes([b[10], b[11]]), 2);
    assert_eq!(u32::from_le_bytes([b[12], b[13], b[14], b[15]]), 16);
    // d_min, sensitivity_limit, then a_0 = 0.1999.
    let f = |i: usize| f64::from_le_bytes(b[16 + 8 * i..24 + 8 * i].try_into().unwrap());
    assert_eq!(f(0), 1e-3);
    assert_eq!(f(1), 1e8);
    assert_eq!(f(2), 0.1999);
    assert_eq!(f(17), 1.2); // w_2, the last weight
    let h = BlobHeader::parse(&b).unwrap();
    assert_eq!(
        (h.dtype, h.n_inputs, h.n_wavelons, h.n_weights),
        (Dtype::F64, 2, 2, 16)
    );
    assert_eq!(blob_len(Dtype::F32, 5, 8), 16 + 135 * 4 + 4);
    assert_eq!(Weights::<f32, 5, 8>::BLOB_LEN, blob_len(Dtype::F32, 5, 8));
}

fn round_trip<const NI: usize, const NW: usize>(seed: u64) {
    let cfg = SrwnnConfig {
        d_min: 2e-3,
        sensitivity_limit: 1e6,
    };
    let mut w = *Srwnn::<f64, NI, NW>::random(seed).weights();
    // Self-feedback on, so the outputs depend on the memory (a stronger test of equality).
    w.theta[0][0] = 0.8;
    let net = Srwnn::new(w, cfg).unwrap();
    let b = blob(&net);
    let mut back = Srwnn::<f64, NI, NW>::from_le_bytes(&b).unwrap();
    assert_eq!(back, net);
    let mut orig = net;
    for x in inputs(300, NI) {
        let x: [f64; NI] = core::array::from_fn(|k| x[k]);
        let (y0, y1) = (orig.forward(&x).unwrap(), back.forward(&x).unwrap());
        assert_eq!(y0.to_bits(), y1.to_bits());
    }
    // f32: the same through its own type.
    let w32 = Weights::<f32, NI, NW>::from_slice(
        &net.weights().iter().map(|v| v as f32).collect::<Vec<_>>(),
    )
    .unwrap();
    let c32 = SrwnnConfig {
        d_min: 2e-3f32,
        sensitivity_limit: 1e6f32,
    };
    let n32 = Srwnn::new(w32, c32).unwrap();
    let b32 = blob(&n32);
    assert_eq!(b32.len(), blob_len(Dtype::F32, NI, NW));
    assert_eq!(Srwnn::<f32, NI, NW>::from_le_bytes(&b32).unwrap(), n32);
    let (w, c) = decode::<f32, NI, NW>(&b32).unwrap();
    assert_eq!((w, c), (w32, c32));
}

#[test]
fn round_trips_bit_for_bit_in_both_dtypes() {
    round_trip::<1, 1>(1);
    round_trip::<2, 2>(2);
    round_trip::<3, 4>(3);
    round_trip::<5, 8>(4);
    round_trip::<6, 16>(5);
}

#[test]
fn refuses_bad_blobs_with_the_reason() {
    let good = blob(&Srwnn::<f64, 2, 3>::random(9));
    let load = |b: &[u8]| Srwnn::<f64, 2, 3>::from_le_bytes(b).map(|_| ());
    assert_eq!(load(&good), Ok(()));

    for len in 0..BLOB_HEADER_LEN {
        assert_eq!(load(&good[..len]), Err(BlobError::TooShort { len }));
    }
    let edit = |f: &dyn Fn(&mut Vec<u8>), crc: bool| {
        let mut b = good.clone();
        f(&mut b);
        if crc {
            fix_crc(&mut b);
        }
        load(&b)
    };
    assert_eq!(edit(&|b| b[0] = b'X', false), Err(BlobError::BadMagic));
    assert_eq!(
        edit(&|b| b[4] = 3, false),
        Err(BlobError::UnsupportedVersion { found: 3 })
    );
    // Version 2 exists (with a normalization, tests/blob_v2.rs): a v1 body is too short.
    assert!(matches!(
        edit(&|b| b[4] = 2, false),
        Err(BlobError::BadLength { .. })
    ));
    assert_eq!(
        edit(&|b| b[6] = 2, false),
        Err(BlobError::UnknownDtype { code: 2 })
    );
    assert_eq!(edit(&|b| b[7] = 1, false), Err(BlobError::BadReserved));
    assert_eq!(
        edit(&|b| b[12] = 99, false),
        Err(BlobError::InconsistentSizes)
    );
    // Zero sizes, consistent LEN = 0: still refused.
    assert_eq!(
        edit(&|b| b[8..16].copy_from_slice(&[0; 8]), false),
        Err(BlobError::InconsistentSizes)
    );
    let n = good.len();
    assert_eq!(
        edit(&|b| b.truncate(n - 1), false),
        Err(BlobError::BadLength {
            expected: n,
            got: n - 1
        })
    );
    assert_eq!(
        edit(&|b| b.push(0), false),
        Err(BlobError::BadLength {
            expected: n,
            got: n + 1
        })
    );
    assert!(matches!(
        edit(&|b| b[40] ^= 1, false),
        Err(BlobError::Checksum { .. })
    ));
    // Valid structure, other sizes or dtype than asked for.
    let other = blob(&Srwnn::<f64, 3, 2>::random(9));
    assert_eq!(
        load(&other),
        Err(BlobError::WrongSizes {
            expected: (2, 3),
            found: (3, 2)
        })
    );
    assert_eq!(
        Weights::<f32, 2, 3>::from_le_bytes(&good),
        Err(BlobError::WrongDtype {
            expected: Dtype::F32,
            found: Dtype::F64
        })
    );
    // Non-finite values behind a valid checksum.
    let put = |b: &mut Vec<u8>, i: usize, v: f64| {
        b[16 + 8 * i..24 + 8 * i].copy_from_slice(&v.to_le_bytes())
    };
    assert_eq!(
        edit(&|b| put(b, 0, 0.0), true),
        Err(BlobError::InvalidConfig("d_min"))
    );
    assert_eq!(
        edit(&|b| put(b, 0, -1e-3), true),
        Err(BlobError::InvalidConfig("d_min"))
    );
    assert_eq!(
        edit(&|b| put(b, 1, f64::NAN), true),
        Err(BlobError::InvalidConfig("sensitivity_limit"))
    );
    assert_eq!(
        edit(&|b| put(b, 2 + 5, f64::INFINITY), true),
        Err(BlobError::NonFiniteWeight { index: 5 })
    );
    assert_eq!(
        edit(&|b| put(b, 2 + 20, f64::NAN), true),
        Err(BlobError::NonFiniteWeight { index: 20 })
    );
}

#[test]
fn every_single_bit_error_and_every_truncation_is_refused() {
    let good = blob(&Srwnn::<f32, 5, 8>::random(3));
    for i in 0..good.len() {
        assert!(Srwnn::<f32, 5, 8>::from_le_bytes(&good[..i]).is_err());
        for bit in 0..8 {
            let mut b = good.clone();
            b[i] ^= 1 << bit;
            assert!(
                Srwnn::<f32, 5, 8>::from_le_bytes(&b).is_err(),
                "byte {i} bit {bit}"
            );
        }
    }
}

#[test]
fn the_writer_refuses_what_no_reader_accepts() {
    let net = Srwnn::<f64, 2, 2>::paper();
    let mut small = [7u8; 20];
    assert_eq!(
        net.write_le_bytes(&mut small),
        Err(BlobError::BufferTooSmall {
            needed: 164,
            got: 20
        })
    );
    assert_eq!(small, [7u8; 20]);
    let mut w = *net.weights();
    w.w[1] = f64::INFINITY;
    let mut out = [0u8; 164];
    assert_eq!(
        w.write_le_bytes(net.config(), &mut out),
        Err(BlobError::NonFiniteWeight { index: 15 })
    );
    assert_eq!(out, [0u8; 164]);
    // A larger buffer: the blob goes at its front.
    let mut big = [0u8; 200];
    assert_eq!(net.write_le_bytes(&mut big), Ok(164));
    assert_eq!(Srwnn::<f64, 2, 2>::from_le_bytes(&big[..164]).unwrap(), net);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Arbitrary bytes, and arbitrary bytes behind a valid header, never panic.
    #[test]
    fn arbitrary_bytes_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..400),
                                   head in 0usize..3) {
        let mut b = Vec::new();
        if head > 0 {
            b.extend_from_slice(b"SRWN\x01\x00");
            b.push(if head == 1 { 4 } else { 8 });
            b.push(0);
        }
        b.extend_from_slice(&tail);
        let _ = BlobHeader::parse(&b);
        let _ = Srwnn::<f64, 2, 2>::from_le_bytes(&b);
        let _ = Weights::<f32, 5, 8>::from_le_bytes(&b);
    }
}

fn io_rows() -> Vec<([f64; 3], f64)> {
    IO.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|h| f64::from_bits(u64::from_str_radix(h, 16).unwrap()))
                .collect();
            assert_eq!(v.len(), 4, "fixture line {l:?}");
            ([v[0], v[1], v[2]], v[3])
        })
        .collect()
}

#[test]
fn python_trained_network_gives_the_same_outputs_bit_for_bit() {
    let rows = io_rows();
    assert!(rows.len() >= 100);
    // The blob Python wrote.
    let mut net = Srwnn::<f64, 3, 4>::from_le_bytes(BLOB_F64).unwrap();
    // The generated constant holds the same weights and configuration, bit for bit.
    assert_eq!(*net.weights(), exported::TRAINED);
    assert_eq!(*net.config(), exported::TRAINED_CONFIG);
    let mut from_const = Srwnn::new(exported::TRAINED, exported::TRAINED_CONFIG).unwrap();
    // Trained (so not the random start), with self-feedback in use.
    assert!(net.weights().theta.iter().flatten().any(|t| t.abs() > 1e-3));
    for (n, (x, y)) in rows.iter().enumerate() {
        let a = net.forward(x).unwrap();
        let b = from_const.forward(x).unwrap();
        assert_eq!(a.to_bits(), y.to_bits(), "sample {n}: {a} vs {y}");
        assert_eq!(b.to_bits(), y.to_bits(), "sample {n}");
    }
    // The f32 blob holds the same weights rounded to f32.
    let (w32, c32) = decode::<f32, 3, 4>(BLOB_F32).unwrap();
    for (a, b) in w32.iter().zip(exported::TRAINED.iter()) {
        assert_eq!(a, b as f32);
    }
    assert_eq!(c32.d_min, exported::TRAINED_CONFIG.d_min as f32);
    // And runs in f32 close to the f64 outputs (f32 rounding, not a format error).
    let mut n32 = Srwnn::<f32, 3, 4>::from_le_bytes(BLOB_F32).unwrap();
    let scale = rows.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    for (x, y) in &rows {
        let v = n32.forward(&x.map(|v| v as f32)).unwrap();
        assert!(
            (f64::from(v) - y).abs() < 1e-4 * scale.max(1.0),
            "{v} vs {y}"
        );
    }
}
