//! The settings of every controller kind and of the observer, in one table each: name (as
//! Python and the command line spell it), unit, meaning, type and valid range.
//!
//! This is the one place a setting is named and documented outside its config struct: the
//! preset layer applies a setting by its name from here, the Python bindings check and
//! describe settings from here (`slidercrank._native.closed_loop_schema()`), and Python builds
//! its config classes from that description, so a setting added here appears in Python with its
//! unit and doc without touching Python. The defaults are the presets' (the config
//! constructors of `slidercrank-control`); a setting left out keeps the preset's value.

use super::presets::ControllerKind;

/// The type of a setting's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingType {
    /// A real number.
    Float,
    /// A switch (`true`/`false`).
    Bool,
    /// One of the names, passed to the preset layer as its index.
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
}

/// The range a tuner searches for a real setting (`slidercrank.tune`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Search {
    /// Lowest value searched (inside the setting's valid range).
    pub low: f64,
    /// Highest value searched (> `low`).
    pub high: f64,
    /// Searched on a log scale (`low > 0`).
    pub log: bool,
}

/// One setting of a controller or of the observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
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
    /// The range a tuner searches (`None`: not tuned by default).
    pub search: Option<Search>,
}

impl Setting {
    /// The setting with a search range `[low, high]` (log scale if `log`).
    pub const fn searched(mut self, low: f64, high: f64, log: bool) -> Setting {
        self.search = Some(Search { low, high, log });
        self
    }

    /// Checks a value (a switch as 0/1, a choice as its index); the message names the setting
    /// as `owner name ...`.
    pub fn check(&self, value: f64) -> Result<(), &'static str> {
        if !value.is_finite() {
            return Err("must be finite");
        }
        match (self.ty, self.range) {
            (SettingType::Choice(c), _) => {
                if value < 0.0 || value.fract() != 0.0 || value as usize >= c.len() {
                    return Err("is not one of its choices");
                }
            }
            (SettingType::Bool, _) | (SettingType::Float, Range::Any) => {}
            (SettingType::Float, Range::Positive) if value <= 0.0 => return Err("must be > 0"),
            (SettingType::Float, Range::NonNegative) if value < 0.0 => return Err("must be >= 0"),
            (SettingType::Float, _) => {}
        }
        Ok(())
    }
}

const fn f(name: &'static str, unit: &'static str, range: Range, doc: &'static str) -> Setting {
    Setting {
        name,
        unit,
        doc,
        ty: SettingType::Float,
        range,
        search: None,
    }
}

const fn b(name: &'static str, doc: &'static str) -> Setting {
    Setting {
        name,
        unit: "",
        doc,
        ty: SettingType::Bool,
        range: Range::Any,
        search: None,
    }
}

use Range::{NonNegative as NonNeg, Positive as Pos};

const SMC: [Setting; 6] = [
    f(
        "lambda",
        "1/s",
        Pos,
        "slope of the sliding surface s4 = de4 + lambda e4",
    )
    .searched(5.0, 500.0, true),
    f("ka", "N", NonNeg, "switching gain of ka sw(s4)").searched(0.01, 40.0, true),
    f("kb", "N s/m", NonNeg, "linear gain of kb s4").searched(10.0, 1e5, true),
    f(
        "boundary_layer",
        "m/s",
        NonNeg,
        "boundary layer of the saturated switching function (0: sign)",
    )
    .searched(1e-3, 1.0, true),
    b(
        "paper_literal",
        "the sliding law as printed in the paper (eq. 36) instead of the usual one",
    ),
    f(
        "ds4_filter",
        "s",
        NonNeg,
        "time constant of the filter on the derivative of s4 (0: none)",
    ),
];

