//! The ABI's status codes, and that a step through it equals the Rust API's bit for bit.
use super::*;

/// Storage with the alignment the constants promise.
#[repr(C, align(8))]
struct Buf([u8; SC_HYBRID_STATE_SIZE]);

fn buf() -> Buf {
    Buf([0; SC_HYBRID_STATE_SIZE])
}

fn reference(t: f32) -> ScReference {
    let mut r = ScReference::default();
    // SAFETY: `r` is a valid, writable ScReference.
    assert_eq!(unsafe { sc_sine_reference(t, &mut r) }, ScStatus::Ok);
    r
}

fn q_at(theta: f32) -> [f32; 4] {
    let mut q = [0.0; 4];
    // SAFETY: four writable floats.
    let st = unsafe { sc_kinematics(theta, q.as_mut_ptr()) };
    assert_eq!(st, ScStatus::Ok);
    q
}

#[test]
fn init_rejects_bad_buffers_and_arguments() {
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    // SAFETY: for all calls below, `p` points to SC_HYBRID_STATE_SIZE owned bytes; the sizes
    // passed never exceed that; null and misaligned pointers are what is being tested.
    unsafe {
        assert_eq!(
            sc_hybrid_init(core::ptr::null_mut(), SC_HYBRID_STATE_SIZE, f32::INFINITY),
            ScStatus::NullPointer
        );
        assert_eq!(
            sc_hybrid_init(
                p.wrapping_byte_add(1),
                SC_HYBRID_STATE_SIZE - 1,
                f32::INFINITY
            ),
            ScStatus::Misaligned
        );
        assert_eq!(
            sc_hybrid_init(p, SC_HYBRID_STATE_SIZE - 1, f32::INFINITY),
            ScStatus::BufferTooSmall
        );
        for bad in [f32::NAN, 0.0, -1.0, f32::NEG_INFINITY] {
            assert_eq!(
                sc_hybrid_init(p, SC_HYBRID_STATE_SIZE, bad),
                ScStatus::InvalidArgument,
                "{bad}"
            );
        }
        // A zeroed buffer is not a controller.
        let q = q_at(0.5);
        assert_eq!(
            sc_hybrid_reset(p, q.as_ptr(), q.as_ptr()),
            ScStatus::NotInitialized
        );
        // Neither is a sliding-mode controller's state a hybrid's.
        assert_eq!(sc_smc_init(p, SC_SMC_STATE_SIZE, 40.0), ScStatus::Ok);
        assert_eq!(
            sc_hybrid_reset(p, q.as_ptr(), q.as_ptr()),
            ScStatus::NotInitialized
        );
        assert_eq!(sc_hybrid_init(p, SC_HYBRID_STATE_SIZE, 40.0), ScStatus::Ok);
        assert_eq!(
            sc_hybrid_reset(p, core::ptr::null(), q.as_ptr()),
            ScStatus::NullPointer
        );
        assert_eq!(sc_hybrid_reset(p, q.as_ptr(), q.as_ptr()), ScStatus::Ok);
        let mut out = ScOutput::default();
        let r = reference(0.0);
        assert_eq!(
            sc_hybrid_step(p, q.as_ptr(), core::ptr::null(), 1e-3, &mut out),
            ScStatus::NullPointer
        );
        assert_eq!(
            sc_hybrid_step(p, q.as_ptr(), &r, 1e-3, core::ptr::null_mut()),
            ScStatus::NullPointer
        );
        assert_eq!(
            sc_sine_reference(f32::NAN, &mut ScReference::default()),
            ScStatus::InvalidArgument
        );
        assert_eq!(
            sc_kinematics(f32::INFINITY, [0.0f32; 4].as_mut_ptr()),
            ScStatus::InvalidArgument
        );
    }
}

#[test]
fn steps_equal_the_rust_api_and_faults_hold_the_force() {
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    let cfg = HybridConfig::<f32, 2, 2>::paper();
    let mut rust =
        ObservedController::new(ObserverConfig::paper(), Hybrid::new(cfg).unwrap()).unwrap();
    let q0 = q_at(reference(0.0).theta1_rad);
    let zero = [0.0f32; 4];
    rust.reset(&Vector4::from(q0), &Vector4::zeros()).unwrap();
    // SAFETY: `p` points to an owned, aligned buffer of the right size; the other pointers
    // are to live locals of the right types.
    unsafe {
        assert_eq!(
            sc_hybrid_init(p, SC_HYBRID_STATE_SIZE, f32::INFINITY),
            ScStatus::Ok
        );
        assert_eq!(sc_hybrid_reset(p, q0.as_ptr(), zero.as_ptr()), ScStatus::Ok);
    }
    let mech = SliderCrank::<f32>::paper();
    let sine = SineReference::<f32>::paper();
    let mut last = 0.0;
    for k in 0..500 {
        let t = k as f32 * 1e-3;
        let r = reference(t);
        let q = q_at(r.theta1_rad + 0.003);
        let mut out = ScOutput::default();
        // SAFETY: as above.
        let st = unsafe { sc_hybrid_step(p, q.as_ptr(), &r, 1e-3, &mut out) };
        let (_, want) = rust.update(&Vector4::from(q), &sine.sample(&mech, t), 1e-3);
        assert_eq!(st, ScStatus::Ok);
        assert_eq!(out.force_n.to_bits(), want.force.to_bits(), "step {k}");
        last = out.force_n;
    }
    // A NaN measurement: fault status, the last force held, then normal again.
    let r = reference(0.5);
    let mut out = ScOutput::default();
    let nan = [f32::NAN, 0.0, 0.0, 0.3];
    // SAFETY: as above.
    let st = unsafe { sc_hybrid_step(p, nan.as_ptr(), &r, 1e-3, &mut out) };
    assert_eq!(st, ScStatus::FaultNonFiniteInput);
    assert_eq!(out.force_n, last);
    let q = q_at(r.theta1_rad);
    // SAFETY: as above.
    let st = unsafe { sc_hybrid_step(p, q.as_ptr(), &r, f32::NAN, &mut out) };
    assert_eq!(st, ScStatus::FaultNonFiniteInput);
    // SAFETY: as above.
    let st = unsafe { sc_hybrid_step(p, q.as_ptr(), &r, 1e-3, &mut out) };
    assert_eq!(st, ScStatus::Ok);
    assert!(out.force_n.is_finite());
}
