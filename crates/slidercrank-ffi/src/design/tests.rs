//! `sc_design_*`: a design of the tuned controller's values runs as `sc_tuned_*` bit for bit;
//! every kind of bad design gets its status and writes nothing.
use super::*;
use crate::{sc_kinematics, sc_sine_reference, sc_tuned_init, sc_tuned_reset, sc_tuned_step};
use crate::{SC_TUNED_FORCE_LIMIT_N, SC_TUNED_STATE_SIZE};

#[repr(C, align(8))]
struct Buf([u8; SC_DESIGN_STATE_SIZE]);

fn buf() -> Box<Buf> {
    Box::new(Buf([0; SC_DESIGN_STATE_SIZE]))
}

fn layer(s: Switching<f32>) -> f32 {
    match s {
        Switching::Sign => 0.0,
        Switching::Saturation { boundary_layer } => boundary_layer,
    }
}

/// The tuned controller's configuration as a design (the test's own inverse of `configs`).
fn tuned_design() -> ScDesign {
    let h = HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned();
    let o = ObserverConfig::<f32>::tuned();
    let p = *h.model.params();
    let a = h.adaptation;
    let mut weights = [0.0; SC_DESIGN_N_WEIGHTS];
    h.weights.copy_to_slice(&mut weights).unwrap();
    ScDesign {
        version: SC_DESIGN_VERSION,
        n_inputs: 5,
        n_wavelons: 8,
        m1_kg: p.m1,
        m2_kg: p.m2,
        m3_kg: p.m3,
        l1_m: p.l1,
        l2_m: p.l2,
        lc1_m: p.lc1,
        lc2_m: p.lc2,
        izz1_kg_m2: p.izz1,
        izz2_kg_m2: p.izz2,
        izz3_kg_m2: p.izz3,
        gravity_m_s2: p.gravity,
        lambda_1_s: h.smc.lambda,
        ka_n: h.smc.ka,
        kb_n_s_m: h.smc.kb,
        boundary_layer_m_s: layer(h.smc.switching),
        paper_literal: u8::from(h.smc.law == SlidingLaw::PaperLiteral),
        ds4_filter_s: h.smc.ds4_filter,
        force_limit_n: h.smc.force_limit.max(),
        weights,
        d_min: h.net.d_min,
        sensitivity_limit: h.net.sensitivity_limit,
        input_features: h.inputs.features.map(Feature::code),
        input_offset: h.inputs.offset,
        input_scale: h.inputs.scale,
        output_scale_n: h.output_scale,
        adapt: u8::from(a.enabled),
        rate_a: a.rates.a,
        rate_m: a.rates.m,
        rate_d: a.rates.d,
        rate_theta: a.rates.theta,
        rate_w: a.rates.w,
        exact_gradient: u8::from(a.gradient == GradientMode::Exact),
        sigma_1_s: a.sigma,
        radius: a.radius,
        dead_zone_m_s: a.s4_dead_zone,
        s4_limit_m_s: a.s4_limit,
        normalize: u8::from(a.normalize),
        freeze_when_saturated: u8::from(a.freeze_when_saturated),
        freeze_delay_s: a.freeze_delay,
        s4_filter_s: a.s4_filter,
        e_modification_1_m: a.e_modification,
        authority_weighting: u8::from(a.authority_weighting),
        observer_k0: o.k0,
        observer_k1: o.k1,
        observer_lp: o.lp,
        observer_ki: o.ki,
        observer_boundary_layer: layer(o.switching),
        observer_model_term: 0,
        observer_project: u8::from(o.projection == VelocityProjection::Tangent),
        gate: u8::from(o.gate.enabled),
        gate_closure_m: o.gate.closure,
        gate_theta_rad: o.gate.innovation_theta,
        gate_a_m: o.gate.innovation_a,
        gate_reacquire_s: o.gate.reacquire_after,
        gate_arm_s: o.gate.arm_after,
    }
}

