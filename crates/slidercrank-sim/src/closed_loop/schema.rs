//! The settings of every controller kind, of the observer and of a run, one table each.
//!
//! An entry is the one place a setting is named outside its config struct: it carries the
//! name (as Python and the command line spell it), unit, meaning, type, valid range, the range
//! a tuner searches, and the functions that read and set its field. Applying settings is one
//! generic function ([`apply`]); an unknown name is an error, and a test checks that every
//! entry changes the configuration it is applied to. The Python bindings describe and check
//! settings from here (`slidercrank._native.closed_loop_schema()`), so a setting added here
//! appears in Python with its unit, doc and preset value without touching Python.

use slidercrank_control::computed_torque::{
    FullComputedTorqueConfig, SlaveRowComputedTorqueConfig,
};
use slidercrank_control::hybrid::Adaptation;
use slidercrank_control::observer::{ModelTerm, ObserverConfig, VelocityProjection};
use slidercrank_control::pid::PidConfig;
use slidercrank_control::smc::{SlidingLaw, SmcConfig};
use slidercrank_control::srwnn::GradientMode;
use slidercrank_control::switching::Switching;
use slidercrank_control::wnn::WaiWnnConfig;

use super::{ClosedLoopConfig, Held, VelocitySource};

/// Number of product nodes of the WNN baseline.
pub const WNN_NW: usize = 5;

/// The type of a setting's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingType {
    /// A real number.
    Float,
    /// A switch (`true`/`false`, passed as 1/0).
    Bool,
    /// One of the names, passed as its index.
    Choice(&'static [&'static str]),
}

/// The values a real setting may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    /// Any finite number.
    Any,
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// > 0, `+inf` included (a limit that may be switched off).
    Limit,
}

/// The interval a tuner searches for a real setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Search {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
    /// Searched on a logarithmic scale.
    pub log: bool,
}

/// What a setting is: name, unit, meaning, type, ranges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Info {
    /// The name.
    pub name: &'static str,
    /// Unit (empty: dimensionless or a switch).
    pub unit: &'static str,
    /// What it does, with the meaning of special values.
    pub doc: &'static str,
    /// Type of the value.
    pub ty: SettingType,
    /// Valid range of a real value.
    pub range: Range,
    /// The tuner's search interval (`None`: not tuned).
    pub search: Option<Search>,
}

impl Info {
    /// Checks a value (a switch as 0/1, a choice as its index).
    pub fn check(&self, value: f64) -> Result<(), &'static str> {
        if self.range == Range::Limit && value == f64::INFINITY {
            return Ok(());
        }
        if !value.is_finite() {
            return Err("must be finite");
        }
        match (self.ty, self.range) {
            (SettingType::Choice(c), _)
                if value < 0.0 || value.fract() != 0.0 || value as usize >= c.len() =>
            {
                return Err("is not one of its choices");
            }
            (SettingType::Bool, _) if value != 0.0 && value != 1.0 => {
                return Err("must be a switch (0 or 1)")
            }
            (SettingType::Float, Range::Positive | Range::Limit) if value <= 0.0 => {
                return Err("must be > 0")
            }
            (SettingType::Float, Range::NonNegative) if value < 0.0 => return Err("must be >= 0"),
            _ => {}
        }
        Ok(())
    }
}

/// One setting of a configuration of type `C`: what it is, and how to read and set it.
pub struct Setting<C: 'static> {
    /// Name, unit, meaning, type, ranges.
    pub info: Info,
    /// Reads the setting from a configuration (a switch as 0/1, a choice as its index).
    pub get: fn(&C) -> f64,
    /// Sets it (the value passed [`Info::check`]).
    pub set: fn(&mut C, f64),
}

/// A table of settings of `C`.
pub type Table<C> = &'static [Setting<C>];

/// Why a setting could not be applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingError {
    /// No setting of that name (the table's owner is named).
    Unknown,
    /// The value is out of range (setting, why).
    Invalid(&'static str, &'static str),
}

/// The entry `name` of `table`.
pub fn find<C>(table: Table<C>, name: &str) -> Option<&'static Setting<C>> {
    table.iter().find(|s| s.info.name == name)
}

