//! Controller kinds and presets: which controller, with which gains, on which nominal model,
//! and scenario batches run in parallel.
//!
//! A [`ControllerSpec`] names a kind ([`ControllerKind`]), a preset ([`Preset`]) and optional
//! overrides (`name = value` pairs applied on top of the preset's configuration by the
//! tables of [`super::schema`], so Python and the command line can pass any setting without
//! a binding per field). Each kind is one [`ControllerPreset`] implementation: its
//! configuration type, its table, its presets and how its composition is built. A preset is a
//! pair of configurations, the controller's and the observer's, both on the nominal model;
//! the composition is the control crate's [`ObservedController`], as in the firmware. The
//! project's tuned values are documented in `docs/tuning.md`.

use rayon::prelude::*;
use slidercrank_control::computed_torque::{
    FullComputedTorque, FullComputedTorqueConfig, SlaveRowComputedTorque,
    SlaveRowComputedTorqueConfig,
};
use slidercrank_control::control::{Controller, ForceLimit};
use slidercrank_control::hybrid::{Hybrid, HybridConfig};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::pid::{Pid, PidConfig};
use slidercrank_control::smc::{Smc, SmcConfig};
use slidercrank_control::srwnn::{SrwnnConfig, Weights};
use slidercrank_control::wnn::{WaiWnn, WaiWnnConfig};

use super::controller::{Copyable, LoopController, NetworkOf};
use super::network::{check_hybrid_network, SrwnnWeights};
use super::schema::{self, HybridSettings, Info, SettingError, Table, WNN_NW};
use super::{run_closed_loop_until, ClosedLoopConfig, ClosedLoopError, ClosedLoopRun};

use slidercrank_control::hybrid::{TUNED_NI, TUNED_NW};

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
    /// [`settings_of_kind`]; `observer.` prefix: [`schema::OBSERVER`]). Switches are
    /// `0.0`/`1.0`, choices their index.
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

/// The composition a scenario runs, ready to be sent to a worker thread.
pub type BoxedLoop = Box<dyn LoopController>;

/// One controller kind as the preset layer knows it: its configuration, its settings table,
/// its presets and how its composition with the observer is built. One implementation per
/// kind; [`build_controller`] only dispatches.
pub trait ControllerPreset {
    /// The configuration the settings act on.
    type Config: Clone + PartialEq + core::fmt::Debug;
    /// The kind.
    const KIND: ControllerKind;
    /// The settings (for the hybrid: its own; the SMC part's are [`schema::SMC`]).
    fn infos() -> Vec<&'static Info>;
    /// The preset's configuration on the nominal `model`.
    fn config(preset: Preset, model: SliderCrank<f64>) -> Self::Config;
    /// The actuator limit of the configuration.
    fn force_limit(cfg: &mut Self::Config) -> &mut ForceLimit<f64>;
    /// Applies one setting by name (checked against its table entry).
    fn apply(cfg: &mut Self::Config, name: &str, value: f64) -> Result<(), SettingError>;
    /// Reads one setting by name.
    fn get(cfg: &Self::Config, name: &str) -> Option<f64>;
    /// Replaces the preset's network (only the hybrid has one).
    fn set_network(_cfg: &mut Self::Config, _net: &SrwnnWeights) -> Result<(), ClosedLoopError> {
        Err(ClosedLoopError::Setting(
            "network",
            "is a setting of the hybrid controller only",
        ))
    }
    /// The composition of the configuration with the observer.
    fn build(
        cfg: Self::Config,
        observer: ObserverConfig<f64>,
    ) -> Result<BoxedLoop, ClosedLoopError>;
}

fn getter<C>(table: Table<C>, cfg: &C, name: &str) -> Option<f64> {
    schema::find(table, name).map(|s| (s.get)(cfg))
}

