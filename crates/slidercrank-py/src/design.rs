//! The complete configuration of a tuned hybrid, resolved as a run builds it: what
//! `slidercrank design` writes into `design.rs` and `design.h` (the schema's semantics, such
//! as `boundary_layer = 0` for the sign function or `wn`, `zeta` for the observer's gains,
//! stay in the schema: this reads the built configurations' fields).

use pyo3::prelude::*;
use pyo3::types::PyDict;
use slidercrank_control::observer::{ModelTerm, Switching, VelocityProjection};
use slidercrank_control::smc::SlidingLaw;
use slidercrank_control::srwnn::GradientMode;
use slidercrank_sim::closed_loop::presets::{
    configure, ControllerKind, ControllerSpec, HybridPreset, Preset,
};

use crate::closed_loop::{parse_network, parse_overrides};
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;

fn layer(s: &Switching<f64>) -> f64 {
    match *s {
        Switching::Sign => 0.0,
        Switching::Saturation { boundary_layer } => boundary_layer,
    }
}

/// `f64::MAX` (how an absent limit is stored) as infinity.
fn limit(v: f64) -> f64 {
    if v == f64::MAX {
        f64::INFINITY
    } else {
        v
    }
}

/// The tuned hybrid with `settings` (observer ones prefixed `observer.`) and the network
/// `network` (an f64 weight blob with its normalization) on the nominal mechanism `nominal`
/// with the limit `force_limit`, as a run configures it: a dict of the control crate's field
/// values (`HybridConfig` and `ObserverConfig`; switches and codes as ints, absent limits as
/// `inf`), with the network's flat weights, its configuration and its input spec.
#[pyfunction]
#[pyo3(signature = (settings, *, network, nominal, force_limit))]
fn design_config<'py>(
    py: Python<'py>,
    settings: &Bound<'py, PyAny>,
    network: &Bound<'py, PyAny>,
    nominal: PyRef<'py, PySliderCrank>,
    force_limit: f64,
) -> Result<Bound<'py, PyDict>> {
    let overrides = parse_overrides(ControllerKind::Hybrid, settings)?;
    let net = parse_network(ControllerKind::Hybrid, Preset::Tuned, network)?;
    let Some(norm) = net.normalization.clone() else {
        return Err(Error::value(
            "network",
            "must carry its input spec (a version-2 weight blob)",
        ));
    };
    let spec = ControllerSpec {
        kind: ControllerKind::Hybrid,
        preset: Preset::Tuned,
        overrides,
        network: Some(net.clone()),
    };
    let (h, o) = configure::<HybridPreset>(&spec, nominal.p(), Some(force_limit))?;
    let (s, a) = (&h.settings.smc, &h.settings.adaptation);
    // The C and firmware design (`ScDesign`) has no integral surface: refuse rather than drop it.
    if s.lambda_i != 0.0 {
        return Err(Error::value(
            "settings",
            "lambda_i must be 0 for a C or firmware design (ScDesign carries no integral \
             term of the sliding surface yet)",
        ));
    }
    let d = PyDict::new(py);
    let put = |k: &str, v: f64| d.set_item(k, v);
    put("lambda", s.lambda)?;
    put("ka", s.ka)?;
    put("kb", s.kb)?;
    put("boundary_layer", layer(&s.switching))?;
    put(
        "paper_literal",
        f64::from(u8::from(s.law == SlidingLaw::PaperLiteral)),
    )?;
    put("ds4_filter", s.ds4_filter)?;
    put("force_limit", limit(s.force_limit.max()))?;
    put("d_min", net.config.d_min)?;
    put("sensitivity_limit", net.config.sensitivity_limit)?;
    put("output_scale", h.settings.output_scale)?;
    put("adapt", f64::from(u8::from(a.enabled)))?;
    put("rate_a", a.rates.a)?;
    put("rate_m", a.rates.m)?;
    put("rate_d", a.rates.d)?;
    put("rate_theta", a.rates.theta)?;
    put("rate_w", a.rates.w)?;
    put(
        "exact_gradient",
        f64::from(u8::from(a.gradient == GradientMode::Exact)),
    )?;
    put("sigma", a.sigma)?;
    put("radius", limit(a.radius))?;
    put("dead_zone", a.s4_dead_zone)?;
    put("s4_limit", limit(a.s4_limit))?;
    put("normalize", f64::from(u8::from(a.normalize)))?;
    put(
        "freeze_when_saturated",
        f64::from(u8::from(a.freeze_when_saturated)),
    )?;
    put("freeze_delay", a.freeze_delay)?;
    put("s4_filter", a.s4_filter)?;
    put("e_modification", a.e_modification)?;
    put(
        "authority_weighting",
        f64::from(u8::from(a.authority_weighting)),
    )?;
    put("observer_boundary_layer", layer(&o.switching))?;
    let term = match o.model_term {
        ModelTerm::Constrained => 0.0,
        ModelTerm::Unconstrained => 1.0,
        ModelTerm::None => 2.0,
    };
    put("observer_model_term", term)?;
    put(
        "observer_project",
        f64::from(u8::from(o.projection == VelocityProjection::Tangent)),
    )?;
    put("gate", f64::from(u8::from(o.gate.enabled)))?;
    put("gate_closure", o.gate.closure)?;
    put("gate_theta", o.gate.innovation_theta)?;
    put("gate_a", o.gate.innovation_a)?;
    put("gate_reacquire", o.gate.reacquire_after)?;
    put("gate_arm", o.gate.arm_after)?;
    d.set_item("observer_k0", o.k0.to_vec())?;
    d.set_item("observer_k1", o.k1.to_vec())?;
    d.set_item("observer_lp", o.lp.to_vec())?;
    d.set_item("observer_ki", o.ki.to_vec())?;
    d.set_item("weights", net.weights.clone())?;
    let codes: Vec<u8> = norm.features.iter().map(|f| f.code()).collect();
    d.set_item("input_features", codes)?;
    d.set_item("input_offset", norm.offset.clone())?;
    d.set_item("input_scale", norm.scale.clone())?;
    let mech = PyDict::new(py);
    let p = h.model.params();
    for (k, v) in [
        ("m1", p.m1),
        ("m2", p.m2),
        ("m3", p.m3),
        ("l1", p.l1),
        ("l2", p.l2),
        ("lc1", p.lc1),
        ("lc2", p.lc2),
        ("izz1", p.izz1),
        ("izz2", p.izz2),
        ("izz3", p.izz3),
        ("gravity", p.gravity),
    ] {
        mech.set_item(k, v)?;
    }
    d.set_item("mechanism", mech)?;
    Ok(d)
}

/// Adds this part's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(design_config, m)?)?;
    Ok(())
}