/// Checks `value` against the entry `name` of `table` and sets it on `cfg`.
pub fn apply<C>(table: Table<C>, cfg: &mut C, name: &str, value: f64) -> Result<(), SettingError> {
    let s = find(table, name).ok_or(SettingError::Unknown)?;
    s.info
        .check(value)
        .map_err(|why| SettingError::Invalid(s.info.name, why))?;
    (s.set)(cfg, value);
    Ok(())
}

const fn info(
    name: &'static str,
    unit: &'static str,
    ty: SettingType,
    range: Range,
    search: Option<Search>,
    doc: &'static str,
) -> Info {
    Info {
        name,
        unit,
        doc,
        ty,
        range,
        search,
    }
}

const fn log(low: f64, high: f64) -> Option<Search> {
    Some(Search {
        low,
        high,
        log: true,
    })
}

const fn lin(low: f64, high: f64) -> Option<Search> {
    Some(Search {
        low,
        high,
        log: false,
    })
}

/// A real setting on a field: `float!(name, unit, range, search, doc, |c| c.field)`.
macro_rules! float {
    ($name:literal, $unit:literal, $range:ident, $search:expr, $doc:literal, |$c:ident| $f:expr) => {
        Setting {
            info: info(
                $name,
                $unit,
                SettingType::Float,
                Range::$range,
                $search,
                $doc,
            ),
            get: |$c| $f,
            set: |$c, v| $f = v,
        }
    };
}

/// A switch on a `bool` field.
macro_rules! switch {
    ($name:literal, $doc:literal, |$c:ident| $f:expr) => {
        Setting {
            info: info($name, "", SettingType::Bool, Range::Any, None, $doc),
            get: |$c| f64::from(u8::from($f)),
            set: |$c, v| $f = v != 0.0,
        }
    };
}

fn layer_of(s: &Switching<f64>) -> f64 {
    match *s {
        Switching::Sign => 0.0,
        Switching::Saturation { boundary_layer } => boundary_layer,
    }
}

fn switching_of(v: f64) -> Switching<f64> {
    if v > 0.0 {
        Switching::Saturation { boundary_layer: v }
    } else {
        Switching::Sign
    }
}

/// 0 for an unbounded value (`inf`), the value otherwise.
fn zero_for_inf(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

fn inf_for_zero(v: f64) -> f64 {
    if v > 0.0 {
        v
    } else {
        f64::INFINITY
    }
}

/// The sliding-mode controller (also the SMC part of the hybrid).
pub const SMC: Table<SmcConfig<f64>> = &[
    float!(
        "lambda",
        "1/s",
        Positive,
        log(5.0, 500.0),
        "slope of the sliding surface s4 = de4 + lambda e4",
        |c| c.lambda
    ),
    float!(
        "ka",
        "N",
        NonNegative,
        log(0.01, 40.0),
        "switching gain of ka sw(s4)",
        |c| c.ka
    ),
    float!(
        "kb",
        "N s/m",
        NonNegative,
        log(10.0, 1e5),
        "linear gain of kb s4",
        |c| c.kb
    ),
    Setting {
        info: info(
            "boundary_layer",
            "m/s",
            SettingType::Float,
            Range::NonNegative,
            log(1e-3, 1.0),
            "boundary layer of the saturated switching function (0: sign)",
        ),
        get: |c| layer_of(&c.switching),
        set: |c, v| c.switching = switching_of(v),
    },
    Setting {
        info: info(
            "paper_literal",
            "",
            SettingType::Bool,
            Range::Any,
            None,
            "the sliding law as printed in the paper (eq. 36) instead of the usual one",
        ),
        get: |c| f64::from(u8::from(c.law == SlidingLaw::PaperLiteral)),
        set: |c, v| {
            c.law = if v != 0.0 {
                SlidingLaw::PaperLiteral
            } else {
                SlidingLaw::Usual
            }
        },
    },
    float!(
        "ds4_filter",
        "s",
        NonNegative,
        None,
        "time constant of the filter on the derivative of s4 (0: none)",
        |c| c.ds4_filter
    ),
    float!(
        "lambda_i",
        "1/s^2",
        NonNegative,
        None,
        "integral gain of the sliding surface s4 = de4 + lambda e4 + z, z = lambda_i int e4 \
         clipped to +-integral_limit and held while the force is clipped (0: the paper's \
         surface, no integral)",
        |c| c.lambda_i
    ),
    Setting {
        info: info(
            "integral_limit",
            "m/s",
            SettingType::Float,
            Range::NonNegative,
            None,
            "bound of the surface's integral term |z| (0: unbounded)",
        ),
        get: |c| zero_for_inf(c.integral_limit),
        set: |c, v| c.integral_limit = inf_for_zero(v),
    },
];

/// The hybrid's settings besides its network: the SMC part, the adaptation law and the
/// output scale (the network itself is the scenario's `network`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HybridSettings {
    /// The sliding-mode part (its settings: [`SMC`]).
    pub smc: SmcConfig<f64>,
    /// The online adaptation law.
    pub adaptation: Adaptation<f64>,
    /// Output scale `c_y`, N per network unit.
    pub output_scale: f64,
}

