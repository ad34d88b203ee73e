//! Controller kinds and presets: which controller, with which gains, on which nominal model,
//! and scenario batches run in parallel.
//!
//! A [`ControllerSpec`] names a kind ([`ControllerKind`]), a preset ([`Preset`]) and optional
//! overrides (`name = value` pairs applied on top of the preset's configuration, so Python and
//! the command line can pass any configuration without a binding per field). The configs
//! themselves belong to the controllers of `slidercrank-control`; this layer only picks the
//! preset constructor, sets the nominal model and the force limit, and applies the overrides.
//! The project's tuned values are documented in `docs/tuning.md`.

use rayon::prelude::*;
use slidercrank_control::computed_torque::{
    FullComputedTorque, FullComputedTorqueConfig, SlaveRowComputedTorque,
    SlaveRowComputedTorqueConfig,
};
use slidercrank_control::control::{ConfigError, Controller, ForceLimit};
use slidercrank_control::hybrid::{Hybrid, HybridConfig};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observer::{
    ModelTerm, Observer as SmObserver, ObserverConfig, Switching, VelocityProjection,
};
use slidercrank_control::pid::{Pid, PidConfig};
use slidercrank_control::smc::{SlidingLaw, Smc, SmcConfig};
use slidercrank_control::srwnn::{SrwnnConfig, Weights};
use slidercrank_control::wnn::{WaiWnn, WaiWnnConfig};

use super::network::{check_hybrid_network, SrwnnWeights};
use super::{run_closed_loop, schema, ClosedLoopConfig, ClosedLoopError, ClosedLoopRun, Observer};
use nalgebra::Vector4;

pub use slidercrank_control::hybrid::{
    TUNED_FORCE_LIMIT, TUNED_NI, TUNED_NW, TUNED_OUTPUT_SCALE, TUNED_WEIGHTS,
};
/// Number of product nodes of the WNN baseline.
pub const WNN_NW: usize = 5;

/// The controllers the runner knows by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// The paper's hybrid SRWNN + sliding-mode controller (eq. 35).
    Hybrid,
    /// The sliding-mode part alone (eq. 36).
    Smc,
    /// Computed torque in the paper's form (slider row of the model only).
    ComputedTorque,
    /// Full model-based computed torque on the closed-chain model (the ideal reference).
    ComputedTorqueFull,
    /// Wai's (2003) wavelet-neural-network controller.
    Wnn,
    /// PID with anti-windup.
    Pid,
}

impl ControllerKind {
    /// All kinds, in a fixed order.
    pub const ALL: [ControllerKind; 6] = [
        ControllerKind::Hybrid,
        ControllerKind::Smc,
        ControllerKind::ComputedTorque,
        ControllerKind::ComputedTorqueFull,
        ControllerKind::Wnn,
        ControllerKind::Pid,
    ];

    /// The name used by Python and the command line.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Hybrid => "hybrid",
            ControllerKind::Smc => "smc",
            ControllerKind::ComputedTorque => "computed_torque",
            ControllerKind::ComputedTorqueFull => "computed_torque_full",
            ControllerKind::Wnn => "wnn",
            ControllerKind::Pid => "pid",
        }
    }

    /// The kind of a name (see [`ControllerKind::name`]).
    pub fn parse(name: &str) -> Result<Self, ClosedLoopError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or(ClosedLoopError::Unsupported("controller"))
    }
}

/// Which gains and weights a controller gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// Exactly the paper's gains and weights (eqs. 56–58) where the paper gives them.
    Paper,
    /// The project's own tuning (`docs/tuning.md`).
    Tuned,
}

impl Preset {
    /// The name used by Python and the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Tuned => "tuned",
        }
    }

    /// The preset of a name.
    pub fn parse(name: &str) -> Result<Self, ClosedLoopError> {
        match name {
            "paper" => Ok(Preset::Paper),
            "tuned" => Ok(Preset::Tuned),
            _ => Err(ClosedLoopError::Unsupported("preset")),
        }
    }
}

