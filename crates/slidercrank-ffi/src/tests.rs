//! The ABI's status codes for every malformed state and argument, and that a step through it
//! equals the Rust API's bit for bit.
use super::*;

/// Storage with the alignment the constants promise (large enough for every kind).
#[repr(C, align(8))]
struct Buf([u8; SC_TUNED_STATE_SIZE]);

fn buf() -> Box<Buf> {
    Box::new(Buf([0; SC_TUNED_STATE_SIZE]))
}

fn reference(t: f64) -> ScReference {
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

const H: usize = SC_HYBRID_STATE_SIZE;

/// One step of the paper hybrid in `p` at t = 0 (returns the status).
fn step_h(p: *mut c_void, size: usize, dt: f32, out: &mut ScOutput) -> ScStatus {
    let r = reference(0.0);
    let q = q_at(r.theta1_rad);
    // SAFETY: `p` points to an owned buffer of at least `size` bytes (every caller).
    unsafe { sc_hybrid_step(p, size, q.as_ptr(), &r, dt, out) }
}

fn reset_h(p: *mut c_void, size: usize) -> ScStatus {
    let q = q_at(reference(0.0).theta1_rad);
    // SAFETY: as in `step_h`.
    unsafe { sc_hybrid_reset(p, size, q.as_ptr(), [0.0f32; 4].as_ptr()) }
}

#[test]
fn init_rejects_bad_buffers_and_arguments() {
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    // SAFETY: for all calls below, `p` points to SC_TUNED_STATE_SIZE owned bytes; the sizes
    // passed never exceed that; null and misaligned pointers are what is being tested.
    unsafe {
        assert_eq!(
            sc_hybrid_init(core::ptr::null_mut(), H, f32::INFINITY),
            ScStatus::NullPointer
        );
        // Aligned to 4 but not to the documented 8.
        assert_eq!(
            sc_hybrid_init(p.wrapping_byte_add(4), H, f32::INFINITY),
            ScStatus::Misaligned
        );
        assert_eq!(
            sc_hybrid_init(p, H - 1, f32::INFINITY),
            ScStatus::BufferTooSmall
        );
        assert_eq!(sc_smc_init(p, 4, 40.0), ScStatus::BufferTooSmall);
        assert_eq!(
            sc_tuned_init(p, SC_TUNED_STATE_SIZE - 8, SC_TUNED_FORCE_LIMIT_N),
            ScStatus::BufferTooSmall
        );
        for bad in [f32::NAN, 0.0, -1.0, f32::NEG_INFINITY, -0.0] {
            assert_eq!(
                sc_hybrid_init(p, H, bad),
                ScStatus::InvalidArgument,
                "{bad}"
            );
            assert_eq!(
                sc_tuned_init(p, SC_TUNED_STATE_SIZE, bad),
                ScStatus::InvalidArgument
            );
        }
        assert_eq!(
            sc_sine_reference(f64::NAN, &mut ScReference::default()),
            ScStatus::InvalidArgument
        );
        assert_eq!(
            sc_sine_reference(2e12, &mut ScReference::default()),
            ScStatus::InvalidArgument
        );
        assert_eq!(
            sc_kinematics(f32::INFINITY, [0.0f32; 4].as_mut_ptr()),
            ScStatus::InvalidArgument
        );
    }
}

#[test]
fn reset_and_step_check_size_alignment_tag_and_order() {
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    let mut out = ScOutput::default();
    // A zeroed buffer is not a controller.
    assert_eq!(reset_h(p, H), ScStatus::NotInitialized);
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::NotInitialized);
    // Neither is a sliding-mode controller's state a hybrid's.
    // SAFETY: `p` points to an owned buffer of SC_TUNED_STATE_SIZE bytes.
    let st = unsafe { sc_smc_init(p, SC_SMC_STATE_SIZE, 40.0) };
    assert_eq!(st, ScStatus::Ok);
    assert_eq!(reset_h(p, H), ScStatus::NotInitialized);
    // SAFETY: as above.
    assert_eq!(unsafe { sc_hybrid_init(p, H, 40.0) }, ScStatus::Ok);
    // Every call takes the size and checks it before reading.
    assert_eq!(reset_h(p, 4), ScStatus::BufferTooSmall);
    assert_eq!(step_h(p, H - 1, 1e-3, &mut out), ScStatus::BufferTooSmall);
    assert_eq!(reset_h(p.wrapping_byte_add(4), H), ScStatus::Misaligned);
    assert_eq!(
        step_h(core::ptr::null_mut(), H, 1e-3, &mut out),
        ScStatus::NullPointer
    );
    // A step after init but before reset is refused.
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::NotReset);
    let q = q_at(0.5);
    // SAFETY: as above; the null pointer is what is being tested.
    unsafe {
        assert_eq!(
            sc_hybrid_reset(p, H, core::ptr::null(), q.as_ptr()),
            ScStatus::NullPointer
        );
        let nan = [f32::NAN; 4];
        assert_eq!(
            sc_hybrid_reset(p, H, q.as_ptr(), nan.as_ptr()),
            ScStatus::InvalidArgument
        );
    }
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::NotReset);
    assert_eq!(reset_h(p, H), ScStatus::Ok);
    // Absurd sample times are argument errors and change nothing.
    for dt in [f32::NAN, 0.0, -1e-3, 1e-9, 0.5, 1e30, f32::INFINITY] {
        let mut o = ScOutput {
            force_n: 123.0,
            ..ScOutput::default()
        };
        assert_eq!(
            step_h(p, H, dt, &mut o),
            ScStatus::InvalidArgument,
            "dt = {dt}"
        );
        assert_eq!(o.force_n, 123.0);
    }
    let r = reference(0.0);
    let q = q_at(r.theta1_rad);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            sc_hybrid_step(p, H, q.as_ptr(), core::ptr::null(), 1e-3, &mut out),
            ScStatus::NullPointer
        );
        assert_eq!(
            sc_hybrid_step(p, H, q.as_ptr(), &r, 1e-3, core::ptr::null_mut()),
            ScStatus::NullPointer
        );
    }
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::Ok);
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::Ok);
    assert_eq!(out.samples, 2, "the refused calls are not counted");
}

