//! The preset layer: every kind and preset builds, overrides are checked by name, batches
//! run in parallel in order, and the tuned presets close the loop on the nominal plant within
//! bounds (not exact trajectories).

use slidercrank_control::model::Params;
use slidercrank_control::observer::ModelTerm;
use slidercrank_sim::closed_loop::presets::{
    build_controller, configure, run_batch, run_scenario, settings_of_kind, ControllerKind,
    ControllerSpec, HybridPreset, Preset, Scenario,
};
use slidercrank_sim::closed_loop::{ClosedLoopConfig, ClosedLoopError};
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

fn scenario(kind: ControllerKind, preset: Preset, t_final: f64) -> Scenario {
    let mut run = ClosedLoopConfig::paper();
    run.t_final = t_final;
    Scenario {
        label: String::new(),
        controller: ControllerSpec::new(kind, preset),
        nominal: Params::paper(),
        run,
    }
}

#[test]
fn names_round_trip() {
    for k in ControllerKind::ALL {
        assert_eq!(ControllerKind::parse(k.name()), Ok(k));
    }
    assert_eq!(Preset::parse("paper"), Ok(Preset::Paper));
    assert_eq!(
        ControllerKind::parse("lqr"),
        Err(ClosedLoopError::Unsupported("controller"))
    );
    assert!(Preset::parse("best").is_err());
}

#[test]
fn every_kind_and_preset_builds() {
    for k in ControllerKind::ALL {
        for p in [Preset::Paper, Preset::Tuned] {
            let spec = ControllerSpec::new(k, p);
            assert!(
                build_controller(&spec, &Params::paper(), None).is_ok(),
                "{k:?} {p:?}"
            );
            assert!(build_controller(&spec, &Params::paper(), Some(10.0)).is_ok());
            // Every advertised override is accepted.
            let mut spec = spec.clone();
            spec.overrides = settings_of_kind(k)
                .iter()
                .map(|i| (i.name.to_string(), 1.0))
                .collect();
            let r = build_controller(&spec, &Params::paper(), None);
            assert!(
                !matches!(r, Err(ClosedLoopError::Unsupported(_))),
                "{k:?}: {:?}",
                r.err()
            );
        }
    }
}

#[test]
fn bad_overrides_are_named() {
    let mut spec = ControllerSpec::new(ControllerKind::Smc, Preset::Tuned);
    spec.overrides = vec![("kv".into(), 1.0)];
    assert_eq!(
        build_controller(&spec, &Params::paper(), None).err(),
        Some(ClosedLoopError::Unsupported("setting"))
    );
    spec.overrides = vec![("kb".into(), -1.0)];
    let e = build_controller(&spec, &Params::paper(), None)
        .err()
        .unwrap();
    // Named as the user spells it, by the schema's range.
    assert_eq!(e, ClosedLoopError::Setting("kb", "must be >= 0"));
    assert_eq!(e.to_string(), "kb must be >= 0");
    spec.overrides = vec![("kb".into(), f64::NAN)];
    assert_eq!(
        build_controller(&spec, &Params::paper(), None).err(),
        Some(ClosedLoopError::Setting("kb", "must be finite"))
    );
    spec.overrides = vec![("observer.wn".into(), 0.0)];
    assert_eq!(
        build_controller(&spec, &Params::paper(), None).err(),
        Some(ClosedLoopError::Setting("wn", "must be > 0"))
    );
    spec.overrides = vec![("observer.gain".into(), 1.0)];
    assert_eq!(
        build_controller(&spec, &Params::paper(), None).err(),
        Some(ClosedLoopError::Unsupported("setting"))
    );
    let mut bad = Params::paper();
    bad.m2 = -1.0;
    assert!(build_controller(
        &ControllerSpec::new(ControllerKind::Pid, Preset::Tuned),
        &bad,
        None
    )
    .is_err());
}

#[test]
fn batch_matches_single_runs_in_order() {
    let scen: Vec<Scenario> = [
        ControllerKind::Smc,
        ControllerKind::ComputedTorqueFull,
        ControllerKind::Pid,
    ]
    .into_iter()
    .map(|k| scenario(k, Preset::Tuned, 1.0))
    .collect();
    let batch = run_batch(&scen);
    for (s, b) in scen.iter().zip(batch) {
        assert_eq!(run_scenario(s).unwrap(), b.unwrap());
    }
}

#[test]
fn tuned_presets_track_the_nominal_plant() {
    let mcfg = MetricsConfig {
        t_start: 2.0,
        t_end: 4.0,
        ..MetricsConfig::default()
    };
    // (kind, bound on RMS e4 in m, bound on max |F1| in N)
    for (k, rms, fmax) in [
        (ControllerKind::Hybrid, 1e-3, 40.0 + 1e-9),
        (ControllerKind::Smc, 5e-3, 40.0 + 1e-9),
        // Every tuned controller carries the same 40 N limit.
        (ControllerKind::ComputedTorque, 2e-2, 40.0 + 1e-9),
        (ControllerKind::ComputedTorqueFull, 1e-5, 40.0 + 1e-9),
        (ControllerKind::Wnn, 1e-3, 40.0 + 1e-9),
        (ControllerKind::Pid, 1e-3, 40.0 + 1e-9),
    ] {
        let run = run_scenario(&scenario(k, Preset::Tuned, 4.0)).unwrap();
        assert!(run.status.is_completed(), "{k:?}: {}", run.status);
        let m = Metrics::of_run(&run, &mcfg);
        assert!(m.rms_e4 < rms, "{k:?}: rms e4 {}", m.rms_e4);
        assert!(m.max_force < fmax, "{k:?}: max F {}", m.max_force);
        assert!(
            m.observer_rms_v_pct < 1.0,
            "{k:?}: observer {}",
            m.observer_rms_v_pct
        );
        assert_eq!(m.faults, 0);
    }
}