/// The hybrid's own settings (its SMC part takes the [`SMC`] names too: [`hybrid_infos`]).
pub const HYBRID: Table<HybridSettings> = &[
    switch!("adapt", "online adaptation of the SRWNN weights", |c| c
        .adaptation
        .enabled),
    float!(
        "rate_a",
        "",
        NonNegative,
        log(1e3, 1e8),
        "adaptation rate of the linear weights a",
        |c| c.adaptation.rates.a
    ),
    float!(
        "rate_m",
        "",
        NonNegative,
        log(0.1, 1e3),
        "adaptation rate of the wavelet translations m",
        |c| c.adaptation.rates.m
    ),
    float!(
        "rate_d",
        "",
        NonNegative,
        log(0.1, 1e3),
        "adaptation rate of the wavelet dilations d",
        |c| c.adaptation.rates.d
    ),
    float!(
        "rate_theta",
        "",
        NonNegative,
        log(0.1, 1e3),
        "adaptation rate of the self-recurrent weights theta",
        |c| c.adaptation.rates.theta
    ),
    float!(
        "rate_w",
        "",
        NonNegative,
        log(1e3, 1e7),
        "adaptation rate of the output weights w",
        |c| c.adaptation.rates.w
    ),
    float!(
        "sigma",
        "1/s",
        NonNegative,
        log(1e-3, 1.0),
        "leak of the weights towards their offline values",
        |c| c.adaptation.sigma
    ),
    Setting {
        info: info(
            "radius",
            "",
            SettingType::Float,
            Range::NonNegative,
            None,
            "projection radius of the weights around their offline values (0: none)",
        ),
        get: |c| zero_for_inf(c.adaptation.radius),
        set: |c, v| c.adaptation.radius = inf_for_zero(v),
    },
    float!(
        "dead_zone",
        "m/s",
        NonNegative,
        None,
        "no adaptation while |s4| is below it",
        |c| c.adaptation.s4_dead_zone
    ),
    Setting {
        info: info(
            "s4_limit",
            "m/s",
            SettingType::Float,
            Range::NonNegative,
            None,
            "the adaptation sees s4 clipped to +-s4_limit (0: no clip)",
        ),
        get: |c| zero_for_inf(c.adaptation.s4_limit),
        set: |c, v| c.adaptation.s4_limit = inf_for_zero(v),
    },
    switch!("normalize", "normalized-gradient steps", |c| c
        .adaptation
        .normalize),
    switch!(
        "authority_weighting",
        "weight the adaptation by the force's authority |a'|",
        |c| c.adaptation.authority_weighting
    ),
    switch!(
        "freeze_when_saturated",
        "no adaptation while the force is clipped (after freeze_delay)",
        |c| c.adaptation.freeze_when_saturated
    ),
    float!(
        "freeze_delay",
        "s",
        NonNegative,
        None,
        "with freeze_when_saturated: freeze only once the force has been clipped this long \
         without a break (0: at once)",
        |c| c.adaptation.freeze_delay
    ),
    float!(
        "s4_filter",
        "s",
        NonNegative,
        None,
        "time constant of the low-pass through which the adaptation sees s4 (0: none)",
        |c| c.adaptation.s4_filter
    ),
    float!(
        "e_modification",
        "1/m",
        NonNegative,
        log(10.0, 1e5),
        "e-modification: the leak is sigma + e_modification |s4| (0: plain sigma leak)",
        |c| c.adaptation.e_modification
    ),
    Setting {
        info: info(
            "exact_gradient",
            "",
            SettingType::Bool,
            Range::Any,
            None,
            "exact (RTRL) gradient instead of the truncated one",
        ),
        get: |c| f64::from(u8::from(c.adaptation.gradient == GradientMode::Exact)),
        set: |c, v| {
            c.adaptation.gradient = if v != 0.0 {
                GradientMode::Exact
            } else {
                GradientMode::Truncated
            }
        },
    },
    float!(
        "output_scale",
        "N",
        Positive,
        log(1.0, 100.0),
        "force per unit of network output",
        |c| c.output_scale
    ),
];