/// The header at the start of a buffer.
fn header_of(b: &mut Buf) -> &mut Header {
    // SAFETY: `Buf` is 8-aligned and larger than a header; every bit pattern is a valid
    // `Header`; the borrow of `b` is exclusive.
    unsafe { &mut *b.0.as_mut_ptr().cast::<Header>() }
}

#[test]
fn forged_headers_and_fields_are_refused() {
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    let mut out = ScOutput::default();
    // SAFETY: `p` points to an owned buffer of SC_TUNED_STATE_SIZE bytes.
    assert_eq!(unsafe { sc_hybrid_init(p, H, 40.0) }, ScStatus::Ok);
    assert_eq!(reset_h(p, H), ScStatus::Ok);
    let good = *header_of(&mut b);
    // Another layout version, or another size, with a valid checksum: another build's state.
    let mut h = good;
    h.tag = PaperHybrid::FAMILY | (SC_ABI_VERSION + 1);
    *header_of(&mut b) = h.sealed();
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::LayoutMismatch);
    assert_eq!(reset_h(p, H), ScStatus::LayoutMismatch);
    let mut h = good;
    h.size += 8;
    *header_of(&mut b) = h.sealed();
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::LayoutMismatch);
    // The old 4-byte tag alone (the right tag, a garbage rest) is refused.
    let mut h = good;
    h.samples = 0xdead_beef;
    *header_of(&mut b) = h;
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::Corrupted);
    let mut h = good;
    h.flags = 0xff;
    *header_of(&mut b) = h.sealed();
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::Corrupted);
    *header_of(&mut b) = good;
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::Ok);
    // A valid header on garbage: every enum and bool byte the step branches on is checked
    // (here the whole controller is 0xA5, which is no valid discriminant).
    b.0[size_of::<Header>()..].fill(0xa5);
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::Corrupted);
    // `reset` does not read the old controller: it rebuilds it and the state works again.
    assert_eq!(reset_h(p, H), ScStatus::Ok);
    assert_eq!(step_h(p, H, 1e-3, &mut out), ScStatus::Ok);
    assert!(out.force_n.is_finite());
}