/// A controller by kind, preset and overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// Which controller.
    pub kind: ControllerKind,
    /// Which preset of its configuration.
    pub preset: Preset,
    /// `name = value` pairs applied on top of the preset (names per kind: see
    /// [`override_names`]). Booleans and switches are `0.0`/`1.0`.
    pub overrides: Vec<(String, f64)>,
    /// The hybrid's network: its weights replace the preset's offline weights (they are the
    /// initial weights and the centre of the leak and the projection of the adaptation), its
    /// configuration the preset's network configuration. Its number of inputs must be the
    /// preset's input spec's and its number of nodes one of
    /// [`HYBRID_NODES`](super::network::HYBRID_NODES)
    /// ([`check_hybrid_network`]). `None`: the preset's network. Only the hybrid has one
    /// (another kind with a network is an error).
    pub network: Option<SrwnnWeights>,
}

impl ControllerSpec {
    /// A controller with its preset configuration.
    pub fn new(kind: ControllerKind, preset: Preset) -> Self {
        ControllerSpec {
            kind,
            preset,
            overrides: Vec::new(),
            network: None,
        }
    }
}

/// A controller as a scenario runs it: the [`Controller`] interface, and its SRWNN for the
/// record of the run.
pub trait ScenarioController: Controller<f64> + Send {
    /// The controller's SRWNN now (weights and configuration), if it has one. The WNN
    /// baseline's network is not an SRWNN (no self-recurrent weights, no linear part) and
    /// gives `None`, like the controllers without a network.
    fn network(&self) -> Option<SrwnnWeights> {
        None
    }
}

impl ScenarioController for Smc<f64> {}
impl ScenarioController for SlaveRowComputedTorque<f64> {}
impl ScenarioController for FullComputedTorque<f64> {}
impl ScenarioController for WaiWnn<f64, WNN_NW> {}
impl ScenarioController for Pid<f64> {}
impl<const NI: usize, const NW: usize> ScenarioController for Hybrid<f64, NI, NW> {
    fn network(&self) -> Option<SrwnnWeights> {
        Some(SrwnnWeights::of(Hybrid::network(self)))
    }
}

/// A controller that can be sent to a worker thread.
pub type BoxedController = Box<dyn ScenarioController>;

/// The names [`ControllerSpec::overrides`] accepts for a kind (observer names are separate:
/// [`observer_override_names`]), from the one table of [`super::schema`].
pub fn override_names(kind: ControllerKind) -> Vec<&'static str> {
    schema::settings(kind).iter().map(|s| s.name).collect()
}

/// Observer overrides (prefix `observer.` in a [`ControllerSpec`]'s overrides), from
/// [`schema::OBSERVER_SETTINGS`]: `wn` and `zeta` set `k1 = wn^2`, `lp = 2 zeta wn` on every
/// coordinate, `model_term` is the index of its choice ([`MODEL_TERM_CODES`]).
pub fn observer_override_names() -> Vec<&'static str> {
    schema::OBSERVER_SETTINGS.iter().map(|s| s.name).collect()
}

/// The codes of the `observer.model_term` override, in order: 0 the closed-chain (KKT) model
/// term, 1 the paper-literal `D^-1 (tau - C qd - g)` of eq. (5), 2 no model term.
pub const MODEL_TERM_CODES: [ModelTerm; 3] = [
    ModelTerm::Constrained,
    ModelTerm::Unconstrained,
    ModelTerm::None,
];

fn cfg_err(name: &'static str) -> impl Fn(ConfigError) -> ClosedLoopError {
    move |e| ClosedLoopError::Config(name, e)
}

fn limit_of(force_limit: Option<f64>) -> Result<ForceLimit<f64>, ClosedLoopError> {
    match force_limit {
        None => Ok(ForceLimit::none()),
        Some(l) => ForceLimit::new(l).ok_or(ClosedLoopError::OutOfRange("force_limit")),
    }
}

/// Finds the static name of an override (so errors can name it) and checks its value against
/// the schema's range, naming the setting as the user spelled it.
fn known(kind: ControllerKind, key: &str, v: f64) -> Result<&'static str, ClosedLoopError> {
    let s = schema::find(kind, key).ok_or(ClosedLoopError::Unsupported("override"))?;
    s.check(v)
        .map_err(|why| ClosedLoopError::Setting(s.name, why))?;
    Ok(s.name)
}

fn switching_of(v: f64) -> Switching<f64> {
    if v > 0.0 {
        Switching::Saturation { boundary_layer: v }
    } else {
        Switching::Sign
    }
}

