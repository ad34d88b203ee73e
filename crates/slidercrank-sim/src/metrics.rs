//! Performance measures of a closed-loop run (see `docs/closed-loop.md`).
//!
//! Over the evaluation window (default `t in [2.5, 10] s`, after the start-up transient):
//! RMS and max |e4| (slider tracking error), RMS and max |F1|, RMS and max crank-angle error
//! against the kinematic reference `theta1_d(a_d)`, a chattering measure (total variation of F1
//! per second), the fraction of saturated samples and the number of faulted samples. The
//! observer's RMS slider-velocity error is taken over its own window (default: after the first
//! 0.5 s, to the end), also as a percentage of the peak slider reference speed
//! (`0.3 * 2.5133 m/s` for the paper's reference).
//!
//! ```
//! use slidercrank_sim::metrics::{Metrics, MetricsConfig, Signals};
//! let t: Vec<f64> = (0..1001).map(|k| k as f64 * 0.01).collect();
//! let e4: Vec<f64> = t.iter().map(|&t| 1e-3 * (6.0 * t).sin()).collect();
//! let zero = vec![0.0; t.len()];
//! let s = Signals { t: &t, e4: &e4, force: &zero, theta1: &zero, theta1_d: &zero,
//!                   slider_v: &zero, slider_v_hat: &zero, saturated: &[], fault: &[] };
//! let m = Metrics::from_signals(&s, &MetricsConfig::default());
//! assert!((m.rms_e4 - 1e-3 / 2f64.sqrt()).abs() < 2e-5);
//! ```

use crate::closed_loop::ClosedLoopRun;

/// Where the measures are taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsConfig {
    /// Start of the evaluation window, s.
    pub t_start: f64,
    /// End of the evaluation window, s (inclusive; runs shorter than this end earlier).
    pub t_end: f64,
    /// The observer's error is measured for `t >= observer_after`, s (to the end of the run).
    pub observer_after: f64,
    /// Peak slider reference speed, m/s (the percentage's base).
    pub peak_speed: f64,
}

impl MetricsConfig {
    /// The default window of a run of `t_final` seconds: `[min(2.5, t_final / 4), t_final]`.
    /// The paper's 10 s run gets `[2.5, 10]`, a short run keeps its last three quarters (never
    /// an empty window), a long run is measured from 2.5 s to its end (never most of it
    /// ignored). Observer after `min(0.5, t_final / 20)` s.
    pub fn for_run(t_final: f64, peak_speed: f64) -> Self {
        MetricsConfig {
            t_start: (0.25 * t_final).min(2.5),
            t_end: t_final,
            observer_after: (0.05 * t_final).min(0.5),
            peak_speed,
        }
    }
}

impl Default for MetricsConfig {
    /// The reproduction's window `[2.5, 10] s`, observer after 0.5 s, peak speed `0.3 * 2.5133 m/s`.
    fn default() -> Self {
        MetricsConfig {
            t_start: 2.5,
            t_end: 10.0,
            observer_after: 0.5,
            peak_speed: 0.3 * 2.5133,
        }
    }
}

/// The measures of one run (SI units). A measure over an empty window is NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// Samples in the evaluation window.
    pub samples: usize,
    /// RMS of e4 = a_d - a, m.
    pub rms_e4: f64,
    /// Max |e4|, m.
    pub max_e4: f64,
    /// RMS of F1, N.
    pub rms_force: f64,
    /// Max |F1|, N.
    pub max_force: f64,
    /// RMS of theta1_d - theta1, rad.
    pub rms_theta1: f64,
    /// Max |theta1_d - theta1|, rad.
    pub max_theta1: f64,
    /// RMS of the observer's slider-velocity error (after `observer_after`), m/s.
    pub observer_rms_v: f64,
    /// The same as a percentage of the peak slider reference speed, %.
    pub observer_rms_v_pct: f64,
    /// Total variation of F1 per second over the window, N/s.
    pub chattering: f64,
    /// Fraction of samples in the window where a force limit clipped the output.
    pub saturation_fraction: f64,
    /// Samples (whole run) with a controller fault.
    pub faults: usize,
    /// The longest stretch of consecutive samples in fault (whole run), s.
    pub longest_fault: f64,
    /// Samples (whole run) whose measurement an injected sensor fault corrupted.
    pub sensor_faults: usize,
    /// Time from the last sample with an injected sensor fault until `|e4|` stays below twice
    /// its largest value between 0.5 s and the first such sample, s (NaN without sensor faults;
    /// the rest of the run if it never does).
    pub recovery: f64,
}