const HYBRID_OWN: [Setting; 19] = [
    b("adapt", "online adaptation of the SRWNN weights"),
    f(
        "rate_a",
        "",
        NonNeg,
        "adaptation rate of the linear weights a",
    )
    .searched(1.000000e+03, 1.000000e+08, true),
    f(
        "rate_m",
        "",
        NonNeg,
        "adaptation rate of the wavelet translations m",
    )
    .searched(1.000000e-01, 1.000000e+03, true),
    f(
        "rate_d",
        "",
        NonNeg,
        "adaptation rate of the wavelet dilations d",
    )
    .searched(1.000000e-01, 1.000000e+03, true),
    f(
        "rate_theta",
        "",
        NonNeg,
        "adaptation rate of the self-recurrent weights theta",
    )
    .searched(1.000000e-01, 1.000000e+03, true),
    f(
        "rate_w",
        "",
        NonNeg,
        "adaptation rate of the output weights w",
    )
    .searched(1.000000e+03, 1.000000e+07, true),
    f(
        "sigma",
        "1/s",
        NonNeg,
        "leak of the weights towards their offline values",
    )
    .searched(1e-3, 1.0, true),
    f(
        "radius",
        "",
        NonNeg,
        "projection radius of the weights around their offline values (0: none)",
    ),
    f(
        "dead_zone",
        "m/s",
        NonNeg,
        "no adaptation while |s4| is below it",
    ),
    f(
        "s4_limit",
        "m/s",
        NonNeg,
        "the adaptation sees s4 clipped to +-s4_limit (0: no clip)",
    ),
    b("normalize", "normalized-gradient steps"),
    b(
        "authority_weighting",
        "weight the adaptation by the force's authority |a'|",
    ),
    b(
        "freeze_when_saturated",
        "no adaptation while the force is clipped (after freeze_delay)",
    ),
    f(
        "freeze_delay",
        "s",
        NonNeg,
        "with freeze_when_saturated: freeze only once the force has been clipped this long without a break (0: at once)",
    ),
    f(
        "s4_filter",
        "s",
        NonNeg,
        "time constant of the low-pass through which the adaptation sees s4 (0: none)",
    ),
    f(
        "e_modification",
        "1/m",
        NonNeg,
        "e-modification: the leak is sigma + e_modification |s4| (0: plain sigma leak)",
    )
    .searched(10.0, 1e5, true),
    b(
        "exact_gradient",
        "exact (RTRL) gradient instead of the truncated one",
    ),
    f("output_scale", "N", Pos, "force per unit of network output").searched(1.0, 100.0, true),
    f(
        "smc_force_limit",
        "N",
        NonNeg,
        "limit of the SMC part alone (0: none)",
    ),
];

