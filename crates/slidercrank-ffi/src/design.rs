//! A designed controller from a configuration of plain numbers: [`ScDesign`] (what
//! `slidercrank design` writes into `design.h` as `SC_DESIGN`), `sc_design_check`,
//! `sc_design_init`, `sc_design_reset`, `sc_design_step`.
//!
//! The design is converted into the control crate's [`HybridConfig`] and [`ObserverConfig`]
//! ([`ScDesign::configs`]) and their constructors validate it: the codes and switches are
//! checked here (they become enums and bools), every number by the constructors, as for any
//! Rust caller. The state records the whole configuration, so `sc_design_reset` rebuilds the
//! controller from the validated configuration in the state.

use core::ffi::c_void;

use slidercrank_control::control::ForceLimit;
use slidercrank_control::hybrid::{Adaptation, Feature, Hybrid, HybridConfig, InputSpec};
use slidercrank_control::hybrid::{TUNED_NI, TUNED_NW};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::{
    Gate, ModelTerm, ObserverConfig, Switching, VelocityProjection,
};
use slidercrank_control::smc::{SlidingLaw, SmcConfig};
use slidercrank_control::srwnn::{GradientMode, PerGroup, SrwnnConfig, Weights};

use crate::{
    check_buffer, controller, hybrid_ok, init_with, reset, step, Header, Kind, Loop, ScOutput,
    ScReference, ScStatus, Slot,
};

/// Layout version of [`ScDesign`]: a design whose `version` differs is refused with
/// `SC_STATUS_DESIGN_UNSUPPORTED`.
pub const SC_DESIGN_VERSION: u32 = 1;
/// Network inputs of a design (the tuned hybrid's size, the one `slidercrank design` trains).
pub const SC_DESIGN_N_INPUTS: usize = 5;
/// Product nodes of a design's network.
pub const SC_DESIGN_N_WAVELONS: usize = 8;
/// Weights of a design's network: `NI + 3 NI NW + NW`.
pub const SC_DESIGN_N_WEIGHTS: usize = 133;
/// Bytes of state a designed controller needs (at least; the same on every target).
pub const SC_DESIGN_STATE_SIZE: usize = 8192;
/// Alignment, bytes, of a designed controller's state.
pub const SC_DESIGN_STATE_ALIGN: usize = 8;

const _: () = assert!(SC_DESIGN_N_INPUTS == TUNED_NI && SC_DESIGN_N_WAVELONS == TUNED_NW);
const _: () = assert!(SC_DESIGN_N_WEIGHTS == Weights::<f32, TUNED_NI, TUNED_NW>::LEN);

