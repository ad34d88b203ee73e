//! The preset layer: every kind and preset builds, overrides are checked by name, batches
//! run in parallel in order, and the tuned presets close the loop on the nominal plant within
//! bounds (not exact trajectories).

use slidercrank_control::model::Params;
use slidercrank_sim::closed_loop::presets::{
    build_controller, build_observer, override_names, run_batch, run_scenario, ControllerKind,
    ControllerSpec, Preset, Scenario,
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
            spec.overrides = override_names(k)
                .iter()
                .map(|n| (n.to_string(), 1.0))
                .collect();
            let r = build_controller(&spec, &Params::paper(), None);
            assert!(
                !matches!(r, Err(ClosedLoopError::Unsupported(_))),
                "{k:?}: {:?}",
                r.err()
            );
        }
        assert!(build_observer(Preset::Paper, &Params::paper(), &[]).is_ok());
    }
}

#[test]
fn bad_overrides_are_named() {
    let mut spec = ControllerSpec::new(ControllerKind::Smc, Preset::Tuned);
    spec.overrides = vec![("kv".into(), 1.0)];
    assert_eq!(
        build_controller(&spec, &Params::paper(), None).err(),
        Some(ClosedLoopError::Unsupported("override"))
    );
    spec.overrides = vec![("kb".into(), -1.0)];
    let e = build_controller(&spec, &Params::paper(), None)
        .err()
        .unwrap();
    assert_eq!(e.argument(), Some("smc"));
    spec.overrides = vec![("kb".into(), f64::NAN)];
    assert_eq!(
        build_controller(&spec, &Params::paper(), None).err(),
        Some(ClosedLoopError::NonFinite("kb"))
    );
    assert_eq!(
        build_observer(
            Preset::Tuned,
            &Params::paper(),
            &[("observer.gain".into(), 1.0)]
        )
        .err(),
        Some(ClosedLoopError::Unsupported("override"))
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
        (ControllerKind::ComputedTorque, 2e-2, 60.0),
        (ControllerKind::ComputedTorqueFull, 1e-5, 40.0),
        (ControllerKind::Wnn, 1e-3, 60.0),
        (ControllerKind::Pid, 1e-3, 60.0),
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
    assert!(run.force.iter().all(|f| f.abs() <= 5.0));
    assert!(run.saturated.iter().any(|&b| b));
}