/// The signals the measures need, as slices of equal length (sample times `t` ascending).
/// `saturated` and `fault` may be empty (counted as never).
#[derive(Clone, Copy, Debug)]
pub struct Signals<'a> {
    /// Sample times, s.
    pub t: &'a [f64],
    /// Slider tracking error, m.
    pub e4: &'a [f64],
    /// Applied force, N.
    pub force: &'a [f64],
    /// Crank angle, rad.
    pub theta1: &'a [f64],
    /// Crank-angle reference, rad.
    pub theta1_d: &'a [f64],
    /// True slider velocity, m/s.
    pub slider_v: &'a [f64],
    /// Estimated slider velocity, m/s.
    pub slider_v_hat: &'a [f64],
    /// Saturation flags.
    pub saturated: &'a [bool],
    /// Fault codes (non-zero: fault).
    pub fault: &'a [u8],
}

/// RMS of the values (NaN for none).
pub fn rms(x: impl IntoIterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in x {
        s += v * v;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// Max of |x| (NaN for none; NaN values propagate).
pub fn max_abs(x: impl IntoIterator<Item = f64>) -> f64 {
    let mut m: Option<f64> = None;
    for v in x {
        let a = v.abs();
        m = Some(match m {
            None => a,
            Some(p) if a.is_nan() || p.is_nan() => f64::NAN,
            Some(p) => p.max(a),
        });
    }
    m.unwrap_or(f64::NAN)
}

/// Total variation per unit time: `sum |x_k - x_{k-1}| / (t_last - t_first)` (NaN for fewer
/// than two samples).
pub fn total_variation_rate(t: &[f64], x: &[f64]) -> f64 {
    let n = t.len().min(x.len());
    if n < 2 {
        return f64::NAN;
    }
    let tv: f64 = x[..n].windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    let span = t[n - 1] - t[0];
    if span > 0.0 {
        tv / span
    } else {
        f64::NAN
    }
}

/// Index range `[lo, hi)` of the ascending `t` with `t0 <= t <= t1` (a small tolerance
/// absorbs the round-off of `k dt`).
fn window(t: &[f64], t0: f64, t1: f64) -> (usize, usize) {
    let tol = 1e-9 * (1.0 + t0.abs().max(if t1.is_finite() { t1.abs() } else { 0.0 }));
    let lo = t.partition_point(|&v| v < t0 - tol);
    let hi = t.partition_point(|&v| v <= t1 + tol).max(lo);
    (lo, hi)
}

impl Metrics {
    /// The measures of hand-made or recorded signals.
    pub fn from_signals(s: &Signals<'_>, cfg: &MetricsConfig) -> Metrics {
        let (lo, hi) = window(s.t, cfg.t_start, cfg.t_end);
        let w = lo..hi;
        let samples = hi - lo;
        let th_err = || {
            s.theta1_d[w.clone()]
                .iter()
                .zip(&s.theta1[w.clone()])
                .map(|(d, a)| d - a)
        };
        let (olo, ohi) = window(s.t, cfg.observer_after, f64::INFINITY);
        let observer_rms_v = rms(s.slider_v_hat[olo..ohi]
            .iter()
            .zip(&s.slider_v[olo..ohi])
            .map(|(h, v)| h - v));
        let saturation_fraction = if samples == 0 {
            f64::NAN
        } else if s.saturated.is_empty() {
            0.0
        } else {
            s.saturated[w.clone()].iter().filter(|&&b| b).count() as f64 / samples as f64
        };
        Metrics {
            samples,
            rms_e4: rms(s.e4[w.clone()].iter().copied()),
            max_e4: max_abs(s.e4[w.clone()].iter().copied()),
            rms_force: rms(s.force[w.clone()].iter().copied()),
            max_force: max_abs(s.force[w.clone()].iter().copied()),
            rms_theta1: rms(th_err()),
            max_theta1: max_abs(th_err()),
            observer_rms_v,
            observer_rms_v_pct: 100.0 * observer_rms_v / cfg.peak_speed,
            chattering: total_variation_rate(&s.t[w.clone()], &s.force[w.clone()]),
            saturation_fraction,
            faults: s.fault.iter().filter(|&&f| f != 0).count(),
            longest_fault: 0.0,
            sensor_faults: 0,
            recovery: f64::NAN,
        }
    }

    /// The measures of a closed-loop run.
    pub fn of_run(run: &ClosedLoopRun, cfg: &MetricsConfig) -> Metrics {
        // The signals as columns (the run stores whole samples).
        let col =
            |f: fn(&crate::closed_loop::Sample) -> f64| -> Vec<f64> { run.signal(f).collect() };
        let saturated: Vec<bool> = run.signal(|s| s.saturated).collect();
        let fault: Vec<u8> = run.signal(|s| s.fault).collect();
        let mut m = Metrics::from_signals(
            &Signals {
                t: &col(|s| s.t),
                e4: &col(|s| s.e4),
                force: &col(|s| s.force),
                theta1: &col(|s| s.q[0]),
                theta1_d: &col(|s| s.theta1_d),
                slider_v: &col(|s| s.qd[3]),
                slider_v_hat: &col(|s| s.qd_hat[3]),
                saturated: &saturated,
                fault: &fault,
            },
            cfg,
        );
        let (mut longest, mut now) = (0usize, 0usize);
        for &f in &fault {
            now = if f != 0 { now + 1 } else { 0 };
            longest = longest.max(now);
        }
        m.longest_fault = longest as f64 * run.dt;
        let flagged = || run.samples.iter().filter(|s| s.sensor_fault);
        m.sensor_faults = flagged().count();
        if let (Some(first), Some(last)) = (flagged().next(), flagged().next_back()) {
            let before = run
                .samples
                .iter()
                .filter(|s| s.t >= 0.5 && s.t < first.t)
                .fold(0.0f64, |a, s| a.max(s.e4.abs()));
            let bad_until = run
                .samples
                .iter()
                .filter(|s| s.t > last.t && s.e4.abs() >= 2.0 * before)
                .map(|s| s.t)
                .fold(last.t, f64::max);
            m.recovery = bad_until - last.t;
        }
        m
    }

    /// Names and values, in a fixed order (for tables and the Python dict).
    pub fn fields(&self) -> [(&'static str, f64); 15] {
        [
            ("samples", self.samples as f64),
            ("rms_e4", self.rms_e4),
            ("max_e4", self.max_e4),
            ("rms_force", self.rms_force),
            ("max_force", self.max_force),
            ("rms_theta1", self.rms_theta1),
            ("max_theta1", self.max_theta1),
            ("observer_rms_v", self.observer_rms_v),
            ("observer_rms_v_pct", self.observer_rms_v_pct),
            ("chattering", self.chattering),
            ("saturation_fraction", self.saturation_fraction),
            ("faults", self.faults as f64),
            ("longest_fault", self.longest_fault),
            ("sensor_faults", self.sensor_faults as f64),
            ("recovery", self.recovery),
        ]
    }
}

#[cfg(test)]
mod tests;