/// A designed observer + hybrid controller as plain numbers (`f32`, SI units; switches and
/// codes as bytes). `slidercrank design` writes one into `design.h` (`SC_DESIGN`). The fields
/// are those of the control crate's `HybridConfig` and `ObserverConfig`, named by their
/// schema names where they have one (`docs/design.md`); the same nominal mechanism serves the
/// controller and the observer.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScDesign {
    /// [`SC_DESIGN_VERSION`].
    pub version: u32,
    /// Network inputs: [`SC_DESIGN_N_INPUTS`] (other sizes: `SC_STATUS_DESIGN_UNSUPPORTED`).
    pub n_inputs: u32,
    /// Network product nodes: [`SC_DESIGN_N_WAVELONS`].
    pub n_wavelons: u32,
    /// Nominal mechanism: crank, rod, slider masses, kg.
    pub m1_kg: f32,
    /// See `m1_kg`.
    pub m2_kg: f32,
    /// See `m1_kg`.
    pub m3_kg: f32,
    /// Crank length, m.
    pub l1_m: f32,
    /// Rod length, m.
    pub l2_m: f32,
    /// Crank pivot to the crank's centre of mass, m.
    pub lc1_m: f32,
    /// Crank pin to the rod's centre of mass, m.
    pub lc2_m: f32,
    /// Moments of inertia about the centres of mass, kg m^2.
    pub izz1_kg_m2: f32,
    /// See `izz1_kg_m2`.
    pub izz2_kg_m2: f32,
    /// See `izz1_kg_m2`.
    pub izz3_kg_m2: f32,
    /// In-plane gravity along -y, m/s^2.
    pub gravity_m_s2: f32,
    /// Sliding surface slope `lambda`, 1/s; `> 0`.
    pub lambda_1_s: f32,
    /// Switching gain `ka`, N; `>= 0`.
    pub ka_n: f32,
    /// Linear gain `kb`, N s/m; `>= 0`.
    pub kb_n_s_m: f32,
    /// Boundary layer of the switching function, m/s (0: sign function).
    pub boundary_layer_m_s: f32,
    /// 1: the paper-literal sliding law (eq. 36 as printed), 0: the usual one.
    pub paper_literal: u8,
    /// Filter time constant on `ds4` (paper-literal law), s; `>= 0`.
    pub ds4_filter_s: f32,
    /// Actuator force limit, N; `> 0`, `INFINITY` for none.
    pub force_limit_n: f32,
    /// Offline network weights, flat `[a_k, m_jk, d_jk, theta_jk, w_j]`, j major (the weight
    /// blob's order).
    pub weights: [f32; SC_DESIGN_N_WEIGHTS],
    /// Dilation guard `d_min`; `> 0`.
    pub d_min: f32,
    /// Bound on the recurrent sensitivities; `> 0`.
    pub sensitivity_limit: f32,
    /// Feature code of each input (the blob's and Python's: 0 e4, 1 de4, 2 s4, 3 ref_pos,
    /// 4 ref_vel, 5 ref_acc, ... 13 slider_vel).
    pub input_features: [u8; SC_DESIGN_N_INPUTS],
    /// `x_i = (feature_i - offset_i) * scale_i`.
    pub input_offset: [f32; SC_DESIGN_N_INPUTS],
    /// See `input_offset`; finite, non-zero.
    pub input_scale: [f32; SC_DESIGN_N_INPUTS],
    /// Force per unit of network output, N.
    pub output_scale_n: f32,
    /// 1: online adaptation of the weights.
    pub adapt: u8,
    /// Adaptation rates of the groups a, m, d, theta, w; `>= 0`.
    pub rate_a: f32,
    /// See `rate_a`.
    pub rate_m: f32,
    /// See `rate_a`.
    pub rate_d: f32,
    /// See `rate_a`.
    pub rate_theta: f32,
    /// See `rate_a`.
    pub rate_w: f32,
    /// 1: exact (RTRL) gradient, 0: truncated.
    pub exact_gradient: u8,
    /// Leak towards the offline weights, 1/s; `>= 0`.
    pub sigma_1_s: f32,
    /// Projection radius around the offline weights; `> 0`, `INFINITY` for none.
    pub radius: f32,
    /// No adaptation while `|s4|` is at most this, m/s; `>= 0`.
    pub dead_zone_m_s: f32,
    /// The adaptation sees `s4` clipped to this, m/s; `> 0`, `INFINITY` for no clip.
    pub s4_limit_m_s: f32,
    /// 1: normalized-gradient steps.
    pub normalize: u8,
    /// 1: no adaptation while the force is clipped (after `freeze_delay_s`).
    pub freeze_when_saturated: u8,
    /// See `freeze_when_saturated`, s; `>= 0`.
    pub freeze_delay_s: f32,
    /// Low-pass time constant on the adaptation's `s4`, s; `>= 0`.
    pub s4_filter_s: f32,
    /// e-modification of the leak, 1/m; `>= 0`.
    pub e_modification_1_m: f32,
    /// 1: weight the adaptation by the control authority.
    pub authority_weighting: u8,
    /// Observer switching gains per coordinate; `>= 0`.
    pub observer_k0: [f32; 4],
    /// Observer velocity-equation gains per coordinate, 1/s^2; `>= 0`.
    pub observer_k1: [f32; 4],
    /// Observer position-equation gains per coordinate, 1/s; `>= 0`.
    pub observer_lp: [f32; 4],
    /// Observer integral gains per coordinate, 1/s^3; `>= 0`.
    pub observer_ki: [f32; 4],
    /// Observer boundary layer, rad or m (0: sign function).
    pub observer_boundary_layer: f32,
    /// Observer model term: 0 closed chain (constrained), 1 paper (unconstrained), 2 none.
    pub observer_model_term: u8,
    /// 1: project the velocity estimate onto the constraint tangent.
    pub observer_project: u8,
    /// 1: plausibility gates on each measurement.
    pub gate: u8,
    /// Gate: largest closure error, m.
    pub gate_closure_m: f32,
    /// Gate: largest crank-angle innovation, rad.
    pub gate_theta_rad: f32,
    /// Gate: largest slider innovation, m.
    pub gate_a_m: f32,
    /// Gate: re-acquisition after, s.
    pub gate_reacquire_s: f32,
    /// Gate: armed after a (re)start, s.
    pub gate_arm_s: f32,
}