/// Computed torque in the paper's form.
pub const COMPUTED_TORQUE: Table<SlaveRowComputedTorqueConfig<f64>> = &[
    float!(
        "kp",
        "1/s^2",
        Positive,
        log(10.0, 1e5),
        "position gain of the slider error",
        |c| c.kp
    ),
    float!(
        "kv",
        "1/s",
        Positive,
        log(1.0, 1e3),
        "velocity gain of the slider error",
        |c| c.kv
    ),
];

/// Full computed torque.
pub const COMPUTED_TORQUE_FULL: Table<FullComputedTorqueConfig<f64>> = &[
    float!(
        "kp",
        "1/s^2",
        Positive,
        log(10.0, 1e5),
        "position gain of the slider error",
        |c| c.kp
    ),
    float!(
        "kv",
        "1/s",
        Positive,
        log(1.0, 1e3),
        "velocity gain of the slider error",
        |c| c.kv
    ),
    float!(
        "kp_crank",
        "1/s^2",
        Positive,
        log(10.0, 1e5),
        "position gain of the crank error",
        |c| c.kp_crank
    ),
    float!(
        "kv_crank",
        "1/s",
        Positive,
        log(1.0, 1e3),
        "velocity gain of the crank error",
        |c| c.kv_crank
    ),
    float!(
        "blend_lo",
        "m/rad",
        NonNegative,
        None,
        "|a'| below which the crank loop takes over entirely",
        |c| c.blend_lo
    ),
    float!(
        "blend_hi",
        "m/rad",
        Positive,
        None,
        "|a'| above which the slider loop acts alone (> blend_lo)",
        |c| c.blend_hi
    ),
    float!(
        "delta",
        "m/rad",
        Positive,
        None,
        "regularization of the division by a'",
        |c| c.delta
    ),
];

/// Wai's WNN baseline.
pub const WNN: Table<WaiWnnConfig<f64, WNN_NW>> = &[
    float!(
        "lambda",
        "1/s",
        Positive,
        log(5.0, 500.0),
        "slope of the sliding surface",
        |c| c.lambda
    ),
    float!(
        "eta_w",
        "",
        NonNegative,
        log(1e3, 1e7),
        "learning rate of the output weights",
        |c| c.eta_w
    ),
    float!(
        "eta_m",
        "",
        NonNegative,
        log(0.1, 1e3),
        "learning rate of the translations",
        |c| c.eta_m
    ),
    float!(
        "eta_d",
        "",
        NonNegative,
        log(0.1, 1e3),
        "learning rate of the dilations",
        |c| c.eta_d
    ),
    float!(
        "k_rb",
        "N",
        NonNegative,
        log(0.01, 10.0),
        "initial gain of the robust term",
        |c| c.k_rb
    ),
    float!(
        "eta_rb",
        "",
        NonNegative,
        None,
        "adaptation rate of the robust gain",
        |c| c.eta_rb
    ),
    float!(
        "k_rb_max",
        "N",
        NonNegative,
        None,
        "bound of the robust gain (>= k_rb)",
        |c| c.k_rb_max
    ),
    float!(
        "boundary_layer",
        "m/s",
        NonNegative,
        None,
        "boundary layer of the robust term (0: sign)",
        |c| c.boundary_layer
    ),
    float!(
        "kp",
        "N/m",
        NonNegative,
        None,
        "proportional gain on the slider error",
        |c| c.kp
    ),
    float!(
        "kd",
        "N s/m",
        NonNegative,
        log(1.0, 1e4),
        "derivative gain on the slider error",
        |c| c.kd
    ),
    switch!("adapt", "online learning", |c| c.adapt),
];