/// The SMC configuration of a preset (also the SMC part of the hybrid controller).
pub fn smc_config(preset: Preset) -> SmcConfig<f64> {
    match preset {
        Preset::Paper => SmcConfig::paper(),
        Preset::Tuned => SmcConfig::tuned(),
    }
}

fn apply_smc(cfg: &mut SmcConfig<f64>, key: &'static str, v: f64) {
    match key {
        "lambda" => cfg.lambda = v,
        "ka" => cfg.ka = v,
        "kb" => cfg.kb = v,
        "boundary_layer" => cfg.switching = switching_of(v),
        "paper_literal" => {
            cfg.law = if v != 0.0 {
                SlidingLaw::PaperLiteral
            } else {
                SlidingLaw::Usual
            }
        }
        "ds4_filter" => cfg.ds4_filter = v,
        _ => {}
    }
}

/// Builds the controller of `spec` on the nominal model `nominal`, with the actuator limit
/// `force_limit` (`None`: the preset's own limit: [`TUNED_FORCE_LIMIT`] for every tuned
/// controller, none for the paper's; `+inf`: no limit).
pub fn build_controller(
    spec: &ControllerSpec,
    nominal: &Params<f64>,
    force_limit: Option<f64>,
) -> Result<BoxedController, ClosedLoopError> {
    let model =
        SliderCrank::new(*nominal).map_err(|e| ClosedLoopError::Config("nominal", e.into()))?;
    // Every tuned controller carries the same actuator limit, so that the comparison is fair
    // (an explicit limit, including +inf for none, replaces it).
    let force_limit = match (force_limit, spec.preset) {
        (Some(l), _) => Some(l),
        (None, Preset::Tuned) => Some(TUNED_FORCE_LIMIT),
        (None, Preset::Paper) => None,
    };
    if spec.network.is_some() && spec.kind != ControllerKind::Hybrid {
        return Err(ClosedLoopError::Setting(
            "network",
            "is a setting of the hybrid controller only",
        ));
    }
    let mut ctrl_overrides: Vec<(&'static str, f64)> = Vec::new();
    for (k, v) in &spec.overrides {
        if k.starts_with("observer.") {
            continue;
        }
        let name = known(spec.kind, k, *v)?;
        ctrl_overrides.push((name, *v));
    }
    match spec.kind {
        ControllerKind::Smc => {
            let mut cfg = smc_config(spec.preset);
            if let Some(l) = force_limit {
                cfg.force_limit = limit_of(Some(l))?;
            }
            for (k, v) in ctrl_overrides {
                apply_smc(&mut cfg, k, v);
            }
            Ok(Box::new(Smc::new(cfg).map_err(cfg_err("smc"))?))
        }
        ControllerKind::ComputedTorque => {
            let mut cfg = match spec.preset {
                Preset::Paper => SlaveRowComputedTorqueConfig::paper(),
                Preset::Tuned => SlaveRowComputedTorqueConfig::tuned(),
            };
            cfg.model = model;
            if let Some(l) = force_limit {
                cfg.force_limit = limit_of(Some(l))?;
            }
            for (k, v) in ctrl_overrides {
                match k {
                    "kp" => cfg.kp = v,
                    "kv" => cfg.kv = v,
                    _ => {}
                }
            }
            Ok(Box::new(
                SlaveRowComputedTorque::new(cfg).map_err(cfg_err("computed_torque"))?,
            ))
        }
        ControllerKind::ComputedTorqueFull => {
            let mut cfg = match spec.preset {
                Preset::Paper => FullComputedTorqueConfig::paper(),
                Preset::Tuned => FullComputedTorqueConfig::tuned(),
            };
            cfg.model = model;
            if let Some(l) = force_limit {
                cfg.force_limit = limit_of(Some(l))?;
            }
            for (k, v) in ctrl_overrides {
                match k {
                    "kp" => cfg.kp = v,
                    "kv" => cfg.kv = v,
                    "kp_crank" => cfg.kp_crank = v,
                    "kv_crank" => cfg.kv_crank = v,
                    "blend_lo" => cfg.blend_lo = v,
                    "blend_hi" => cfg.blend_hi = v,
                    "delta" => cfg.delta = v,
                    _ => {}
                }
            }
            Ok(Box::new(
                FullComputedTorque::new(cfg).map_err(cfg_err("computed_torque_full"))?,
            ))
        }
        ControllerKind::Hybrid => {
            let h = HybridBuild {
                model,
                force_limit,
                overrides: &ctrl_overrides,
            };
            match (spec.preset, &spec.network) {
                (Preset::Paper, None) => h.build(HybridConfig::<f64, 2, 2>::paper()),
                (Preset::Tuned, None) => {
                    h.build(HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned_project())
                }
                (p, Some(net)) => {
                    check_hybrid_network(p, net)?;
                    match p {
                        Preset::Paper => h.with_network(HybridConfig::<f64, 2, 2>::paper(), net),
                        Preset::Tuned => h.with_network(
                            HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned_project(),
                            net,
                        ),
                    }
                }
            }
        }
        ControllerKind::Wnn => {
            let mut cfg: WaiWnnConfig<f64, WNN_NW> = match spec.preset {
                Preset::Paper => WaiWnnConfig::paper(),
                Preset::Tuned => WaiWnnConfig::tuned(),
            };
            if let Some(l) = force_limit {
                cfg.force_limit = limit_of(Some(l))?;
            }
            for (k, v) in ctrl_overrides {
                match k {
                    "lambda" => cfg.lambda = v,
                    "eta_w" => cfg.eta_w = v,
                    "eta_m" => cfg.eta_m = v,
                    "eta_d" => cfg.eta_d = v,
                    "k_rb" => cfg.k_rb = v,
                    "eta_rb" => cfg.eta_rb = v,
                    "k_rb_max" => cfg.k_rb_max = v,
                    "boundary_layer" => cfg.boundary_layer = v,
                    "kp" => cfg.kp = v,
                    "kd" => cfg.kd = v,
                    "adapt" => cfg.adapt = v != 0.0,
                    _ => {}
                }
            }
            Ok(Box::new(
                WaiWnn::<f64, WNN_NW>::new(cfg).map_err(cfg_err("wnn"))?,
            ))
        }
        ControllerKind::Pid => {
            let mut cfg = match spec.preset {
                Preset::Paper => PidConfig::paper(),
                Preset::Tuned => PidConfig::tuned(),
            };
            if let Some(l) = force_limit {
                cfg.force_limit = limit_of(Some(l))?;
            }
            for (k, v) in ctrl_overrides {
                match k {
                    "kp" => cfg.kp = v,
                    "ki" => cfg.ki = v,
                    "kd" => cfg.kd = v,
                    _ => {}
                }
            }
            Ok(Box::new(Pid::new(cfg).map_err(cfg_err("pid"))?))
        }
    }
}

/// What the hybrid is built with besides its preset configuration.
struct HybridBuild<'a> {
    model: SliderCrank<f64>,
    force_limit: Option<f64>,
    overrides: &'a [(&'static str, f64)],
}