#[test]
fn each_validated_byte_is_checked() {
    // Flip each byte of the controller to every value in turn; the step must never crash:
    // it either refuses the state or runs (on a float or counter byte). Counts the bytes whose
    // corruption is refused (the discriminants the checks reach) and checks there are some in
    // each kind.
    fn sweep<K: Kind>(
        init: unsafe extern "C" fn(*mut c_void, usize, f32) -> ScStatus,
        reset: unsafe extern "C" fn(*mut c_void, usize, *const f32, *const f32) -> ScStatus,
        step: unsafe extern "C" fn(
            *mut c_void,
            usize,
            *const f32,
            *const ScReference,
            f32,
            *mut ScOutput,
        ) -> ScStatus,
    ) -> usize {
        let mut b = buf();
        let p = b.0.as_mut_ptr().cast::<c_void>();
        let r = reference(0.0);
        let q = q_at(r.theta1_rad);
        // SAFETY: `p` points to an owned buffer of SC_TUNED_STATE_SIZE >= K::SIZE bytes.
        unsafe {
            assert_eq!(init(p, K::SIZE, 40.0), ScStatus::Ok);
            assert_eq!(
                reset(p, K::SIZE, q.as_ptr(), [0.0; 4].as_ptr()),
                ScStatus::Ok
            );
        }
        let pristine: Vec<u8> = b.0.to_vec();
        let mut refused = 0;
        for i in size_of::<Header>()..size_of::<Slot<Loop<K>>>() {
            b.0.copy_from_slice(&pristine);
            b.0[i] = 0xa5;
            let mut out = ScOutput::default();
            // SAFETY: as above.
            let st = unsafe { step(p, K::SIZE, q.as_ptr(), &r, 1e-3, &mut out) };
            if st == ScStatus::Corrupted {
                refused += 1;
            }
        }
        refused
    }
    let h = sweep::<PaperHybrid>(sc_hybrid_init, sc_hybrid_reset, sc_hybrid_step);
    let t = sweep::<TunedHybrid>(sc_tuned_init, sc_tuned_reset, sc_tuned_step);
    let s = sweep::<PaperSmc>(sc_smc_init, sc_smc_reset, sc_smc_step);
    // Hybrid: 2 features + law + the observer's model term, projection and gate switch +
    // gradient + 4 adaptation switches + the controller's 2 output flags + the observer's
    // fault + the composition's 2 output flags = 16; tuned: 5 features, 19; SMC: law, primed,
    // 2 output flags, the observer's 3 + fault, the composition's 2 = 10. (Not reached: the
    // observer's and the network's private flags, the switching enums' tags.)
    assert_eq!(
        (h, t, s),
        (16, 19, 10),
        "bytes refused when corrupted (hybrid, tuned, smc)"
    );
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
        assert_eq!(sc_hybrid_init(p, H, f32::INFINITY), ScStatus::Ok);
        assert_eq!(
            sc_hybrid_reset(p, H, q0.as_ptr(), zero.as_ptr()),
            ScStatus::Ok
        );
    }
    let mech = SliderCrank::<f32>::paper();
    let sine = SineReference::<f32>::paper();
    let mut last = 0.0;
    for k in 0..500 {
        let t = k as f32 * 1e-3;
        let r = reference(f64::from(t));
        let q = q_at(r.theta1_rad + 0.003);
        let mut out = ScOutput::default();
        // SAFETY: as above.
        let st = unsafe { sc_hybrid_step(p, H, q.as_ptr(), &r, 1e-3, &mut out) };
        let (_, want) = rust.update(&Vector4::from(q), &sine.sample(&mech, t), 1e-3);
        assert_eq!(st, ScStatus::Ok);
        assert_eq!(out.force_n.to_bits(), want.force.to_bits(), "step {k}");
        assert_eq!(out.samples, k + 1);
        last = out.force_n;
    }
    // A NaN measurement: fault status, the last force held, then normal again.
    let r = reference(0.5);
    let mut out = ScOutput::default();
    let nan = [f32::NAN, 0.0, 0.0, 0.3];
    // SAFETY: as above.
    let st = unsafe { sc_hybrid_step(p, H, nan.as_ptr(), &r, 1e-3, &mut out) };
    assert_eq!(st, ScStatus::FaultNonFiniteInput);
    assert_eq!(out.force_n, last);
    let q = q_at(r.theta1_rad);
    // SAFETY: as above.
    let st = unsafe { sc_hybrid_step(p, H, q.as_ptr(), &r, 1e-3, &mut out) };
    assert_eq!(st, ScStatus::Ok);
    assert!(out.force_n.is_finite());
}

