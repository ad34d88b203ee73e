//! Arbitrary bytes -> the SRWNN blob loader, for the tuned size (5 x 8) and the paper's
//! (2 x 2), f32 and f64: the bytes themselves, and the bytes XORed into a valid blob (so that
//! the fuzzer also reaches the checks past the header). Never panics; what it accepts is
//! finite and loads again from the blob it writes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use slidercrank_control::srwnn::Srwnn;

fn check<T, const NI: usize, const NW: usize>(data: &[u8])
where
    T: slidercrank_control::srwnn::BlobScalar + slidercrank_control::Real,
{
    if let Ok(net) = Srwnn::<T, NI, NW>::from_le_bytes(data) {
        let w = net.weights();
        assert!(w.first_non_finite().is_none(), "accepted non-finite weights");
        // What was accepted is written back to a blob that loads to the same network.
        let mut out = vec![0u8; data.len().max(64 * 1024)];
        let n = net.write_le_bytes(&mut out).expect("an accepted network is writable");
        let back = Srwnn::<T, NI, NW>::from_le_bytes(&out[..n]).expect("its own blob loads");
        assert_eq!(back.weights(), net.weights());
    }
}

fuzz_target!(|data: &[u8]| {
    let mut valid = vec![0u8; 4096];
    let n = Srwnn::<f32, 2, 2>::paper().write_le_bytes(&mut valid).expect("paper blob");
    valid.truncate(n);
    for (i, b) in data.iter().enumerate() {
        valid[i % n] ^= b;
    }
    check::<f32, 2, 2>(&valid);
    check::<f32, 5, 8>(data);
    check::<f64, 5, 8>(data);
    check::<f32, 2, 2>(data);
    check::<f64, 2, 2>(data);
});