/// PID.
pub const PID: Table<PidConfig<f64>> = &[
    float!(
        "kp",
        "N/m",
        NonNegative,
        log(1e3, 1e6),
        "proportional gain",
        |c| c.kp
    ),
    float!(
        "ki",
        "N/(m s)",
        NonNegative,
        log(1e4, 1e8),
        "integral gain",
        |c| c.ki
    ),
    float!(
        "kd",
        "N s/m",
        NonNegative,
        log(1e2, 1e5),
        "derivative gain",
        |c| c.kd
    ),
];

/// The names of the observer's model terms (the `model_term` choice), in code order.
pub const MODEL_TERMS: &[&str] = &["closed_chain", "paper", "none"];

const MODEL_TERM_CODES: [ModelTerm; 3] = [
    ModelTerm::Constrained,
    ModelTerm::Unconstrained,
    ModelTerm::None,
];

/// `wn = sqrt(k1)` of the first coordinate (the settings set all four alike).
fn wn_of(c: &ObserverConfig<f64>) -> f64 {
    c.k1[0].sqrt()
}

/// `zeta = lp / (2 wn)` (0 for `wn = 0`).
fn zeta_of(c: &ObserverConfig<f64>) -> f64 {
    let wn = wn_of(c);
    if wn > 0.0 {
        c.lp[0] / (2.0 * wn)
    } else {
        0.0
    }
}