fn observed<C: Controller<f64> + NetworkOf + Send + Clone + 'static>(
    observer: ObserverConfig<f64>,
    ctrl: Result<C, slidercrank_control::control::ConfigError>,
    name: &'static str,
) -> Result<BoxedLoop, ClosedLoopError> {
    let ctrl = ctrl.map_err(|e| ClosedLoopError::Config(name, e))?;
    let oc = ObservedController::new(observer, ctrl)
        .map_err(|e| ClosedLoopError::Config("observer", e))?;
    Ok(Box::new(Copyable(oc)))
}

/// A preset of a config type with `paper()`/`tuned()` constructors and a single table.
macro_rules! simple_preset {
    ($ty:ident, $kind:ident, $cfg:ty, $ctrl:ty, $table:expr, $name:literal, model: $model:tt) => {
        #[doc = concat!("The `", $name, "` kind.")]
        pub struct $ty;
        impl ControllerPreset for $ty {
            type Config = $cfg;
            const KIND: ControllerKind = ControllerKind::$kind;
            fn infos() -> Vec<&'static Info> {
                schema::infos($table).collect()
            }
            fn config(preset: Preset, _model: SliderCrank<f64>) -> Self::Config {
                #[allow(unused_mut)]
                let mut cfg = match preset {
                    Preset::Paper => <$cfg>::paper(),
                    Preset::Tuned => <$cfg>::tuned(),
                };
                simple_preset!(@model $model, cfg, _model);
                cfg
            }
            fn force_limit(cfg: &mut Self::Config) -> &mut ForceLimit<f64> {
                &mut cfg.force_limit
            }
            fn apply(cfg: &mut Self::Config, name: &str, v: f64) -> Result<(), SettingError> {
                schema::apply($table, cfg, name, v)
            }
            fn get(cfg: &Self::Config, name: &str) -> Option<f64> {
                getter($table, cfg, name)
            }
            fn build(
                cfg: Self::Config,
                observer: ObserverConfig<f64>,
            ) -> Result<BoxedLoop, ClosedLoopError> {
                observed(observer, <$ctrl>::new(cfg), $name)
            }
        }
    };
    (@model yes, $cfg:ident, $m:ident) => {
        $cfg.model = $m;
    };
    (@model no, $cfg:ident, $m:ident) => {};
}

simple_preset!(SmcPreset, Smc, SmcConfig<f64>, Smc<f64>, schema::SMC, "smc", model: no);
simple_preset!(ComputedTorquePreset, ComputedTorque, SlaveRowComputedTorqueConfig<f64>,
    SlaveRowComputedTorque<f64>, schema::COMPUTED_TORQUE, "computed_torque", model: yes);
simple_preset!(ComputedTorqueFullPreset, ComputedTorqueFull, FullComputedTorqueConfig<f64>,
    FullComputedTorque<f64>, schema::COMPUTED_TORQUE_FULL, "computed_torque_full", model: yes);
simple_preset!(WnnPreset, Wnn, WaiWnnConfig<f64, WNN_NW>, WaiWnn<f64, WNN_NW>, schema::WNN,
    "wnn", model: no);
simple_preset!(PidPreset, Pid, PidConfig<f64>, Pid<f64>, schema::PID, "pid", model: no);

/// The hybrid's configuration before its sizes are known: its settings, the nominal model,
/// the preset (which fixes the input spec) and the network (`None`: the preset's).
#[derive(Clone, Debug, PartialEq)]
pub struct HybridChoice {
    /// The SMC part, the adaptation law and the output scale.
    pub settings: HybridSettings,
    /// The nominal model.
    pub model: SliderCrank<f64>,
    /// The preset (its input spec, and its network when `network` is `None`).
    pub preset: Preset,
    /// The network to start from.
    pub network: Option<SrwnnWeights>,
}

/// The hybrid.
pub struct HybridPreset;