#[test]
fn the_tuned_init_is_the_tuned_controller() {
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    let cfg = HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned();
    let mut rust =
        ObservedController::new(ObserverConfig::tuned(), Hybrid::new(cfg).unwrap()).unwrap();
    let q0 = q_at(reference(0.0).theta1_rad);
    rust.reset(&Vector4::from(q0), &Vector4::zeros()).unwrap();
    let n = SC_TUNED_STATE_SIZE;
    // SAFETY: `p` points to an owned, aligned buffer of SC_TUNED_STATE_SIZE bytes.
    unsafe {
        assert_eq!(sc_tuned_init(p, n, SC_TUNED_FORCE_LIMIT_N), ScStatus::Ok);
        assert_eq!(
            sc_tuned_reset(p, n, q0.as_ptr(), [0.0; 4].as_ptr()),
            ScStatus::Ok
        );
        // A tuned state is no paper hybrid's.
        assert_eq!(
            sc_hybrid_step(
                p,
                H,
                q0.as_ptr(),
                &reference(0.0),
                1e-3,
                &mut ScOutput::default()
            ),
            ScStatus::NotInitialized
        );
    }
    let mech = SliderCrank::<f32>::paper();
    let sine = SineReference::<f32>::paper();
    let mut peak = 0.0f32;
    for k in 0..2000 {
        let t = k as f32 * 1e-3;
        let r = reference(f64::from(t));
        let q = q_at(r.theta1_rad + 0.002 * (k % 7) as f32);
        let mut out = ScOutput::default();
        // SAFETY: as above.
        let st = unsafe { sc_tuned_step(p, n, q.as_ptr(), &r, 1e-3, &mut out) };
        let (_, want) = rust.update(&Vector4::from(q), &sine.sample(&mech, t), 1e-3);
        assert_eq!(st, ScStatus::Ok);
        assert_eq!(out.force_n.to_bits(), want.force.to_bits(), "step {k}");
        peak = peak.max(out.force_n.abs());
    }
    assert!(peak <= SC_TUNED_FORCE_LIMIT_N, "{peak}");
}

#[test]
fn the_reference_time_is_f64_and_stays_exact_after_hours() {
    // At t = 2^14 s (4.5 h) an f32 time has a 2 ms resolution; in f64 the reference equals the
    // f64 Rust reference to f32 accuracy, and 1 ms steps stay 1 ms steps.
    let mech = SliderCrank::<f64>::paper();
    // The f64 reference with the f32 preset's frequency (2.5133 rounded to f32), which is the
    // one the ABI evaluates.
    let mut sine = SineReference::<f64>::paper();
    sine.omega = f64::from(SineReference::<f32>::paper().omega);
    let mut worst = 0.0f64;
    for k in 0..200 {
        let t = 16384.0 + 1e-3 * f64::from(k);
        let r = reference(t);
        let want = sine.sample(&mech, t);
        assert_eq!(r.t_s, t);
        worst = worst.max((f64::from(r.a_m) - want.a).abs());
        worst = worst.max((f64::from(r.da_m_s) - want.da).abs() * 1e-3);
    }
    // f32 evaluation of 0.3 sin(.) + 0.3 with a time reduced to one period: ~1e-7 m; with the
    // time in f32 the error would be up to 0.3 * 2.5 * 1e-3 = 0.75 mm.
    assert!(worst < 2e-6, "{worst}");
    // The crank angle keeps counting turns (-2 pi per period), as the Rust reference's does.
    let t = 7.3;
    let (r, want) = (reference(t), sine.sample(&mech, t));
    assert!(
        (f64::from(r.theta1_rad) - want.theta1).abs() < 1e-5,
        "{} {}",
        r.theta1_rad,
        want.theta1
    );
}