/// The observer's settings (prefix `observer.` among a controller's settings). `wn` and
/// `zeta` describe the linear error dynamics `k1 = wn^2`, `lp = 2 zeta wn` on every
/// coordinate: setting one keeps the other.
pub const OBSERVER: Table<ObserverConfig<f64>> = &[
    Setting {
        info: info(
            "wn",
            "rad/s",
            SettingType::Float,
            Range::Positive,
            log(10.0, 300.0),
            "natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate; \
             the damping zeta is kept)",
        ),
        get: wn_of,
        set: |c, v| {
            let zeta = zeta_of(c);
            c.k1 = [v * v; 4];
            c.lp = [2.0 * zeta * v; 4];
        },
    },
    Setting {
        info: info(
            "zeta",
            "",
            SettingType::Float,
            Range::Positive,
            lin(0.3, 3.0),
            "damping of the linear error dynamics (lp = 2 zeta wn on every coordinate)",
        ),
        get: zeta_of,
        set: |c, v| c.lp = [2.0 * v * wn_of(c); 4],
    },
    Setting {
        info: info(
            "k0",
            "",
            SettingType::Float,
            Range::NonNegative,
            None,
            "switching gain on every coordinate",
        ),
        get: |c| c.k0[0],
        set: |c, v| c.k0 = [v; 4],
    },
    Setting {
        info: info(
            "boundary_layer",
            "rad or m",
            SettingType::Float,
            Range::NonNegative,
            None,
            "boundary layer of the switching term (0: sign)",
        ),
        get: |c| layer_of(&c.switching),
        set: |c, v| c.switching = switching_of(v),
    },
    Setting {
        info: info(
            "project",
            "",
            SettingType::Bool,
            Range::Any,
            None,
            "project the velocity estimate onto the constraint tangent",
        ),
        get: |c| f64::from(u8::from(c.projection == VelocityProjection::Tangent)),
        set: |c, v| {
            c.projection = if v != 0.0 {
                VelocityProjection::Tangent
            } else {
                VelocityProjection::None
            }
        },
    },
    Setting {
        info: info(
            "ki",
            "",
            SettingType::Float,
            Range::NonNegative,
            None,
            "integral (disturbance) injection gain on every coordinate",
        ),
        get: |c| c.ki[0],
        set: |c, v| c.ki = [v; 4],
    },
    Setting {
        info: info(
            "gate",
            "",
            SettingType::Bool,
            Range::Any,
            None,
            "plausibility gates on each measurement (stroke, closure, innovation); a rejected \
             measurement is replaced by the prediction",
        ),
        get: |c| f64::from(u8::from(c.gate.enabled)),
        set: |c, v| c.gate.enabled = v != 0.0,
    },
    Setting {
        info: info(
            "gate_closure",
            "m",
            SettingType::Float,
            Range::Positive,
            None,
            "largest accepted closure error |a - a(theta1)| (and excursion past the stroke)",
        ),
        get: |c| c.gate.closure,
        set: |c, v| c.gate.closure = v,
    },
    Setting {
        info: info(
            "gate_theta",
            "rad",
            SettingType::Float,
            Range::Positive,
            None,
            "largest accepted distance of theta1 from the one-sample prediction",
        ),
        get: |c| c.gate.innovation_theta,
        set: |c, v| c.gate.innovation_theta = v,
    },
    Setting {
        info: info(
            "gate_a",
            "m",
            SettingType::Float,
            Range::Positive,
            None,
            "largest accepted distance of a from the one-sample prediction",
        ),
        get: |c| c.gate.innovation_a,
        set: |c, v| c.gate.innovation_a = v,
    },
    Setting {
        info: info(
            "gate_reacquire",
            "s",
            SettingType::Float,
            Range::NonNegative,
            None,
            "how long rejections last before a measurement that passes the stroke and closure \
             checks is accepted whatever its distance from the prediction",
        ),
        get: |c| c.gate.reacquire_after,
        set: |c, v| c.gate.reacquire_after = v,
    },
    Setting {
        info: info(
            "gate_arm",
            "s",
            SettingType::Float,
            Range::NonNegative,
            None,
            "how long after a (re)start the distance-from-prediction gates wait before they apply",
        ),
        get: |c| c.gate.arm_after,
        set: |c, v| c.gate.arm_after = v,
    },
    Setting {
        info: info(
            "model_term",
            "",
            SettingType::Choice(MODEL_TERMS),
            Range::Any,
            None,
            "model term of the observer: closed_chain (the KKT model), paper (the \
             paper-literal open chain D^-1 (tau - C qd - g)) or none",
        ),
        get: |c| {
            MODEL_TERM_CODES
                .iter()
                .position(|m| *m == c.model_term)
                .unwrap_or(0) as f64
        },
        // The index passed `check` against MODEL_TERMS, which has as many entries.
        set: |c, v| c.model_term = MODEL_TERM_CODES[(v as usize).min(2)],
    },
];

/// The value of a run setting.
#[derive(Clone, Debug, PartialEq)]
pub enum RunValue {
    /// A real number.
    Float(f64),
    /// Four real numbers, one per coordinate `(theta1, theta2, theta3, a)`.
    Four([f64; 4]),
    /// A signal held over each sample: one number, or one per sample.
    Held(Held),
    /// A non-negative integer.
    Count(u64),
    /// A switch.
    Switch(bool),
}

/// The kind of value a run setting takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunType {
    /// A real number.
    Float,
    /// A number for all four coordinates, or four numbers.
    FloatOrFour,
    /// Four numbers.
    Four,
    /// A number, or one number per controller sample.
    Held,
    /// A non-negative integer below 2^64.
    Count,
    /// A switch.
    Switch,
}

/// One setting of a run ([`ClosedLoopConfig`]).
pub struct RunSetting {
    /// Name, unit, meaning and range (`info.ty` is unused: see `ty`).
    pub info: Info,
    /// The kind of value.
    pub ty: RunType,
    /// Reads it (`None`: unset, a default decided at run time).
    pub get: fn(&ClosedLoopConfig) -> Option<RunValue>,
    /// Sets it (the value passed [`RunSetting::check`]).
    pub set: fn(&mut ClosedLoopConfig, RunValue),
}

