//! The hybrid's network in a scenario: given weights replace the preset's, every supported
//! size builds, the run gives the adapted network back, and sizes that do not fit the input
//! spec are refused with both sizes named.

use slidercrank_control::hybrid::HybridConfig;
use slidercrank_control::model::Params;
use slidercrank_control::srwnn::Srwnn;
use slidercrank_sim::closed_loop::network::{hybrid_input_spec, SrwnnWeights, HYBRID_NODES};
use slidercrank_sim::closed_loop::presets::{
    build_controller, run_scenario, ControllerKind, ControllerSpec, Preset, Scenario,
};
use slidercrank_sim::closed_loop::{ClosedLoopConfig, ClosedLoopError};

fn hybrid(preset: Preset, network: Option<SrwnnWeights>, t_final: f64) -> Scenario {
    let mut run = ClosedLoopConfig::paper();
    run.t_final = t_final;
    let mut controller = ControllerSpec::new(ControllerKind::Hybrid, preset);
    controller.network = network;
    Scenario {
        label: String::new(),
        controller,
        nominal: Params::paper(),
        run,
    }
}

fn preset_network(preset: Preset) -> SrwnnWeights {
    match preset {
        Preset::Paper => SrwnnWeights::of(&Srwnn::<f64, 2, 2>::paper()),
        Preset::Tuned => {
            let c = HybridConfig::<f64, 5, 8>::tuned();
            SrwnnWeights::of(&Srwnn::new(c.weights, c.net).unwrap())
        }
    }
}

#[test]
fn the_preset_network_given_explicitly_runs_bit_for_bit_like_the_default() {
    for preset in [Preset::Paper, Preset::Tuned] {
        let default = run_scenario(&hybrid(preset, None, 1.0)).unwrap();
        let given = run_scenario(&hybrid(preset, Some(preset_network(preset)), 1.0)).unwrap();
        assert_eq!(default, given, "{preset:?}");
        let end = default.final_network.expect("the hybrid has a network");
        assert_eq!(
            (end.n_inputs, end.n_wavelons),
            (
                hybrid_input_spec(preset).1,
                if preset == Preset::Tuned { 8 } else { 2 }
            )
        );
        // Adaptation is on in both presets: the weights moved.
        assert_ne!(end, preset_network(preset));
    }
}

#[test]
fn the_given_weights_are_used() {
    // Output weights and linear part zero: the network adds nothing, so the first force is
    // the SMC part alone, which differs from the tuned network's.
    let mut zero = preset_network(Preset::Tuned);
    let (ni, nw) = (zero.n_inputs, zero.n_wavelons);
    for v in &mut zero.weights[..ni] {
        *v = 0.0;
    }
    let len = zero.weights.len();
    for v in &mut zero.weights[len - nw..] {
        *v = 0.0;
    }
    let mut s = hybrid(Preset::Tuned, Some(zero), 0.05);
    s.controller.overrides = vec![("adapt".into(), 0.0)];
    let run = run_scenario(&s).unwrap();
    assert!(run.samples.iter().all(|x| x.u_nn == 0.0));
    let tuned = run_scenario(&hybrid(Preset::Tuned, None, 0.05)).unwrap();
    assert!(tuned.samples.iter().any(|x| x.u_nn != 0.0));
}

#[test]
fn every_supported_node_count_builds_for_both_input_specs() {
    for preset in [Preset::Paper, Preset::Tuned] {
        let ni = hybrid_input_spec(preset).1;
        for &nw in HYBRID_NODES {
            let net = SrwnnWeights {
                n_inputs: ni,
                n_wavelons: nw,
                config: Default::default(),
                weights: vec![0.5; ni + 3 * ni * nw + nw],
                normalization: None,
            };
            let mut spec = ControllerSpec::new(ControllerKind::Hybrid, preset);
            spec.network = Some(net.clone());
            let ctrl = build_controller(&spec, &Params::paper(), None)
                .unwrap_or_else(|e| panic!("{preset:?} {nw}: {e}"));
            // The network it reports is the one it was given, with the normalization it runs
            // with (the preset's input spec and output scale).
            let mut got = ctrl.network().expect("a hybrid has a network");
            assert!(got.normalization.take().is_some(), "{preset:?} {nw}");
            assert_eq!(got, net, "{preset:?} {nw}");
        }
    }
}