fn settings_of<const NI: usize, const NW: usize>(c: &HybridConfig<f64, NI, NW>) -> HybridSettings {
    HybridSettings {
        smc: c.smc,
        adaptation: c.adaptation,
        output_scale: c.output_scale,
    }
}

/// The hybrid configuration of a preset's input spec `base`, with the settings, the model
/// and the network `net` (of any node count `NW`).
fn sized<const NI: usize, const NW0: usize, const NW: usize>(
    base: &HybridConfig<f64, NI, NW0>,
    choice: &HybridChoice,
    weights: Weights<f64, NI, NW>,
    net: SrwnnConfig<f64>,
) -> HybridConfig<f64, NI, NW> {
    HybridConfig {
        smc: choice.settings.smc,
        model: choice.model,
        weights,
        net,
        inputs: base.inputs,
        output_scale: choice.settings.output_scale,
        adaptation: choice.settings.adaptation,
    }
}

fn hybrid_loop<const NI: usize, const NW: usize>(
    cfg: HybridConfig<f64, NI, NW>,
    observer: ObserverConfig<f64>,
) -> Result<BoxedLoop, ClosedLoopError> {
    observed(observer, Hybrid::new(cfg), "hybrid")
}

/// The hybrid on `base`'s input spec with the network `net`, sized at run time.
fn hybrid_with_network<const NI: usize, const NW0: usize>(
    base: &HybridConfig<f64, NI, NW0>,
    choice: &HybridChoice,
    net: &SrwnnWeights,
    observer: ObserverConfig<f64>,
) -> Result<BoxedLoop, ClosedLoopError> {
    // A network that carries its own normalization brings its input spec (its output scale is
    // set with the network: `HybridPreset::set_network`).
    let mut base = *base;
    if let Some(n) = net
        .normalization
        .as_ref()
        .and_then(|n| n.to_normalization::<NI>())
    {
        base.inputs = n.inputs;
    }
    let base = &base;
    macro_rules! arm {
        ($($n:literal),*) => {
            match net.n_wavelons {
                $( $n => hybrid_loop(sized(base, choice, net.to_weights::<NI, $n>()?, net.config), observer), )*
                _ => Err(ClosedLoopError::NetworkNodes {
                    n_inputs: net.n_inputs,
                    n_wavelons: net.n_wavelons,
                }),
            }
        };
    }
    crate::for_hybrid_nodes!(arm)
}

impl ControllerPreset for HybridPreset {
    type Config = HybridChoice;
    const KIND: ControllerKind = ControllerKind::Hybrid;

    fn infos() -> Vec<&'static Info> {
        schema::hybrid_infos().collect()
    }

    fn config(preset: Preset, model: SliderCrank<f64>) -> Self::Config {
        let settings = match preset {
            Preset::Paper => settings_of(&HybridConfig::<f64, 2, 2>::paper()),
            Preset::Tuned => settings_of(&HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned()),
        };
        HybridChoice {
            settings,
            model,
            preset,
            network: None,
        }
    }

    fn force_limit(cfg: &mut Self::Config) -> &mut ForceLimit<f64> {
        &mut cfg.settings.smc.force_limit
    }

    fn apply(cfg: &mut Self::Config, name: &str, v: f64) -> Result<(), SettingError> {
        match schema::apply(schema::HYBRID, &mut cfg.settings, name, v) {
            Err(SettingError::Unknown) => {
                schema::apply(schema::SMC, &mut cfg.settings.smc, name, v)
            }
            other => other,
        }
    }

    fn get(cfg: &Self::Config, name: &str) -> Option<f64> {
        getter(schema::HYBRID, &cfg.settings, name)
            .or_else(|| getter(schema::SMC, &cfg.settings.smc, name))
    }

    fn set_network(cfg: &mut Self::Config, net: &SrwnnWeights) -> Result<(), ClosedLoopError> {
        check_hybrid_network(cfg.preset, net)?;
        if let Some(n) = &net.normalization {
            cfg.settings.output_scale = n.output_scale;
        }
        cfg.network = Some(net.clone());
        Ok(())
    }

    fn build(
        cfg: Self::Config,
        observer: ObserverConfig<f64>,
    ) -> Result<BoxedLoop, ClosedLoopError> {
        match (cfg.preset, &cfg.network) {
            (Preset::Paper, None) => {
                let base = HybridConfig::<f64, 2, 2>::paper();
                hybrid_loop(sized(&base, &cfg, base.weights, base.net), observer)
            }
            (Preset::Tuned, None) => {
                let base = HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned();
                hybrid_loop(sized(&base, &cfg, base.weights, base.net), observer)
            }
            (p, Some(net)) => {
                check_hybrid_network(p, net)?;
                match p {
                    Preset::Paper => hybrid_with_network(
                        &HybridConfig::<f64, 2, 2>::paper(),
                        &cfg,
                        net,
                        observer,
                    ),
                    Preset::Tuned => hybrid_with_network(
                        &HybridConfig::<f64, TUNED_NI, TUNED_NW>::tuned(),
                        &cfg,
                        net,
                        observer,
                    ),
                }
            }
        }
    }
}