/// The configuration pair of a design.
pub type DesignConfigs = (HybridConfig<f32, TUNED_NI, TUNED_NW>, ObserverConfig<f32>);

fn switch(b: u8) -> Result<bool, ScStatus> {
    match b {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(ScStatus::DesignInvalidCode),
    }
}

fn switching(layer: f32) -> Switching<f32> {
    // NaN and negative layers become a saturation the constructors refuse.
    if layer == 0.0 {
        Switching::Sign
    } else {
        Switching::Saturation {
            boundary_layer: layer,
        }
    }
}

impl ScDesign {
    /// The control crate's configurations of this design: `DesignUnsupported` for another
    /// version or network size, `DesignInvalidCode` for a code or switch out of range,
    /// `DesignInvalidValue` for a value the constructors refuse (not finite, out of range, a
    /// mechanism that does not assemble).
    pub fn configs(&self) -> Result<DesignConfigs, ScStatus> {
        if self.version != SC_DESIGN_VERSION
            || self.n_inputs as usize != SC_DESIGN_N_INPUTS
            || self.n_wavelons as usize != SC_DESIGN_N_WAVELONS
        {
            return Err(ScStatus::DesignUnsupported);
        }
        let mut features = [Feature::E4; SC_DESIGN_N_INPUTS];
        for (f, &code) in features.iter_mut().zip(&self.input_features) {
            *f = Feature::from_code(code).ok_or(ScStatus::DesignInvalidCode)?;
        }
        let law = if switch(self.paper_literal)? {
            SlidingLaw::PaperLiteral
        } else {
            SlidingLaw::Usual
        };
        let model_term = match self.observer_model_term {
            0 => ModelTerm::Constrained,
            1 => ModelTerm::Unconstrained,
            2 => ModelTerm::None,
            _ => return Err(ScStatus::DesignInvalidCode),
        };
        let projection = if switch(self.observer_project)? {
            VelocityProjection::Tangent
        } else {
            VelocityProjection::None
        };
        let gradient = if switch(self.exact_gradient)? {
            GradientMode::Exact
        } else {
            GradientMode::Truncated
        };
        let (adapt, normalize) = (switch(self.adapt)?, switch(self.normalize)?);
        let freeze = switch(self.freeze_when_saturated)?;
        let (authority, gate) = (switch(self.authority_weighting)?, switch(self.gate)?);
        let model = SliderCrank::new(Params {
            m1: self.m1_kg,
            m2: self.m2_kg,
            m3: self.m3_kg,
            l1: self.l1_m,
            l2: self.l2_m,
            lc1: self.lc1_m,
            lc2: self.lc2_m,
            izz1: self.izz1_kg_m2,
            izz2: self.izz2_kg_m2,
            izz3: self.izz3_kg_m2,
            gravity: self.gravity_m_s2,
        })
        .map_err(|_| ScStatus::DesignInvalidValue)?;
        let force_limit =
            crate::force_limit(self.force_limit_n).map_err(|_| ScStatus::DesignInvalidValue)?;
        let hybrid = HybridConfig {
            smc: SmcConfig {
                lambda: self.lambda_1_s,
                ka: self.ka_n,
                kb: self.kb_n_s_m,
                law,
                switching: switching(self.boundary_layer_m_s),
                ds4_filter: self.ds4_filter_s,
                force_limit,
                // No integral term in a design (the generator refuses `lambda_i != 0`).
                ..SmcConfig::paper()
            },
            model,
            weights: Weights::from_slice(&self.weights)
                .map_err(|_| ScStatus::DesignInvalidValue)?,
            net: SrwnnConfig {
                d_min: self.d_min,
                sensitivity_limit: self.sensitivity_limit,
            },
            inputs: InputSpec {
                features,
                offset: self.input_offset,
                scale: self.input_scale,
            },
            output_scale: self.output_scale_n,
            adaptation: Adaptation {
                enabled: adapt,
                rates: PerGroup {
                    a: self.rate_a,
                    m: self.rate_m,
                    d: self.rate_d,
                    theta: self.rate_theta,
                    w: self.rate_w,
                },
                gradient,
                sigma: self.sigma_1_s,
                radius: self.radius,
                s4_dead_zone: self.dead_zone_m_s,
                s4_limit: self.s4_limit_m_s,
                normalize,
                freeze_when_saturated: freeze,
                freeze_delay: self.freeze_delay_s,
                s4_filter: self.s4_filter_s,
                e_modification: self.e_modification_1_m,
                authority_weighting: authority,
            },
        };
        let observer = ObserverConfig {
            model,
            k0: self.observer_k0,
            k1: self.observer_k1,
            lp: self.observer_lp,
            switching: switching(self.observer_boundary_layer),
            model_term,
            projection,
            ki: self.observer_ki,
            gate: Gate {
                enabled: gate,
                closure: self.gate_closure_m,
                innovation_theta: self.gate_theta_rad,
                innovation_a: self.gate_a_m,
                reacquire_after: self.gate_reacquire_s,
                arm_after: self.gate_arm_s,
            },
        };
        Ok((hybrid, observer))
    }
}