impl RunSetting {
    /// Checks a value's kind and range (a held table's length is the run's business:
    /// [`ClosedLoopConfig::validate`]).
    pub fn check(&self, v: &RunValue) -> Result<(), &'static str> {
        let reals: &[f64] = match (self.ty, v) {
            (RunType::Float, RunValue::Float(x)) => core::slice::from_ref(x),
            (RunType::FloatOrFour | RunType::Four, RunValue::Four(x)) => x,
            (RunType::Held, RunValue::Held(Held::Constant(x))) => core::slice::from_ref(x),
            (RunType::Held, RunValue::Held(Held::PerSample(x))) => x,
            (RunType::Count, RunValue::Count(_)) | (RunType::Switch, RunValue::Switch(_)) => &[],
            _ => return Err("has the wrong type"),
        };
        for &x in reals {
            Info {
                ty: SettingType::Float,
                ..self.info
            }
            .check(x)?;
        }
        Ok(())
    }
}

/// Checks `value` against the run setting `name` and sets it.
pub fn apply_run(
    cfg: &mut ClosedLoopConfig,
    name: &str,
    value: RunValue,
) -> Result<(), SettingError> {
    let s = RUN
        .iter()
        .find(|s| s.info.name == name)
        .ok_or(SettingError::Unknown)?;
    s.check(&value)
        .map_err(|why| SettingError::Invalid(s.info.name, why))?;
    (s.set)(cfg, value);
    Ok(())
}

fn float_of(v: RunValue) -> f64 {
    match v {
        RunValue::Float(x) => x,
        _ => f64::NAN,
    }
}

fn four_of(v: RunValue) -> [f64; 4] {
    match v {
        RunValue::Four(x) => x,
        RunValue::Float(x) => [x; 4],
        _ => [f64::NAN; 4],
    }
}

fn held_of(v: RunValue) -> Held {
    match v {
        RunValue::Held(h) => h,
        _ => Held::Constant(f64::NAN),
    }
}

/// A real run setting on a field: `run_float!(name, unit, range, doc, |c| c.field)`.
macro_rules! run_float {
    ($name:literal, $unit:literal, $range:ident, $doc:literal, |$c:ident| $f:expr) => {
        RunSetting {
            info: info($name, $unit, SettingType::Float, Range::$range, None, $doc),
            ty: RunType::Float,
            get: |$c| Some(RunValue::Float($f)),
            set: |$c, v| $f = float_of(v),
        }
    };
}