/// The observer of a preset on the nominal model.
pub fn observer_preset(preset: Preset, model: SliderCrank<f64>) -> ObserverConfig<f64> {
    match preset {
        Preset::Paper => ObserverConfig::paper(),
        Preset::Tuned => ObserverConfig::tuned(),
    }
    .with_model(model)
}

/// The configuration pair of `spec` on the nominal model: the preset's controller and
/// observer configurations, the actuator limit `force_limit` (`None`: the preset's own,
/// [`TUNED_FORCE_LIMIT`](slidercrank_control::control::TUNED_FORCE_LIMIT) for every tuned
/// controller, none for the paper's; `+inf`: no limit), then the overrides (`observer.`
/// prefix: the observer's). An unknown name or a value out of range is an error.
pub fn configure<K: ControllerPreset>(
    spec: &ControllerSpec,
    nominal: &Params<f64>,
    force_limit: Option<f64>,
) -> Result<(K::Config, ObserverConfig<f64>), ClosedLoopError> {
    let model =
        SliderCrank::new(*nominal).map_err(|e| ClosedLoopError::Config("nominal", e.into()))?;
    let mut cfg = K::config(spec.preset, model);
    let mut obs = observer_preset(spec.preset, model);
    if let Some(l) = force_limit {
        *K::force_limit(&mut cfg) = if l == f64::INFINITY {
            ForceLimit::none()
        } else {
            ForceLimit::new(l).ok_or(ClosedLoopError::OutOfRange("force_limit"))?
        };
    }
    // The network first, so that an override (say of the output scale) applies on top of it.
    if let Some(net) = &spec.network {
        K::set_network(&mut cfg, net)?;
    }
    for (name, v) in &spec.overrides {
        let r = match name.strip_prefix("observer.") {
            Some(n) => schema::apply(schema::OBSERVER, &mut obs, n, *v),
            None => K::apply(&mut cfg, name, *v),
        };
        r.map_err(|e| match e {
            SettingError::Unknown => ClosedLoopError::Unsupported("setting"),
            SettingError::Invalid(n, why) => ClosedLoopError::Setting(n, why),
        })?;
    }
    Ok((cfg, obs))
}

fn build<K: ControllerPreset>(
    spec: &ControllerSpec,
    nominal: &Params<f64>,
    force_limit: Option<f64>,
) -> Result<BoxedLoop, ClosedLoopError> {
    let (cfg, obs) = configure::<K>(spec, nominal, force_limit)?;
    K::build(cfg, obs)
}