/// Builds the observed controller of a configuration pair (the constructors validate it).
fn observed(
    (hybrid, observer): DesignConfigs,
) -> Result<ObservedController<f32, DesignCtrl>, ScStatus> {
    let h = Hybrid::new(hybrid).map_err(|_| ScStatus::DesignInvalidValue)?;
    ObservedController::new(observer, h).map_err(|_| ScStatus::DesignInvalidValue)
}

type DesignCtrl = Hybrid<f32, TUNED_NI, TUNED_NW>;

pub(crate) struct Designed;

impl Kind for Designed {
    type Ctrl = DesignCtrl;
    const FAMILY: u32 = 0x5343_4400; // "SCD"
    const SIZE: usize = SC_DESIGN_STATE_SIZE;
    const ALIGN: usize = SC_DESIGN_STATE_ALIGN;

    fn build(_: ForceLimit<f32>) -> Option<Loop<Self>> {
        // A design is built from its configuration (`sc_design_init`), not from a limit.
        None
    }

    unsafe fn rebuild(slot: *mut Slot<Loop<Self>>, h: &Header) -> Result<Loop<Self>, ScStatus> {
        // SAFETY: the caller's guarantees are those `controller` needs (the header passed).
        let old = unsafe { controller::<Self>(slot) }?;
        let cfgs = (*old.controller().config(), *old.observer().config());
        if cfgs.0.smc.force_limit.max().to_bits() != h.force_limit_bits {
            return Err(ScStatus::Corrupted);
        }
        observed(cfgs).map_err(|_| ScStatus::Corrupted)
    }

    unsafe fn controller_ok(c: *const Self::Ctrl) -> bool {
        // SAFETY: forwarded.
        unsafe { hybrid_ok(c) }
    }
}

