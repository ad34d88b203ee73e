//! Version 2 of the weight blob (a network with its normalization) and the loading of
//! version-1 blobs with the presets' normalization.

use slidercrank_control::hybrid::normalization::{
    derive, Normalization, NormalizationRules, ReferenceEnvelope,
};
use slidercrank_control::hybrid::{Feature, InputSpec, TUNED_OUTPUT_SCALE};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::srwnn::{
    blob_len, blob_len_v2, crc32, decode, decode_normalized, encode_normalized, v1_normalization,
    BlobError, BlobHeader, Dtype, Srwnn, Weights,
};

/// The fixture network's v1 blob, written by Python before version 2 existed.
const BLOB_V1_F64: &[u8] = include_bytes!("fixtures/trained_3x4_f64.srwnn");

fn small_crank_normalization() -> Normalization<f64, 5> {
    let mech = SliderCrank::new(Params {
        l1: 0.15,
        l2: 0.45,
        lc1: 0.075,
        lc2: 0.225,
        ..Params::paper()
    })
    .unwrap();
    let env = ReferenceEnvelope::full_stroke(&mech, 2.0);
    derive(&mech, &env, 40.0, &NormalizationRules::default()).unwrap()
}

fn v2_blob(net: &Srwnn<f64, 5, 8>, norm: &Normalization<f64, 5>) -> Vec<u8> {
    let mut out = vec![0u8; blob_len_v2(Dtype::F64, 5, 8)];
    let n = encode_normalized(net.weights(), net.config(), norm, &mut out).unwrap();
    assert_eq!(n, out.len());
    out
}

#[test]
fn version_2_round_trips_the_normalization() {
    let net = Srwnn::<f64, 5, 8>::random(3);
    let norm = small_crank_normalization();
    let b = v2_blob(&net, &norm);
    // Layout: v1's length plus the output scale, NI offsets, NI scales, NI feature bytes.
    assert_eq!(b.len(), blob_len(Dtype::F64, 5, 8) + 8 * (1 + 10) + 5);
    assert_eq!(u16::from_le_bytes([b[4], b[5]]), 2);
    let h = BlobHeader::parse(&b).unwrap();
    assert_eq!((h.version, h.n_inputs, h.n_wavelons), (2, 5, 8));
    let (w, cfg, n) = decode_normalized::<f64, 5, 8>(&b).unwrap();
    assert_eq!(&w, net.weights());
    assert_eq!(&cfg, net.config());
    assert_eq!(n, Some(norm));
    // The feature codes are the last NI bytes before the checksum.
    let codes = &b[b.len() - 9..b.len() - 4];
    assert_eq!(codes, &[0, 1, 3, 4, 5]);
    // Loaders that want only the network take a v2 blob as well.
    assert_eq!(Srwnn::<f64, 5, 8>::from_le_bytes(&b).unwrap(), net);
    assert_eq!(decode::<f64, 5, 8>(&b).unwrap().0, *net.weights());

    // f32 too.
    let w32 = Weights::<f32, 5, 8>::from_slice(
        &net.weights().iter().map(|v| v as f32).collect::<Vec<_>>(),
    )
    .unwrap();
    let n32 = Normalization {
        inputs: InputSpec {
            features: norm.inputs.features,
            offset: norm.inputs.offset.map(|v| v as f32),
            scale: norm.inputs.scale.map(|v| v as f32),
        },
        output_scale: norm.output_scale as f32,
    };
    let mut out = vec![0u8; blob_len_v2(Dtype::F32, 5, 8)];
    let c32 = slidercrank_control::srwnn::SrwnnConfig::<f32>::default();
    encode_normalized(&w32, &c32, &n32, &mut out).unwrap();
    let (_, _, back) = decode_normalized::<f32, 5, 8>(&out).unwrap();
    assert_eq!(back, Some(n32));
}

#[test]
fn version_1_loads_with_the_preset_normalization() {
    let h = BlobHeader::parse(BLOB_V1_F64).unwrap();
    assert_eq!(h.version, 1);
    let (_, _, n) = decode_normalized::<f64, 3, 4>(BLOB_V1_F64).unwrap();
    assert_eq!(n, None);
    // A v1 blob written now (encode, no normalization) is still version 1.
    let net = Srwnn::<f64, 5, 8>::random(1);
    let mut v1 = vec![0u8; Weights::<f64, 5, 8>::BLOB_LEN];
    net.write_le_bytes(&mut v1).unwrap();
    assert_eq!(u16::from_le_bytes([v1[4], v1[5]]), 1);
    assert_eq!(decode_normalized::<f64, 5, 8>(&v1).unwrap().2, None);
    // ... and takes the presets' specs: extended + 10 N for five inputs, paper + 1 N for two.
    let n5 = v1_normalization::<f64, 5>().unwrap();
    assert_eq!(n5.inputs, InputSpec::extended());
    assert_eq!(n5.output_scale, TUNED_OUTPUT_SCALE);
    let n2 = v1_normalization::<f32, 2>().unwrap();
    assert_eq!(n2.inputs, InputSpec::paper());
    assert_eq!(n2.output_scale, 1.0);
    assert!(v1_normalization::<f64, 3>().is_none());
}

#[test]
fn bad_normalizations_are_refused() {
    let net = Srwnn::<f64, 5, 8>::random(2);
    let norm = small_crank_normalization();
    let good = v2_blob(&net, &norm);
    let fix_crc = |b: &mut Vec<u8>| {
        let body = b.len() - 4;
        let crc = crc32(&b[..body]);
        b[body..].copy_from_slice(&crc.to_le_bytes());
    };
    // An unknown feature code.
    let mut b = good.clone();
    let at = b.len() - 5;
    b[at] = 200;
    fix_crc(&mut b);
    assert_eq!(
        decode_normalized::<f64, 5, 8>(&b).unwrap_err(),
        BlobError::UnknownFeature { code: 200 }
    );
    // A zero scale (the last scale is just before the codes).
    let mut b = good.clone();
    let at = b.len() - 4 - 5 - 8;
    b[at..at + 8].copy_from_slice(&0.0f64.to_le_bytes());
    fix_crc(&mut b);
    assert_eq!(
        decode_normalized::<f64, 5, 8>(&b).unwrap_err(),
        BlobError::InvalidNormalization("inputs.scale")
    );
    // A v2 blob cut to the v1 length is refused by its length.
    let mut b = good[..blob_len(Dtype::F64, 5, 8)].to_vec();
    fix_crc(&mut b);
    assert!(matches!(
        BlobHeader::parse(&b),
        Err(BlobError::BadLength { .. })
    ));
    // Version 3 does not exist.
    let mut b = good.clone();
    b[4] = 3;
    fix_crc(&mut b);
    assert_eq!(
        BlobHeader::parse(&b),
        Err(BlobError::UnsupportedVersion { found: 3 })
    );
    // The writer refuses a non-finite output scale and leaves the buffer alone.
    let mut bad = norm;
    bad.output_scale = f64::NAN;
    let mut out = vec![7u8; blob_len_v2(Dtype::F64, 5, 8)];
    assert_eq!(
        encode_normalized(net.weights(), net.config(), &bad, &mut out),
        Err(BlobError::InvalidNormalization("output_scale"))
    );
    assert!(out.iter().all(|b| *b == 7));
    // Every truncation is refused without a panic.
    for i in 0..good.len() {
        assert!(decode_normalized::<f64, 5, 8>(&good[..i]).is_err());
    }
    assert_eq!(norm.inputs.features[2], Feature::RefPos);
}
