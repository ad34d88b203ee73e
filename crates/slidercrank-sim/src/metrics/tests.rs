use super::*;

fn times(n: usize, dt: f64) -> Vec<f64> {
    (0..n).map(|k| k as f64 * dt).collect()
}

#[test]
fn rms_max_of_known_signals() {
    assert!((rms([3.0, -4.0]) - (12.5f64).sqrt()).abs() < 1e-15);
    assert!(rms(std::iter::empty()).is_nan());
    assert_eq!(max_abs([1.0, -7.0, 2.0]), 7.0);
    assert!(max_abs([1.0, f64::NAN, 2.0]).is_nan());
    assert!(max_abs(std::iter::empty()).is_nan());
}

#[test]
fn total_variation_of_square_wave_and_ramp() {
    // A +-1 square wave switching every sample: TV = 2 per sample.
    let t = times(101, 0.01);
    let x: Vec<f64> = (0..101)
        .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    assert!((total_variation_rate(&t, &x) - 200.0).abs() < 1e-9);
    // A monotone ramp of slope 3: TV rate = 3.
    let r: Vec<f64> = t.iter().map(|&t| 3.0 * t).collect();
    assert!((total_variation_rate(&t, &r) - 3.0).abs() < 1e-12);
    assert!(total_variation_rate(&t[..1], &r[..1]).is_nan());
}

#[test]
fn window_selects_only_the_evaluation_interval() {
    let dt = 1e-3;
    let t = times(10_001, dt);
    // e4 is huge before 2.5 s and a known sine after.
    let e4: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < 2.5 - 1e-12 {
                1.0
            } else {
                2e-4 * (2.5133 * t).sin()
            }
        })
        .collect();
    let force: Vec<f64> = t
        .iter()
        .map(|&t| if t < 2.5 - 1e-12 { 1e3 } else { -5.0 })
        .collect();
    let th: Vec<f64> = t.iter().map(|&t| -2.0 * t).collect();
    let th_d: Vec<f64> = th.iter().map(|v| v + 0.01).collect();
    let v: Vec<f64> = t.iter().map(|&t| (2.0 * t).cos()).collect();
    // Observer: wrong by 1 m/s before 0.5 s, then by a constant 0.0075 m/s.
    let v_hat: Vec<f64> = t
        .iter()
        .zip(&v)
        .map(|(&t, &v)| if t < 0.5 - 1e-12 { v + 1.0 } else { v + 0.0075 })
        .collect();
    let sat: Vec<bool> = (0..t.len()).map(|k| k % 4 == 0).collect();
    let fault: Vec<u8> = (0..t.len())
        .map(|k| u8::from(k == 3 || k == 9000))
        .collect();
    let s = Signals {
        t: &t,
        e4: &e4,
        force: &force,
        theta1: &th,
        theta1_d: &th_d,
        slider_v: &v,
        slider_v_hat: &v_hat,
        saturated: &sat,
        fault: &fault,
    };
    let m = Metrics::from_signals(&s, &MetricsConfig::default());
    assert_eq!(m.samples, 7501);
    // The sine covers 7.5 s = ~3 periods: RMS ~ amplitude / sqrt 2.
    assert!((m.rms_e4 - 2e-4 / 2f64.sqrt()).abs() < 3e-6, "{}", m.rms_e4);
    assert!(m.max_e4 <= 2e-4 && m.max_e4 > 1.99e-4);
    assert!((m.rms_force - 5.0).abs() < 1e-12);
    assert!((m.max_force - 5.0).abs() < 1e-12);
    assert!((m.rms_theta1 - 0.01).abs() < 1e-12);
    assert!((m.max_theta1 - 0.01).abs() < 1e-12);
    assert!((m.observer_rms_v - 0.0075).abs() < 1e-12);
    let pct = 100.0 * 0.0075 / (0.3 * 2.5133);
    assert!((m.observer_rms_v_pct - pct).abs() < 1e-9);
    // Constant force in the window: no chattering (the jump at 2.5 s is outside).
    assert!(m.chattering.abs() < 1e-12);
    assert!((m.saturation_fraction - 1876.0 / 7501.0).abs() < 1e-12);
    assert_eq!(m.faults, 2);
}

#[test]
fn short_run_and_empty_window() {
    let t = times(2001, 1e-3); // ends at 2 s, before the window
    let z = vec![0.0; t.len()];
    let s = Signals {
        t: &t,
        e4: &z,
        force: &z,
        theta1: &z,
        theta1_d: &z,
        slider_v: &z,
        slider_v_hat: &z,
        saturated: &[],
        fault: &[],
    };
    let m = Metrics::from_signals(&s, &MetricsConfig::default());
    assert_eq!(m.samples, 0);
    assert!(m.rms_e4.is_nan() && m.max_force.is_nan() && m.saturation_fraction.is_nan());
    assert_eq!(m.observer_rms_v, 0.0);
    let cfg = MetricsConfig {
        t_start: 1.0,
        t_end: 10.0,
        ..MetricsConfig::default()
    };
    assert_eq!(Metrics::from_signals(&s, &cfg).samples, 1001);
}
