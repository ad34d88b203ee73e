//! Prints the closed-loop metrics of every controller kind and preset on the nominal and on
//! the 30%-heavier plant (the reproduction's table, from Rust):
//! `cargo run --release -p slidercrank-sim --example closed_loop_table [t_final] [kinds...]`.

use slidercrank_control::model::Params;
use slidercrank_sim::closed_loop::presets::{
    run_batch, ControllerKind, ControllerSpec, Preset, Scenario,
};
use slidercrank_sim::closed_loop::ClosedLoopConfig;
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let t_final: f64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let kinds: Vec<ControllerKind> = if args.len() > 1 {
        args[1..]
            .iter()
            .filter_map(|s| ControllerKind::parse(s).ok())
            .collect()
    } else {
        ControllerKind::ALL.to_vec()
    };
    // `name=value` arguments are overrides for every controller that has that setting.
    let overrides: Vec<(String, f64)> = args
        .iter()
        .filter_map(|a| {
            let (k, v) = a.split_once('=')?;
            Some((k.to_owned(), v.parse().ok()?))
        })
        .collect();
    let presets: Vec<Preset> = match std::env::var("PRESET").as_deref() {
        Ok("paper") => vec![Preset::Paper],
        Ok("tuned") => vec![Preset::Tuned],
        _ => vec![Preset::Paper, Preset::Tuned],
    };
    let mut scenarios = Vec::new();
    for &preset in &presets {
        for (plant, scale) in [("nominal", 1.0), ("heavy", 1.3)] {
            for &kind in &kinds {
                let mut run = ClosedLoopConfig::paper();
                run.t_final = t_final;
                run.plant_params = Params::paper().scaled_inertia(scale);
                // NOISE=<m>: Gaussian noise on the measured slider position (chattering check).
                if let Some(n) = std::env::var("NOISE").ok().and_then(|v| v.parse().ok()) {
                    run.noise_std[3] = n;
                }
                scenarios.push(Scenario {
                    label: format!("{:<7}{:<8}{}", preset.name(), plant, kind.name()),
                    controller: ControllerSpec {
                        kind,
                        preset,
                        overrides: overrides
                            .iter()
                            .filter(|(k, _)| {
                                k.starts_with("observer.")
                                    || slidercrank_sim::closed_loop::presets::settings_of_kind(kind)
                                        .iter()
                                        .any(|i| i.name == k.as_str())
                            })
                            .cloned()
                            .collect(),
                        network: None,
                    },
                    nominal: Params::paper(),
                    run,
                });
            }
        }
    }
    let start = std::time::Instant::now();
    let results = run_batch(&scenarios);
    let elapsed = start.elapsed();
    let mcfg = MetricsConfig::default();
    println!(
        "{:<36} {:>10} {:>10} {:>9} {:>9} {:>9} {:>8} {:>10} {:>6}  status",
        "preset plant controller",
        "rms_e4mm",
        "max_e4mm",
        "rms_F",
        "max_F",
        "th_rms",
        "obs_%",
        "chat N/s",
        "sat"
    );
    for (s, r) in scenarios.iter().zip(&results) {
        match r {
            Ok(run) => {
                let m = Metrics::of_run(run, &mcfg);
                println!(
                    "{:<36} {:>10.4} {:>10.4} {:>9.3} {:>9.3} {:>9.5} {:>8.4} {:>10.1} {:>6.3}  {}",
                    s.label,
                    m.rms_e4 * 1e3,
                    m.max_e4 * 1e3,
                    m.rms_force,
                    m.max_force,
                    m.rms_theta1,
                    m.observer_rms_v_pct,
                    m.chattering,
                    m.saturation_fraction,
                    run.status
                );
            }
            Err(e) => println!("{:<36} error: {e}", s.label),
        }
    }
    eprintln!("{} runs in {:.3} s", scenarios.len(), elapsed.as_secs_f64());
}