/// Calls the generic function `$f::<K>($args)` with the [`ControllerPreset`] `K` of `$kind`:
/// the one place a kind is mapped to its implementation.
macro_rules! dispatch {
    ($kind:expr, $f:ident($($arg:expr),*)) => {
        match $kind {
            ControllerKind::Hybrid => $f::<HybridPreset>($($arg),*),
            ControllerKind::Smc => $f::<SmcPreset>($($arg),*),
            ControllerKind::ComputedTorque => $f::<ComputedTorquePreset>($($arg),*),
            ControllerKind::ComputedTorqueFull => $f::<ComputedTorqueFullPreset>($($arg),*),
            ControllerKind::Wnn => $f::<WnnPreset>($($arg),*),
            ControllerKind::Pid => $f::<PidPreset>($($arg),*),
        }
    };
}

/// Builds the composition (observer + controller) of `spec` on the nominal model `nominal`,
/// with the actuator limit `force_limit` (see [`configure`]).
pub fn build_controller(
    spec: &ControllerSpec,
    nominal: &Params<f64>,
    force_limit: Option<f64>,
) -> Result<BoxedLoop, ClosedLoopError> {
    dispatch!(spec.kind, build(spec, nominal, force_limit))
}

fn infos_of<K: ControllerPreset>() -> Vec<&'static Info> {
    K::infos()
}

/// The settings of a kind (its controller's; the observer's are [`schema::OBSERVER`]).
pub fn settings_of_kind(kind: ControllerKind) -> Vec<&'static Info> {
    dispatch!(kind, infos_of())
}

fn values_of<K: ControllerPreset>(preset: Preset) -> Vec<(&'static str, f64)> {
    let cfg = K::config(preset, SliderCrank::paper());
    K::infos()
        .into_iter()
        .filter_map(|i| K::get(&cfg, i.name).map(|v| (i.name, v)))
        .collect()
}

/// Each setting's value in a preset (on the paper's mechanism), in table order; the observer's
/// with the prefix `observer.`.
pub fn preset_values(kind: ControllerKind, preset: Preset) -> Vec<(String, f64)> {
    let own = dispatch!(kind, values_of(preset));
    let obs = observer_preset(preset, SliderCrank::paper());
    own.into_iter()
        .map(|(n, v)| (n.to_owned(), v))
        .chain(
            schema::OBSERVER
                .iter()
                .map(|s| (format!("observer.{}", s.info.name), (s.get)(&obs))),
        )
        .collect()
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

/// Runs one scenario: builds the controller and the observer, then
/// [`run_closed_loop`](super::run_closed_loop), with the crank reference taken from the nominal model (`run.reference_params` is set to
/// `nominal`). The record's [`ClosedLoopRun::final_network`] is the controller's SRWNN at
/// the end of the run (the hybrid's adapted weights; `None` for the other kinds).
pub fn run_scenario(s: &Scenario) -> Result<ClosedLoopRun, ClosedLoopError> {
    run_scenario_until(s, &|| false)
}

/// [`run_scenario`] that stops when `cancelled` says so (see
/// [`run_closed_loop_until`]).
pub fn run_scenario_until(
    s: &Scenario,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<ClosedLoopRun, ClosedLoopError> {
    let mut run = s.run.clone();
    run.reference_params = Some(s.nominal);
    run.validate()?;
    let mut ctl = build_controller(&s.controller, &s.nominal, run.force_limit)?;
    run_closed_loop_until(ctl.as_mut(), &run, cancelled)
}

/// Runs scenarios in parallel (rayon), results in the order of `scenarios`.
pub fn run_batch(scenarios: &[Scenario]) -> Vec<Result<ClosedLoopRun, ClosedLoopError>> {
    run_batch_until(scenarios, &|| false)
}

/// [`run_batch`] that stops every run when `cancelled` says so.
pub fn run_batch_until(
    scenarios: &[Scenario],
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Vec<Result<ClosedLoopRun, ClosedLoopError>> {
    scenarios
        .par_iter()
        .map(|s| run_scenario_until(s, cancelled))
        .collect()
}