fn reference(t: f64) -> ScReference {
    let mut r = ScReference::default();
    // SAFETY: a valid, writable ScReference.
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
fn a_design_of_the_tuned_values_is_the_tuned_controller() {
    let d = tuned_design();
    assert_eq!(
        d.configs().unwrap(),
        (
            HybridConfig::<f32, TUNED_NI, TUNED_NW>::tuned(),
            ObserverConfig::tuned()
        )
    );
    let (mut a, mut b) = (buf(), buf());
    let (pa, pb) = (
        a.0.as_mut_ptr().cast::<c_void>(),
        b.0.as_mut_ptr().cast::<c_void>(),
    );
    let n = SC_DESIGN_STATE_SIZE;
    let q0 = q_at(reference(0.0).theta1_rad);
    // SAFETY: `pa`, `pb` point to owned, aligned buffers of SC_DESIGN_STATE_SIZE >=
    // SC_TUNED_STATE_SIZE bytes; `d` is a readable ScDesign.
    unsafe {
        assert_eq!(sc_design_check(&d), ScStatus::Ok);
        assert_eq!(sc_design_init(pa, n, &d), ScStatus::Ok);
        assert_eq!(
            sc_tuned_init(pb, SC_TUNED_STATE_SIZE, SC_TUNED_FORCE_LIMIT_N),
            ScStatus::Ok
        );
        // A design's state is no tuned controller's, and the other way round.
        let z = [0.0f32; 4];
        assert_eq!(
            sc_tuned_reset(pa, n, q0.as_ptr(), z.as_ptr()),
            ScStatus::NotInitialized
        );
        assert_eq!(
            sc_design_reset(pb, n, q0.as_ptr(), z.as_ptr()),
            ScStatus::NotInitialized
        );
    }
    for round in 0..2 {
        // SAFETY: as above. The second round checks that reset restarts from the design.
        unsafe {
            let z = [0.0f32; 4];
            assert_eq!(
                sc_design_reset(pa, n, q0.as_ptr(), z.as_ptr()),
                ScStatus::Ok
            );
            assert_eq!(
                sc_tuned_reset(pb, SC_TUNED_STATE_SIZE, q0.as_ptr(), z.as_ptr()),
                ScStatus::Ok
            );
        }
        for k in 0..1500 {
            let r = reference(f64::from(k as f32 * 1e-3));
            let q = q_at(r.theta1_rad + 0.002 * (k % 7) as f32);
            let (mut oa, mut ob) = (ScOutput::default(), ScOutput::default());
            // SAFETY: as above.
            let (sa, sb) = unsafe {
                (
                    sc_design_step(pa, n, q.as_ptr(), &r, 1e-3, &mut oa),
                    sc_tuned_step(pb, SC_TUNED_STATE_SIZE, q.as_ptr(), &r, 1e-3, &mut ob),
                )
            };
            assert_eq!((sa, sb), (ScStatus::Ok, ScStatus::Ok));
            assert_eq!(
                oa.force_n.to_bits(),
                ob.force_n.to_bits(),
                "round {round} step {k}"
            );
            assert_eq!(oa.weight_norm.to_bits(), ob.weight_norm.to_bits());
        }
    }
}

#[test]
fn bad_designs_get_their_status_and_write_nothing() {
    type Edit = fn(&mut ScDesign);
    let cases: &[(Edit, ScStatus)] = &[
        (|d| d.version = 2, ScStatus::DesignUnsupported),
        (|d| d.n_inputs = 2, ScStatus::DesignUnsupported),
        (|d| d.n_wavelons = 4, ScStatus::DesignUnsupported),
        (|d| d.input_features[3] = 14, ScStatus::DesignInvalidCode),
        (|d| d.paper_literal = 2, ScStatus::DesignInvalidCode),
        (|d| d.adapt = 255, ScStatus::DesignInvalidCode),
        (|d| d.exact_gradient = 7, ScStatus::DesignInvalidCode),
        (|d| d.normalize = 2, ScStatus::DesignInvalidCode),
        (|d| d.freeze_when_saturated = 2, ScStatus::DesignInvalidCode),
        (|d| d.authority_weighting = 2, ScStatus::DesignInvalidCode),
        (|d| d.observer_model_term = 3, ScStatus::DesignInvalidCode),
        (|d| d.observer_project = 2, ScStatus::DesignInvalidCode),
        (|d| d.gate = 2, ScStatus::DesignInvalidCode),
        (|d| d.lambda_1_s = 0.0, ScStatus::DesignInvalidValue),
        (|d| d.lambda_1_s = f32::NAN, ScStatus::DesignInvalidValue),
        (|d| d.ka_n = -1.0, ScStatus::DesignInvalidValue),
        (|d| d.kb_n_s_m = f32::INFINITY, ScStatus::DesignInvalidValue),
        (
            |d| d.boundary_layer_m_s = -0.1,
            ScStatus::DesignInvalidValue,
        ),
        (
            |d| d.boundary_layer_m_s = f32::NAN,
            ScStatus::DesignInvalidValue,
        ),
        (|d| d.force_limit_n = 0.0, ScStatus::DesignInvalidValue),
        (|d| d.force_limit_n = f32::NAN, ScStatus::DesignInvalidValue),
        (|d| d.weights[40] = f32::NAN, ScStatus::DesignInvalidValue),
        (|d| d.d_min = 0.0, ScStatus::DesignInvalidValue),
        (|d| d.input_scale[1] = 0.0, ScStatus::DesignInvalidValue),
        (
            |d| d.input_offset[0] = f32::INFINITY,
            ScStatus::DesignInvalidValue,
        ),
        (
            |d| d.output_scale_n = f32::NAN,
            ScStatus::DesignInvalidValue,
        ),
        (|d| d.rate_w = -1.0, ScStatus::DesignInvalidValue),
        (|d| d.radius = 0.0, ScStatus::DesignInvalidValue),
        (|d| d.s4_limit_m_s = -1.0, ScStatus::DesignInvalidValue),
        (|d| d.observer_k1[2] = -1.0, ScStatus::DesignInvalidValue),
        (
            |d| d.observer_lp[0] = f32::NAN,
            ScStatus::DesignInvalidValue,
        ),
        (
            |d| d.observer_boundary_layer = -1.0,
            ScStatus::DesignInvalidValue,
        ),
        (|d| d.gate_closure_m = 0.0, ScStatus::DesignInvalidValue),
        (|d| d.m1_kg = -1.0, ScStatus::DesignInvalidValue),
        // A rod shorter than the crank does not assemble.
        (|d| d.l2_m = 0.1, ScStatus::DesignInvalidValue),
    ];
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    let n = SC_DESIGN_STATE_SIZE;
    for (i, (edit, want)) in cases.iter().enumerate() {
        let mut d = tuned_design();
        edit(&mut d);
        b.0.fill(0xa5);
        // SAFETY: `p` points to an owned, aligned buffer of `n` bytes; `d` is readable.
        unsafe {
            assert_eq!(sc_design_check(&d), *want, "case {i}");
            assert_eq!(sc_design_init(p, n, &d), *want, "case {i}");
        }
        assert!(b.0.iter().all(|&x| x == 0xa5), "case {i} wrote the state");
    }
    // SAFETY: null and short buffers are what is being tested; `d` is readable.
    unsafe {
        let d = tuned_design();
        assert_eq!(sc_design_check(core::ptr::null()), ScStatus::NullPointer);
        assert_eq!(
            sc_design_init(p, n, core::ptr::null()),
            ScStatus::NullPointer
        );
        assert_eq!(
            sc_design_init(core::ptr::null_mut(), n, &d),
            ScStatus::NullPointer
        );
        assert_eq!(sc_design_init(p, n - 1, &d), ScStatus::BufferTooSmall);
        assert_eq!(
            sc_design_init(p.wrapping_byte_add(4), n, &d),
            ScStatus::Misaligned
        );
    }
}

#[test]
fn a_state_whose_configuration_was_overwritten_is_refused() {
    let mut b = buf();
    let p = b.0.as_mut_ptr().cast::<c_void>();
    let n = SC_DESIGN_STATE_SIZE;
    let d = tuned_design();
    let q0 = q_at(reference(0.0).theta1_rad);
    // SAFETY: `p` points to an owned, aligned buffer of `n` bytes; `d` readable.
    assert_eq!(unsafe { sc_design_init(p, n, &d) }, ScStatus::Ok);
    // The recorded force limit and the configuration's must agree at reset.
    let slot = p.cast::<Slot<Loop<Designed>>>();
    // SAFETY: `init` wrote a valid controller there; this test owns the buffer.
    unsafe {
        let lim = core::ptr::addr_of_mut!((*slot).value)
            .cast::<u8>()
            .add(Loop::<Designed>::FIELD_OFFSETS.1);
        let h = &mut *lim.cast::<DesignCtrl>();
        let mut cfg = *h.config();
        cfg.smc.force_limit = ForceLimit::new(10.0).unwrap();
        *h = Hybrid::new(cfg).unwrap();
        let z = [0.0f32; 4];
        assert_eq!(
            sc_design_reset(p, n, q0.as_ptr(), z.as_ptr()),
            ScStatus::Corrupted
        );
        // A NaN gain written into the held configuration is refused by the constructors.
        cfg.smc.force_limit = ForceLimit::new(40.0).unwrap();
        *h = Hybrid::new(cfg).unwrap();
        assert_eq!(sc_design_reset(p, n, q0.as_ptr(), z.as_ptr()), ScStatus::Ok);
        let cfg_ptr = core::ptr::from_ref(h.config()).cast_mut();
        (*cfg_ptr).smc.lambda = f32::NAN;
        assert_eq!(
            sc_design_reset(p, n, q0.as_ptr(), z.as_ptr()),
            ScStatus::Corrupted
        );
    }
}