const fn concat<const A: usize, const B: usize, const N: usize>(
    a: [Setting; A],
    b: [Setting; B],
) -> [Setting; N] {
    let mut out = [a[0]; N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

const HYBRID: [Setting; 25] = concat(SMC, HYBRID_OWN);

const COMPUTED_TORQUE: [Setting; 2] = [
    f("kp", "1/s^2", Pos, "position gain of the slider error").searched(10.0, 1e5, true),
    f("kv", "1/s", Pos, "velocity gain of the slider error").searched(1.0, 1e3, true),
];

const COMPUTED_TORQUE_FULL: [Setting; 7] = [
    f("kp", "1/s^2", Pos, "position gain of the slider error").searched(10.0, 1e5, true),
    f("kv", "1/s", Pos, "velocity gain of the slider error").searched(1.0, 1e3, true),
    f("kp_crank", "1/s^2", Pos, "position gain of the crank error").searched(10.0, 1e5, true),
    f("kv_crank", "1/s", Pos, "velocity gain of the crank error").searched(1.0, 1e3, true),
    f(
        "blend_lo",
        "m/rad",
        NonNeg,
        "|a'| below which the crank loop takes over entirely",
    ),
    f(
        "blend_hi",
        "m/rad",
        Pos,
        "|a'| above which the slider loop acts alone (> blend_lo)",
    ),
    f(
        "delta",
        "m/rad",
        Pos,
        "regularization of the division by a'",
    ),
];

const WNN: [Setting; 11] = [
    f("lambda", "1/s", Pos, "slope of the sliding surface").searched(5.0, 500.0, true),
    f("eta_w", "", NonNeg, "learning rate of the output weights").searched(1e3, 1e7, true),
    f("eta_m", "", NonNeg, "learning rate of the translations").searched(0.1, 1e3, true),
    f("eta_d", "", NonNeg, "learning rate of the dilations").searched(0.1, 1e3, true),
    f("k_rb", "N", NonNeg, "initial gain of the robust term").searched(0.01, 10.0, true),
    f("eta_rb", "", NonNeg, "adaptation rate of the robust gain"),
    f(
        "k_rb_max",
        "N",
        NonNeg,
        "bound of the robust gain (>= k_rb)",
    ),
    f(
        "boundary_layer",
        "m/s",
        NonNeg,
        "boundary layer of the robust term (0: sign)",
    ),
    f("kp", "N/m", NonNeg, "proportional gain on the slider error"),
    f("kd", "N s/m", NonNeg, "derivative gain on the slider error").searched(1.0, 1e4, true),
    b("adapt", "online learning"),
];

const PID: [Setting; 3] = [
    f("kp", "N/m", NonNeg, "proportional gain").searched(1e3, 1e6, true),
    f("ki", "N/(m s)", NonNeg, "integral gain").searched(1e4, 1e8, true),
    f("kd", "N s/m", NonNeg, "derivative gain").searched(1e2, 1e5, true),
];

/// The names of the observer's model terms (the `model_term` choice), in code order.
pub const MODEL_TERMS: &[&str] = &["closed_chain", "paper", "none"];

/// The observer's settings (prefix `observer.` in a controller's overrides).
pub const OBSERVER_SETTINGS: &[Setting] = &[
    f(
        "wn",
        "rad/s",
        Pos,
        "natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate)",
    )
    .searched(10.0, 300.0, true),
    f(
        "zeta",
        "",
        Pos,
        "damping of the linear error dynamics (lp = 2 zeta wn on every coordinate)",
    )
    .searched(0.3, 3.0, false),
    f("k0", "", NonNeg, "switching gain on every coordinate"),
    f(
        "boundary_layer",
        "rad or m",
        NonNeg,
        "boundary layer of the switching term (0: sign)",
    ),
    b(
        "project",
        "project the velocity estimate onto the constraint tangent",
    ),
    f(
        "ki",
        "",
        NonNeg,
        "integral (disturbance) injection gain on every coordinate",
    ),
    Setting {
        name: "model_term",
        unit: "",
        doc: "model term of the observer: closed_chain (the KKT model), paper (the \
              paper-literal open chain D^-1 (tau - C qd - g)) or none",
        ty: SettingType::Choice(MODEL_TERMS),
        range: Range::Any,
        search: None,
    },
];

/// The settings of a controller kind.
pub fn settings(kind: ControllerKind) -> &'static [Setting] {
    match kind {
        ControllerKind::Hybrid => &HYBRID,
        ControllerKind::Smc => &SMC,
        ControllerKind::ComputedTorque => &COMPUTED_TORQUE,
        ControllerKind::ComputedTorqueFull => &COMPUTED_TORQUE_FULL,
        ControllerKind::Wnn => &WNN,
        ControllerKind::Pid => &PID,
    }
}

/// The setting `name` of `kind` (`observer.` prefix: the observer's).
pub fn find(kind: ControllerKind, name: &str) -> Option<&'static Setting> {
    match name.strip_prefix("observer.") {
        Some(rest) => OBSERVER_SETTINGS.iter().find(|s| s.name == rest),
        None => settings(kind).iter().find(|s| s.name == name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_ranges_checked() {
        for k in ControllerKind::ALL {
            let s = settings(k);
            for (i, a) in s.iter().enumerate() {
                assert!(s[i + 1..].iter().all(|b| b.name != a.name), "{}", a.name);
                assert!(!a.doc.is_empty());
            }
        }
        let wn = find(ControllerKind::Smc, "observer.wn").unwrap();
        assert_eq!(wn.check(0.0), Err("must be > 0"));
        assert_eq!(wn.check(f64::NAN), Err("must be finite"));
        let mt = find(ControllerKind::Pid, "observer.model_term").unwrap();
        assert!(mt.check(2.0).is_ok() && mt.check(3.0).is_err() && mt.check(0.5).is_err());
        assert!(find(ControllerKind::Pid, "lambda").is_none());
    }

    /// Every search range is inside the setting's valid range, ordered, and positive where it
    /// is searched on a log scale; the PID's is the issue's.
    #[test]
    fn search_ranges_are_valid() {
        let all = ControllerKind::ALL
            .iter()
            .flat_map(|k| settings(*k).iter())
            .chain(OBSERVER_SETTINGS.iter());
        let mut n = 0;
        for s in all {
            if let Some(r) = s.search {
                n += 1;
                assert_eq!(s.ty, SettingType::Float, "{}", s.name);
                assert!(r.low < r.high, "{}", s.name);
                assert!(!r.log || r.low > 0.0, "{}", s.name);
                assert!(
                    s.check(r.low).is_ok() && s.check(r.high).is_ok(),
                    "{}",
                    s.name
                );
            }
        }
        assert!(n >= 20);
        let kp = find(ControllerKind::Pid, "kp").unwrap().search.unwrap();
        assert_eq!((kp.low, kp.high, kp.log), (1e3, 1e6, true));
        for k in ControllerKind::ALL {
            assert!(settings(k).iter().any(|s| s.search.is_some()), "{k:?}");
        }
    }
}