const _: () = assert!(core::mem::size_of::<Slot<Loop<Designed>>>() <= SC_DESIGN_STATE_SIZE);
const _: () = assert!(core::mem::align_of::<Slot<Loop<Designed>>>() <= SC_DESIGN_STATE_ALIGN);

/// Reads a design.
///
/// # Safety
/// `design` is null or points to a readable `ScDesign`.
unsafe fn read(design: *const ScDesign) -> Result<ScDesign, ScStatus> {
    if design.is_null() {
        return Err(ScStatus::NullPointer);
    }
    // SAFETY: non-null; the caller guarantees a readable ScDesign (any alignment); every bit
    // pattern of its integer and float fields is valid.
    Ok(unsafe { design.read_unaligned() })
}

/// Checks a design without building it: `SC_STATUS_OK` if `sc_design_init` would accept it,
/// else the status it would return (`SC_STATUS_NULL_POINTER`, `SC_STATUS_DESIGN_UNSUPPORTED`,
/// `SC_STATUS_DESIGN_INVALID_CODE`, `SC_STATUS_DESIGN_INVALID_VALUE`).
///
/// # Safety
/// `design` null or a readable [`ScDesign`].
#[no_mangle]
pub unsafe extern "C" fn sc_design_check(design: *const ScDesign) -> ScStatus {
    // SAFETY: the caller's guarantee.
    let run = || observed(unsafe { read(design) }?.configs()?).map(|_| ());
    crate::status(run())
}

/// Builds the designed observer + hybrid controller (f32, 5 x 8 SRWNN) of `design` in `state`
/// (at least [`SC_DESIGN_STATE_SIZE`] bytes aligned to [`SC_DESIGN_STATE_ALIGN`]); the
/// design's own `force_limit_n` applies. The state keeps the configuration: `design` may be
/// discarded after the call. Call [`sc_design_reset`] before the first step. Besides the
/// buffer statuses, a bad design returns the status [`sc_design_check`] gives, and nothing
/// is written.
///
/// # Safety
/// `state` as for `sc_hybrid_init`; `design` null or a readable [`ScDesign`].
#[no_mangle]
pub unsafe extern "C" fn sc_design_init(
    state: *mut c_void,
    state_size: usize,
    design: *const ScDesign,
) -> ScStatus {
    let run = || {
        check_buffer::<Designed>(state, state_size)?;
        // SAFETY: the caller's guarantee.
        let d = unsafe { read(design) }?;
        let ctrl = observed(d.configs()?)?;
        // The header records the limit as the configuration holds it (`rebuild` compares).
        let limit = ctrl.controller().config().smc.force_limit.max();
        init_with::<Designed>(state, state_size, ctrl, limit)
    };
    crate::status(run())
}

/// Restarts the designed controller in `state` from the configuration it holds (as
/// `sc_hybrid_reset`).
///
/// # Safety
/// As `sc_hybrid_reset`, for a state built by [`sc_design_init`].
#[no_mangle]
pub unsafe extern "C" fn sc_design_reset(
    state: *mut c_void,
    state_size: usize,
    q0: *const f32,
    qd0: *const f32,
) -> ScStatus {
    // SAFETY: the caller's guarantees are those `reset` needs.
    unsafe { reset::<Designed>(state, state_size, q0, qd0) }
}

/// One sample of the designed controller (as `sc_hybrid_step`).
///
/// # Safety
/// As `sc_hybrid_step`, for a state built by [`sc_design_init`].
#[no_mangle]
pub unsafe extern "C" fn sc_design_step(
    state: *mut c_void,
    state_size: usize,
    q: *const f32,
    reference: *const ScReference,
    dt_s: f32,
    out: *mut ScOutput,
) -> ScStatus {
    // SAFETY: the caller's guarantees are those `step` needs.
    unsafe { step::<Designed>(state, state_size, q, reference, dt_s, out) }
}

#[cfg(test)]
mod tests;