#[test]
fn a_network_that_does_not_fit_is_refused_naming_both_sizes() {
    let e = run_scenario(&hybrid(
        Preset::Tuned,
        Some(preset_network(Preset::Paper)),
        0.1,
    ))
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "network has 2 inputs and 2 nodes, the hybrid's input spec 'extended' (preset 'tuned') \
         needs 5 inputs"
    );
    let odd = SrwnnWeights {
        n_inputs: 2,
        n_wavelons: 7,
        config: Default::default(),
        weights: vec![0.5; 2 + 3 * 2 * 7 + 7],
        normalization: None,
    };
    let e = run_scenario(&hybrid(Preset::Paper, Some(odd), 0.1)).unwrap_err();
    assert!(matches!(
        e,
        ClosedLoopError::NetworkNodes { n_wavelons: 7, .. }
    ));
    assert!(e
        .to_string()
        .ends_with("supports 1, 2, 3, 4, 5, 6, 8, 10, 12 or 16 nodes"));
    // Only the hybrid takes a network.
    let mut spec = ControllerSpec::new(ControllerKind::Pid, Preset::Tuned);
    spec.network = Some(preset_network(Preset::Tuned));
    assert_eq!(
        build_controller(&spec, &Params::paper(), None).err(),
        Some(ClosedLoopError::Setting(
            "network",
            "is a setting of the hybrid controller only"
        ))
    );
}

#[test]
fn controllers_without_an_srwnn_give_none() {
    for kind in ControllerKind::ALL {
        let mut run = ClosedLoopConfig::paper();
        run.t_final = 0.1;
        let s = Scenario {
            label: String::new(),
            controller: ControllerSpec::new(kind, Preset::Tuned),
            nominal: Params::paper(),
            run,
        };
        let r = run_scenario(&s).unwrap();
        assert_eq!(
            r.final_network.is_some(),
            kind == ControllerKind::Hybrid,
            "{kind:?}"
        );
    }
}

#[test]
fn a_network_with_its_own_normalization_runs_with_it() {
    use slidercrank_control::hybrid::normalization::Normalization;
    use slidercrank_control::srwnn::v1_normalization;
    use slidercrank_sim::closed_loop::network::NetworkNormalization;
    // The v1 normalization of five inputs is the tuned preset's: bit for bit the default.
    let mut same = preset_network(Preset::Tuned);
    same.normalization = Some(NetworkNormalization::of(
        &v1_normalization::<f64, 5>().unwrap(),
    ));
    let default = run_scenario(&hybrid(Preset::Tuned, None, 0.2)).unwrap();
    let given = run_scenario(&hybrid(Preset::Tuned, Some(same.clone()), 0.2)).unwrap();
    assert_eq!(default, given);
    // Twice the output scale (adaptation off): twice the network's force at every step.
    let mut double = same.clone();
    let mut n: Normalization<f64, 5> = v1_normalization().unwrap();
    n.output_scale *= 2.0;
    double.normalization = Some(NetworkNormalization::of(&n));
    let off = |net: SrwnnWeights| {
        let mut s = hybrid(Preset::Tuned, Some(net), 0.01);
        s.controller.overrides = vec![("adapt".into(), 0.0)];
        run_scenario(&s).unwrap()
    };
    let (a, b) = (off(same), off(double));
    // The first sample sees the same state in both runs.
    assert!(a.samples[0].u_nn != 0.0);
    assert_eq!(b.samples[0].u_nn, 2.0 * a.samples[0].u_nn);
    // A normalization that does not fit is refused, naming it.
    let mut bad = preset_network(Preset::Tuned);
    let mut n = NetworkNormalization::of(&v1_normalization::<f64, 5>().unwrap());
    n.scale[1] = 0.0;
    bad.normalization = Some(n);
    let e = run_scenario(&hybrid(Preset::Tuned, Some(bad), 0.1)).unwrap_err();
    assert!(e.to_string().contains("network normalization"), "{e}");
}