#[test]
fn force_limit_reaches_the_controller_and_the_plant() {
    let mut s = scenario(ControllerKind::ComputedTorque, Preset::Tuned, 2.0);
    s.run.force_limit = Some(5.0);
    let run = run_scenario(&s).unwrap();
    assert!(run.signal(|s| s.force).all(|f| f.abs() <= 5.0));
    assert!(run.signal(|s| s.saturated).any(|b| b));
}

/// `None` keeps a tuned preset's own 40 N limit; an infinite limit removes it.
#[test]
fn infinite_force_limit_removes_the_presets_limit() {
    let peak = |limit: Option<f64>| {
        let mut s = scenario(ControllerKind::Smc, Preset::Tuned, 0.5);
        // Start 0.3 rad off the reference: the first samples ask for a large force.
        let (th, om) = slidercrank_sim::plant::default_initial_state(
            &slidercrank_control::model::SliderCrank::new(Params::paper()).unwrap(),
        );
        (s.run.theta0, s.run.omega0) = (Some(th + 0.3), Some(om));
        s.run.force_limit = limit;
        let run = run_scenario(&s).unwrap();
        run.signal(|s| s.force).fold(0.0f64, |m, f| m.max(f.abs()))
    };
    let kept = peak(None);
    let removed = peak(Some(f64::INFINITY));
    assert!((kept - 40.0).abs() < 1e-9, "preset limit: peak {kept}");
    assert!(removed > 41.0, "no limit: peak {removed}");
}

/// The observer's model term and integral gain are reachable by override, and the paper-literal
/// (open-chain) observer closes the tuned loop too; bad codes are named.
#[test]
fn observer_model_term_and_ki_overrides() {
    let nominal = Params::paper();
    let over = |v: &[(&str, f64)]| -> Vec<(String, f64)> {
        v.iter().map(|(k, x)| (k.to_string(), *x)).collect()
    };
    for (code, term) in [
        (0.0, ModelTerm::Constrained),
        (1.0, ModelTerm::Unconstrained),
        (2.0, ModelTerm::None),
    ] {
        let mut spec = ControllerSpec::new(ControllerKind::Hybrid, Preset::Tuned);
        spec.overrides = over(&[("observer.model_term", code), ("observer.ki", 30.0)]);
        let (_, cfg) = configure::<HybridPreset>(&spec, &nominal, None).unwrap();
        assert_eq!(cfg.model_term, term);
        assert_eq!(cfg.ki, [30.0; 4]);
    }
    for bad in [3.0, 0.5, -1.0] {
        let mut spec = ControllerSpec::new(ControllerKind::Hybrid, Preset::Tuned);
        spec.overrides = over(&[("observer.model_term", bad)]);
        let err = configure::<HybridPreset>(&spec, &nominal, None).unwrap_err();
        assert_eq!(
            err,
            ClosedLoopError::Setting("model_term", "is not one of its choices"),
            "{bad}"
        );
    }
    // The paper-literal model term in the tuned hybrid loop: it runs and stays bounded (its
    // open-chain acceleration ignores the linkage's reaction, so the estimate is worse).
    let mut s = scenario(ControllerKind::Hybrid, Preset::Tuned, 3.0);
    // Without the measurement gates: they assume an observer that tracks (its one-sample
    // prediction within 5 mm); this biased one trips them on 550 of 3000 samples (measured),
    // and running on its prediction then costs more than the bias (12.5 mm RMS).
    s.controller.overrides = over(&[("observer.model_term", 1.0), ("observer.gate", 0.0)]);
    let run = run_scenario(&s).unwrap();
    assert!(run.status.is_completed(), "{}", run.status);
    let mcfg = MetricsConfig {
        t_start: 1.0,
        t_end: 3.0,
        ..MetricsConfig::default()
    };
    let m = Metrics::of_run(&run, &mcfg);
    println!(
        "paper-literal model term: RMS e4 {:.3e} m, observer {:.3} %, {} faults",
        m.rms_e4, m.observer_rms_v_pct, m.faults
    );
    // Bounded, not accurate: with the adaptation law's e-modification and no freeze under
    // saturation, the biased velocity estimate keeps the force at the limit 99% of the time
    // and the loop tracks at 4.9 mm RMS (measured; the earlier, freezing law: 0.44 mm). A
    // known regression of the law on this ablation (docs/controllers.md); the bound is the
    // reproduction's "poor tracking" line, 10 mm.
    assert!(
        m.rms_e4.is_finite() && m.rms_e4 < 10e-3 && m.max_force <= 40.0,
        "RMS e4 {}",
        m.rms_e4
    );
    // Measured 20 % (the closed-chain term: below 0.001 %, `tuned_presets_track_...`).
    assert!(
        m.observer_rms_v_pct > 1.0 && m.observer_rms_v_pct < 30.0,
        "observer {} %",
        m.observer_rms_v_pct
    );
}