/// The settings of a run, in the order Python documents them.
pub const RUN: &[RunSetting] = &[
    RunSetting {
        info: info(
            "delay",
            "samples",
            SettingType::Float,
            Range::Any,
            None,
            "computation delay: the force computed from sample k is applied from sample k + delay \
             (0: in the same sample; at most 100)",
        ),
        ty: RunType::Count,
        get: |c| Some(RunValue::Count(c.delay)),
        set: |c, v| {
            if let RunValue::Count(n) = v {
                c.delay = n;
            }
        },
    },
    run_float!("t_final", "s", Positive, "duration of the run", |c| c
        .t_final),
    run_float!("dt", "s", Positive, "controller sample time", |c| c.dt),
    RunSetting {
        info: info(
            "noise_std",
            "rad, rad, rad, m",
            SettingType::Float,
            Range::NonNegative,
            None,
            "standard deviation of the Gaussian measurement noise on q (one value for all four)",
        ),
        ty: RunType::FloatOrFour,
        get: |c| Some(RunValue::Four(c.noise_std)),
        set: |c, v| c.noise_std = four_of(v),
    },
    RunSetting {
        info: info(
            "force_limit",
            "N",
            SettingType::Float,
            Range::Limit,
            None,
            "actuator limit |F1| <= force_limit (unset: the preset's own, 40 N for every tuned \
             controller; inf: no limit at all)",
        ),
        ty: RunType::Float,
        get: |c| c.force_limit.map(RunValue::Float),
        set: |c, v| c.force_limit = Some(float_of(v)),
    },
    RunSetting {
        info: info(
            "seed",
            "",
            SettingType::Float,
            Range::Any,
            None,
            "seed of the measurement noise (an integer in [0, 2^64))",
        ),
        ty: RunType::Count,
        get: |c| Some(RunValue::Count(c.seed)),
        set: |c, v| {
            if let RunValue::Count(n) = v {
                c.seed = n;
            }
        },
    },
    RunSetting {
        info: info(
            "true_velocity",
            "",
            SettingType::Bool,
            Range::Any,
            None,
            "give the controller the true velocities instead of the observer's (ablation)",
        ),
        ty: RunType::Switch,
        get: |c| Some(RunValue::Switch(c.velocity == VelocitySource::True)),
        set: |c, v| {
            c.velocity = if v == RunValue::Switch(true) {
                VelocitySource::True
            } else {
                VelocitySource::Observer
            }
        },
    },
    run_float!(
        "friction",
        "N m s/rad",
        NonNegative,
        "viscous friction on the crank of the true plant",
        |c| c.plant_config.friction_viscous
    ),
    run_float!(
        "coulomb",
        "N m",
        NonNegative,
        "Coulomb friction on the crank of the true plant, coulomb tanh(omega1 / coulomb_band)",
        |c| c.plant_config.friction_coulomb
    ),
    run_float!(
        "coulomb_band",
        "rad/s",
        Positive,
        "smoothing speed of the Coulomb friction",
        |c| c.plant_config.coulomb_band
    ),
    RunSetting {
        info: info(
            "load_torque",
            "N m",
            SettingType::Float,
            Range::Any,
            None,
            "load torque on the crank of the true plant (counter-clockwise positive), held over \
             each sample: a number or one value per sample",
        ),
        ty: RunType::Held,
        get: |c| Some(RunValue::Held(c.load_torque.clone())),
        set: |c, v| c.load_torque = held_of(v),
    },
    RunSetting {
        info: info(
            "disturbance_force",
            "N",
            SettingType::Float,
            Range::Any,
            None,
            "disturbance force on the slider of the true plant, adding to F1, held over each \
             sample: a number or one value per sample",
        ),
        ty: RunType::Held,
        get: |c| Some(RunValue::Held(c.disturbance_force.clone())),
        set: |c, v| c.disturbance_force = held_of(v),
    },
    run_float!(
        "quant_rad",
        "rad",
        NonNegative,
        "encoder resolution of the angles (0: none)",
        |c| c.quant_rad
    ),
    run_float!(
        "quant_m",
        "m",
        NonNegative,
        "encoder resolution of the slider (0: none)",
        |c| c.quant_m
    ),
    RunSetting {
        info: info(
            "theta0",
            "rad",
            SettingType::Float,
            Range::Any,
            None,
            "initial crank angle of the plant (unset: on the reference at t = 0)",
        ),
        ty: RunType::Float,
        get: |c| c.theta0.map(RunValue::Float),
        set: |c, v| c.theta0 = Some(float_of(v)),
    },
    RunSetting {
        info: info(
            "omega0",
            "rad/s",
            SettingType::Float,
            Range::Any,
            None,
            "initial crank speed of the plant (unset: the reference's at t = 0)",
        ),
        ty: RunType::Float,
        get: |c| c.omega0.map(RunValue::Float),
        set: |c, v| c.omega0 = Some(float_of(v)),
    },
    RunSetting {
        info: info(
            "observer_qd0",
            "rad/s, m/s",
            SettingType::Float,
            Range::Any,
            None,
            "initial velocity estimate of the observer",
        ),
        ty: RunType::Four,
        get: |c| Some(RunValue::Four(c.observer_qd0)),
        set: |c, v| c.observer_qd0 = four_of(v),
    },
    run_float!(
        "rtol",
        "",
        Positive,
        "relative tolerance of the plant's integrator",
        |c| c.plant_config.rtol
    ),
    run_float!(
        "atol",
        "",
        NonNegative,
        "absolute tolerance of the plant's integrator",
        |c| c.plant_config.atol
    ),
];

/// The infos of a table, in order.
pub fn infos<C>(table: Table<C>) -> impl Iterator<Item = &'static Info> {
    table.iter().map(|s| &s.info)
}

/// The hybrid's settings as Python lists them: the SMC part's, then its own.
pub fn hybrid_infos() -> impl Iterator<Item = &'static Info> {
    infos(SMC).chain(infos(HYBRID))
}

#[cfg(test)]
mod tests;