impl HybridBuild<'_> {
    /// The controller of a preset configuration, on the nominal model, with the limit and
    /// the overrides.
    fn build<const NI: usize, const NW: usize>(
        &self,
        mut cfg: HybridConfig<f64, NI, NW>,
    ) -> Result<BoxedController, ClosedLoopError> {
        cfg.observer = cfg.observer.with_model(self.model);
        hybrid_common(&mut cfg, self.force_limit, self.overrides)?;
        Ok(Box::new(Hybrid::new(cfg).map_err(cfg_err("hybrid"))?))
    }

    /// The controller of a preset configuration with its network replaced by `net` (of the
    /// preset's input count `NI`, checked by [`check_hybrid_network`]).
    fn with_network<const NI: usize, const NW0: usize>(
        &self,
        base: HybridConfig<f64, NI, NW0>,
        net: &SrwnnWeights,
    ) -> Result<BoxedController, ClosedLoopError> {
        macro_rules! arm {
            ($($n:literal),*) => {
                match net.n_wavelons {
                    $( $n => self.build(resized(&normalized(base, net), net.to_weights::<NI, $n>()?, net.config)), )*
                    _ => Err(ClosedLoopError::NetworkNodes {
                        n_inputs: net.n_inputs,
                        n_wavelons: net.n_wavelons,
                    }),
                }
            };
        }
        // The list is HYBRID_NODES (a test checks that both agree).
        arm!(1, 2, 3, 4, 5, 6, 8, 10, 12, 16)
    }
}

