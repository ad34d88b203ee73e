use super::*;
use crate::closed_loop::presets::{
    configure, preset_values, ComputedTorqueFullPreset, ComputedTorquePreset, ControllerKind,
    ControllerPreset, ControllerSpec, HybridPreset, PidPreset, Preset, SmcPreset, WnnPreset,
};
use slidercrank_control::model::Params;

#[test]
fn names_are_unique_and_documented() {
    for k in ControllerKind::ALL {
        let s = crate::closed_loop::presets::settings_of_kind(k);
        for (i, a) in s.iter().enumerate() {
            assert!(s[i + 1..].iter().all(|b| b.name != a.name), "{}", a.name);
            assert!(!a.doc.is_empty());
        }
    }
    let wn = find(OBSERVER, "wn").unwrap();
    assert_eq!(wn.info.check(0.0), Err("must be > 0"));
    assert_eq!(wn.info.check(f64::NAN), Err("must be finite"));
    let mt = find(OBSERVER, "model_term").unwrap();
    assert!(mt.info.check(2.0).is_ok() && mt.info.check(3.0).is_err());
    assert!(mt.info.check(0.5).is_err());
    assert!(find(PID, "lambda").is_none());
}

/// A value of `info`'s type and range that differs from `now`.
fn another(info: &Info, now: f64) -> f64 {
    match info.ty {
        SettingType::Bool => 1.0 - now,
        SettingType::Choice(c) => ((now as usize + 1) % c.len()) as f64,
        SettingType::Float => {
            if now > 0.0 && now < 1e100 {
                now * 1.37
            } else {
                0.73
            }
        }
    }
}

/// Every setting of every kind and of the observer changes the configuration it is applied
/// to, and reads back as set: a setting that is accepted but does nothing fails here.
fn every_setting_changes<K: ControllerPreset>() {
    for preset in [Preset::Paper, Preset::Tuned] {
        let base = ControllerSpec::new(K::KIND, preset);
        let (cfg0, obs0) = configure::<K>(&base, &Params::paper(), None).unwrap();
        for info in K::infos() {
            let now = K::get(&cfg0, info.name).unwrap();
            let v = another(info, now);
            let mut spec = base.clone();
            spec.overrides.push((info.name.to_owned(), v));
            let (cfg, obs) = configure::<K>(&spec, &Params::paper(), None)
                .unwrap_or_else(|e| panic!("{:?} {}: {e}", K::KIND, info.name));
            assert_ne!(
                cfg,
                cfg0,
                "{:?} {} = {v} changes nothing",
                K::KIND,
                info.name
            );
            assert_eq!(obs, obs0);
            let back = K::get(&cfg, info.name).unwrap();
            assert!(
                (back - v).abs() <= 1e-12 * v.abs(),
                "{} {back} {v}",
                info.name
            );
        }
        for s in OBSERVER {
            let now = (s.get)(&obs0);
            let mut v = another(&s.info, now);
            if s.info.name == "zeta" && obs0.k1[0] == 1e-5 {
                // The paper's observer has lp = 0: any zeta of it is 0 until wn moves.
                v = 1.3;
            }
            let mut spec = base.clone();
            spec.overrides
                .push((format!("observer.{}", s.info.name), v));
            let (cfg, obs) = configure::<K>(&spec, &Params::paper(), None).unwrap();
            assert_eq!(cfg, cfg0);
            assert_ne!(obs, obs0, "observer {} = {v} changes nothing", s.info.name);
            let back = (s.get)(&obs);
            assert!(
                (back - v).abs() <= 1e-9 * v.abs(),
                "{} {back} {v}",
                s.info.name
            );
        }
    }
}

#[test]
fn every_setting_has_an_effect() {
    every_setting_changes::<HybridPreset>();
    every_setting_changes::<SmcPreset>();
    every_setting_changes::<ComputedTorquePreset>();
    every_setting_changes::<ComputedTorqueFullPreset>();
    every_setting_changes::<WnnPreset>();
    every_setting_changes::<PidPreset>();
}

#[test]
fn unknown_settings_are_errors() {
    for k in ControllerKind::ALL {
        let mut spec = ControllerSpec::new(k, Preset::Tuned);
        spec.overrides.push(("no_such_setting".into(), 1.0));
        assert!(
            crate::closed_loop::presets::build_controller(&spec, &Params::paper(), None).is_err()
        );
        let mut spec = ControllerSpec::new(k, Preset::Tuned);
        spec.overrides.push(("observer.no_such".into(), 1.0));
        assert!(
            crate::closed_loop::presets::build_controller(&spec, &Params::paper(), None).is_err()
        );
    }
    let mut c = ClosedLoopConfig::paper();
    assert_eq!(
        apply_run(&mut c, "no_such", RunValue::Float(1.0)),
        Err(SettingError::Unknown)
    );
}

/// Every run setting changes the configuration and reads back as set.
#[test]
fn every_run_setting_has_an_effect() {
    let c0 = ClosedLoopConfig::paper();
    for s in RUN {
        let v = match s.ty {
            RunType::Float => RunValue::Float(match (s.get)(&c0) {
                Some(RunValue::Float(x)) if x > 0.0 => x * 0.5,
                _ => 0.25,
            }),
            RunType::FloatOrFour | RunType::Four => RunValue::Four([0.1, 0.2, 0.3, 0.4]),
            RunType::Held => RunValue::Held(Held::Constant(0.5)),
            RunType::Count => RunValue::Count(7),
            RunType::Switch => RunValue::Switch(true),
        };
        let mut c = c0.clone();
        apply_run(&mut c, s.info.name, v.clone()).unwrap();
        assert_ne!(c, c0, "run setting {} changes nothing", s.info.name);
        assert_eq!((s.get)(&c), Some(v), "{}", s.info.name);
    }
}

#[test]
fn preset_values_are_the_presets() {
    let v = preset_values(ControllerKind::Hybrid, Preset::Tuned);
    let kb = v.iter().find(|(n, _)| n == "kb").unwrap().1;
    assert_eq!(kb, 1000.0);
    let wn = v.iter().find(|(n, _)| n == "observer.wn").unwrap().1;
    assert!((wn - 50.0).abs() < 1e-12);
}
