//! The stable (proptest) versions of the fuzz targets `fuzz/fuzz_targets/recovery.rs` and
//! `fuzz/fuzz_targets/blob_loader.rs`, run by `cargo test` everywhere (the libFuzzer versions
//! need a nightly toolchain, `make fuzz-smoke`):
//!
//! * one burst of arbitrary f32 readings (any bit pattern) of the slider, the crank or both in
//!   a clean 1 kHz stream, fed to the tuned 5 x 8 hybrid and the tuned SMC behind the paper's
//!   observer: every force finite and within the limit (re-acquisition after the burst is the
//!   composition's recovery, issue 17; it is checked where it holds today: for the SMC, no
//!   fault 0.5 s after a burst of non-finite readings);
//! * the SRWNN blob loader on arbitrary bytes and on random edits of a valid blob: never a
//!   panic; what it accepts is finite and loads again from the blob it writes.
use nalgebra::Vector4;
use proptest::prelude::*;
use slidercrank_control::control::{Controller, Fault, ForceLimit};
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW};
use slidercrank_control::model::SliderCrank;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::reference::SineReference;
use slidercrank_control::smc::{Smc, SmcConfig};
use slidercrank_control::srwnn::{BlobScalar, Srwnn};
use slidercrank_control::Real;

const LIMIT: f32 = 40.0;

/// Runs 1.2 s with the burst `values` (cycled) at samples `start..start + len` on `which`
/// (0 slider, 1 crank, 2 both); returns the last sample in fault.
fn burst<C: Controller<f32>>(
    ctrl: C,
    start: usize,
    len: usize,
    which: u8,
    values: &[f32],
) -> Option<usize> {
    let mech = SliderCrank::<f32>::paper();
    let sine = SineReference::<f32>::paper();
    let mut oc = ObservedController::new(ObserverConfig::paper(), ctrl).unwrap();
    let q0 = mech.kinematics(sine.sample(&mech, 0.0).theta1).q;
    oc.reset(&q0, &Vector4::zeros()).unwrap();
    let mut last_fault = None;
    for k in 0..1200 {
        let r = sine.sample(&mech, k as f32 * 1e-3);
        let mut q = mech.kinematics(r.theta1).q;
        if (start..start + len).contains(&k) {
            let v = values[(k - start) % values.len()];
            if which != 1 {
                q[3] = v;
            }
            if which != 0 {
                q[0] = v;
            }
        }
        let (_, out) = oc.update(&q, &r, 1e-3);
        assert!(
            out.force.is_finite() && out.force.abs() <= LIMIT,
            "k = {k}: {out:?}"
        );
        if out.fault != Fault::None {
            last_fault = Some(k);
        }
    }
    last_fault
}

fn tuned_hybrid() -> Hybrid<f32, TUNED_NI, TUNED_NW> {
    let mut cfg = HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned();
    cfg.smc.force_limit = ForceLimit::new(LIMIT).unwrap();
    Hybrid::new(cfg).unwrap()
}

fn tuned_smc() -> Smc<f32> {
    Smc::new(SmcConfig {
        force_limit: ForceLimit::new(LIMIT).unwrap(),
        ..SmcConfig::tuned()
    })
    .unwrap()
}

fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        Just(f32::NAN),
        Just(0.0f32),
        Just(1e30f32),
        Just(9.18e35f32),
        -1.0f32..1.0,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn a_burst_of_arbitrary_readings_keeps_the_force_finite_and_limited(
        start in 200usize..700,
        len in 1usize..200,
        which in 0u8..3,
        values in prop::collection::vec(any_f32(), 1..8),
        hybrid in any::<bool>(),
    ) {
        if hybrid {
            burst(tuned_hybrid(), start, len, which, &values);
        } else {
            burst(tuned_smc(), start, len, which, &values);
        }
    }

    #[test]
    fn the_smc_reacquires_after_non_finite_readings(
        start in 200usize..600,
        len in 1usize..200,
        which in 0u8..3,
    ) {
        let last = burst(tuned_smc(), start, len, which, &[f32::NAN, f32::INFINITY]);
        prop_assert!(last.is_some_and(|k| k < start + len + 500), "last fault at {last:?}");
    }
}

/// The blob-loader property for one type and size.
fn loads_back<T: BlobScalar + Real, const NI: usize, const NW: usize>(data: &[u8]) {
    if let Ok(net) = Srwnn::<T, NI, NW>::from_le_bytes(data) {
        assert!(net.weights().first_non_finite().is_none());
        let mut out = vec![0u8; 64 * 1024];
        let n = net.write_le_bytes(&mut out).unwrap();
        let back = Srwnn::<T, NI, NW>::from_le_bytes(&out[..n]).unwrap();
        assert_eq!(back.weights(), net.weights());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn the_blob_loader_never_panics(data in prop::collection::vec(any::<u8>(), 0..1200)) {
        loads_back::<f32, 5, 8>(&data);
        loads_back::<f64, 5, 8>(&data);
        loads_back::<f32, 2, 2>(&data);
        loads_back::<f64, 2, 2>(&data);
    }

    #[test]
    fn edits_of_a_valid_blob_are_refused_or_load(
        edits in prop::collection::vec((any::<usize>(), any::<u8>()), 1..6),
    ) {
        let mut blob = vec![0u8; 4096];
        let n = Srwnn::<f32, 2, 2>::paper().write_le_bytes(&mut blob).unwrap();
        blob.truncate(n);
        loads_back::<f32, 2, 2>(&blob);
        for (i, x) in edits {
            blob[i % n] ^= x;
        }
        loads_back::<f32, 2, 2>(&blob);
    }
}