/// `base` with the input spec and output scale of `net`'s own normalization, if it has one
/// (checked by [`check_hybrid_network`]; an invalid one leaves `base` as it is).
fn normalized<const NI: usize, const NW0: usize>(
    mut base: HybridConfig<f64, NI, NW0>,
    net: &SrwnnWeights,
) -> HybridConfig<f64, NI, NW0> {
    if let Some(n) = net
        .normalization
        .as_ref()
        .and_then(|n| n.to_normalization::<NI>())
    {
        base.inputs = n.inputs;
        base.output_scale = n.output_scale;
    }
    base
}

/// A hybrid configuration with everything of `base` but the network: `weights` (of any node
/// count) and the network configuration `net`.
fn resized<const NI: usize, const NW0: usize, const NW: usize>(
    base: &HybridConfig<f64, NI, NW0>,
    weights: Weights<f64, NI, NW>,
    net: SrwnnConfig<f64>,
) -> HybridConfig<f64, NI, NW> {
    HybridConfig {
        smc: base.smc,
        observer: base.observer,
        weights,
        net,
        inputs: base.inputs,
        output_scale: base.output_scale,
        adaptation: base.adaptation,
    }
}

/// The force limit and the overrides shared by both hybrid presets.
fn hybrid_common<const NI: usize, const NW: usize>(
    cfg: &mut HybridConfig<f64, NI, NW>,
    force_limit: Option<f64>,
    overrides: &[(&'static str, f64)],
) -> Result<(), ClosedLoopError> {
    if let Some(l) = force_limit {
        cfg.smc.force_limit = limit_of(Some(l))?;
    }
    for &(k, v) in overrides {
        let ad = &mut cfg.adaptation;
        match k {
            "adapt" => ad.enabled = v != 0.0,
            "rate_a" => ad.rates.a = v,
            "rate_m" => ad.rates.m = v,
            "rate_d" => ad.rates.d = v,
            "rate_theta" => ad.rates.theta = v,
            "rate_w" => ad.rates.w = v,
            "sigma" => ad.sigma = v,
            "radius" => ad.radius = if v > 0.0 { v } else { f64::INFINITY },
            "dead_zone" => ad.s4_dead_zone = v,
            "s4_limit" => ad.s4_limit = if v > 0.0 { v } else { f64::INFINITY },
            "normalize" => ad.normalize = v != 0.0,
            "authority_weighting" => ad.authority_weighting = v != 0.0,
            "freeze_when_saturated" => ad.freeze_when_saturated = v != 0.0,
            "freeze_delay" => ad.freeze_delay = v,
            "s4_filter" => ad.s4_filter = v,
            "e_modification" => ad.e_modification = v,
            "exact_gradient" => {
                ad.gradient = if v != 0.0 {
                    slidercrank_control::srwnn::GradientMode::Exact
                } else {
                    slidercrank_control::srwnn::GradientMode::Truncated
                }
            }
            "output_scale" => cfg.output_scale = v,
            "smc_force_limit" => {
                cfg.smc.force_limit = if v > 0.0 && v.is_finite() {
                    limit_of(Some(v))?
                } else {
                    ForceLimit::none()
                }
            }
            other => apply_smc(&mut cfg.smc, other, v),
        }
    }
    Ok(())
}

/// The runner's view of the sliding-mode observer of `slidercrank-control`.
#[derive(Clone, Debug)]
pub struct ObserverAdapter(pub SmObserver<f64>);

impl Observer for ObserverAdapter {
    fn reset_to(&mut self, q_hat: &Vector4<f64>, qd_hat: &Vector4<f64>) {
        // The runner checked the values; a non-finite measurement leaves the old state.
        if self.0.reset(q_hat, qd_hat).is_ok() {
            // The first update after a reset takes the reset state as the estimate now.
            let _ = self.0.update(q_hat, 0.0, 1.0);
        }
    }

    fn observe(
        &mut self,
        q_meas: &Vector4<f64>,
        force: f64,
        dt: f64,
    ) -> (Vector4<f64>, Vector4<f64>) {
        let out = self.0.update(q_meas, force, dt);
        (out.q_hat, out.qd_hat)
    }
}

/// The observer configuration of a preset on the nominal model, with `observer.*` overrides.
pub fn observer_config(
    preset: Preset,
    nominal: &Params<f64>,
    overrides: &[(String, f64)],
) -> Result<ObserverConfig<f64>, ClosedLoopError> {
    let model =
        SliderCrank::new(*nominal).map_err(|e| ClosedLoopError::Config("nominal", e.into()))?;
    let mut cfg = match preset {
        Preset::Paper => ObserverConfig::paper(),
        Preset::Tuned => ObserverConfig::tuned(),
    }
    .with_model(model);
    let (mut wn, mut zeta) = (None, None);
    for (k, v) in overrides {
        let v = *v;
        let Some(key) = k.strip_prefix("observer.") else {
            continue;
        };
        let setting = schema::OBSERVER_SETTINGS
            .iter()
            .find(|s| s.name == key)
            .ok_or(ClosedLoopError::Unsupported("override"))?;
        setting
            .check(v)
            .map_err(|why| ClosedLoopError::Setting(setting.name, why))?;
        let name = setting.name;
        match name {
            "wn" => wn = Some(v),
            "zeta" => zeta = Some(v),
            "k0" => cfg.k0 = [v; 4],
            "boundary_layer" => cfg.switching = switching_of(v),
            "project" => {
                cfg.projection = if v != 0.0 {
                    VelocityProjection::Tangent
                } else {
                    VelocityProjection::None
                }
            }
            "ki" => cfg.ki = [v; 4],
            "model_term" => {
                cfg.model_term = *MODEL_TERM_CODES
                    .get(v as usize)
                    .filter(|_| v >= 0.0 && v.fract() == 0.0)
                    .ok_or(ClosedLoopError::OutOfRange("observer.model_term"))?;
            }
            _ => {}
        }
    }
    if wn.is_some() || zeta.is_some() {
        let wn = wn.unwrap_or_else(|| cfg.k1[0].sqrt());
        let zeta = zeta.unwrap_or(if wn > 0.0 {
            cfg.lp[0] / (2.0 * wn)
        } else {
            1.0
        });
        cfg.k1 = [wn * wn; 4];
        cfg.lp = [2.0 * zeta * wn; 4];
    }
    cfg.validate().map_err(cfg_err("observer"))?;
    Ok(cfg)
}

/// Builds the observer of a preset.
pub fn build_observer(
    preset: Preset,
    nominal: &Params<f64>,
    overrides: &[(String, f64)],
) -> Result<ObserverAdapter, ClosedLoopError> {
    let cfg = observer_config(preset, nominal, overrides)?;
    Ok(ObserverAdapter(
        SmObserver::new(cfg).map_err(cfg_err("observer"))?,
    ))
}

/// One closed-loop scenario: a controller (and the observer of its preset) on a nominal model,
/// and the run's settings (true plant, noise, limit, ...).
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// A label (for tables).
    pub label: String,
    /// The controller.
    pub controller: ControllerSpec,
    /// The nominal model of the controller and the observer.
    pub nominal: Params<f64>,
    /// The run's settings, including the true plant parameters.
    pub run: ClosedLoopConfig,
}

/// Runs one scenario: builds the controller and the observer, then [`run_closed_loop`], with
/// the crank reference taken from the nominal model (`run.reference_params` is set to
/// `nominal`). The record's [`ClosedLoopRun::final_network`] is the controller's SRWNN at
/// the end of the run (the hybrid's adapted weights; `None` for the other kinds).
pub fn run_scenario(s: &Scenario) -> Result<ClosedLoopRun, ClosedLoopError> {
    let mut run = s.run.clone();
    run.reference_params = Some(s.nominal);
    run.validate()?;
    let mut ctrl = build_controller(&s.controller, &s.nominal, run.force_limit)?;
    let mut obs = build_observer(s.controller.preset, &s.nominal, &s.controller.overrides)?;
    let mut record = run_closed_loop(ctrl.as_mut(), Some(&mut obs), &run)?;
    record.final_network = ctrl.network();
    Ok(record)
}

/// Runs scenarios in parallel (rayon), results in the order of `scenarios`.
pub fn run_batch(scenarios: &[Scenario]) -> Vec<Result<ClosedLoopRun, ClosedLoopError>> {
    scenarios.par_iter().map(run_scenario).collect()
}
