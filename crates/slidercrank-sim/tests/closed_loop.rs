//! The closed-loop runner with controllers and an observer defined here (independent of the
//! controllers of `slidercrank-control`): timing of the zero-order hold, measurement noise and
//! quantization, force limit, fault handling, divergence, preallocation and model mismatch.

use nalgebra::Vector4;
use slidercrank_control::control::{ControlOutput, Controller, Fault, Measurement};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::{Observer, ObserverConfig, VelocityProjection};
use slidercrank_control::reference::{Reference, ReferenceSample};
use slidercrank_sim::closed_loop::{
    run_closed_loop, ClosedLoopConfig, ClosedLoopError, Divergence, RunStatus, Unobserved,
    VelocitySource,
};
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

/// Slider PD with a model-based feed-forward along the reference on a nominal model: the
/// crank-angle inverse dynamics `F = (J alpha + J'/2 omega^2) / a'` where `a'` is not tiny.
struct PdFf {
    model: Option<SliderCrank<f64>>,
    kp: f64,
    kd: f64,
    seen: Vec<(Measurement<f64>, f64)>,
}

impl PdFf {
    fn new(model: Option<SliderCrank<f64>>) -> Self {
        PdFf {
            model,
            kp: 2500.0,
            kd: 100.0,
            seen: Vec::new(),
        }
    }
}

impl Controller<f64> for PdFf {
    fn update(
        &mut self,
        m: &Measurement<f64>,
        r: &ReferenceSample<f64>,
        _dt: f64,
    ) -> ControlOutput<f64> {
        self.seen.push((*m, r.t));
        let e = r.a - m.q[3];
        let de = r.da - m.qd[3];
        let fb = self.kp * e + self.kd * de;
        let ff = match &self.model {
            Some(model) => {
                let red = model.reduced(r.theta1);
                let tau = red.j * r.alpha1 + 0.5 * red.dj * r.omega1 * r.omega1 + red.dv;
                if red.da.abs() > 0.02 {
                    tau / red.da
                } else {
                    0.0
                }
            }
            None => 0.0,
        };
        ControlOutput {
            force: fb + ff,
            u_smc: fb,
            u_nn: ff,
            e4: e,
            ..Default::default()
        }
    }

    fn reset(&mut self) {
        self.seen.clear();
    }
}

/// Outputs a constant (possibly non-finite) force.
struct Constant(f64);

impl Controller<f64> for Constant {
    fn update(
        &mut self,
        _m: &Measurement<f64>,
        _r: &ReferenceSample<f64>,
        _dt: f64,
    ) -> ControlOutput<f64> {
        ControlOutput {
            force: self.0,
            fault: if self.0.is_finite() {
                Fault::None
            } else {
                Fault::NonFiniteOutput
            },
            ..Default::default()
        }
    }

    fn reset(&mut self) {}
}

impl slidercrank_sim::closed_loop::NetworkOf for PdFf {}

fn short(t_final: f64) -> ClosedLoopConfig {
    let mut c = ClosedLoopConfig::paper();
    c.t_final = t_final;
    c.velocity = VelocitySource::True;
    c
}

#[test]
fn records_every_sample_preallocated() {
    let cfg = short(2.0);
    let run = run_closed_loop(&mut Unobserved(&mut PdFf::new(None)), &cfg).unwrap();
    assert_eq!(run.status, RunStatus::Completed);
    assert_eq!(run.len(), 2000);
    // One allocation per array: the capacity is exactly the number of steps.
    assert_eq!(run.samples.capacity(), 2000);
    for (k, t) in run.signal(|s| s.t).enumerate() {
        assert!((t - k as f64 * 1e-3).abs() < 1e-12);
    }
    // The first sample is the reference-consistent initial state: zero error.
    assert!(run.samples[0].e4.abs() < 1e-12);
    assert!((run.samples[0].q[3] - 0.3).abs() < 1e-12);
    // e4 recorded is the true error a_d - a.
    for k in 0..run.len() {
        let s = &run.samples[k];
        assert!((s.e4 - (s.a_d - s.q[3])).abs() < 1e-15);
    }
}

#[test]
fn feed_forward_on_the_true_model_tracks_better_than_pd_alone() {
    let cfg = short(5.0);
    let mcfg = MetricsConfig {
        t_start: 2.5,
        t_end: 5.0,
        ..MetricsConfig::default()
    };
    let pd = run_closed_loop(&mut Unobserved(&mut PdFf::new(None)), &cfg).unwrap();
    let ff = run_closed_loop(
        &mut Unobserved(&mut PdFf::new(Some(SliderCrank::paper()))),
        &cfg,
    )
    .unwrap();
    let (mp, mf) = (Metrics::of_run(&pd, &mcfg), Metrics::of_run(&ff, &mcfg));
    assert!(mp.rms_e4.is_finite() && mf.rms_e4.is_finite());
    assert!(mp.rms_e4 < 0.02, "PD rms e4 {}", mp.rms_e4);
    assert!(
        mf.rms_e4 < 0.5 * mp.rms_e4,
        "{} vs {}",
        mf.rms_e4,
        mp.rms_e4
    );
    // Model mismatch: the same controller on a 30% heavier plant tracks worse.
    let mut heavy = cfg;
    heavy.plant_params = Params::paper().scaled_inertia(1.3);
    let fh = run_closed_loop(
        &mut Unobserved(&mut PdFf::new(Some(SliderCrank::paper()))),
        &heavy,
    )
    .unwrap();
    let mh = Metrics::of_run(&fh, &mcfg);
    assert!(
        mh.rms_e4 > 1.2 * mf.rms_e4,
        "{} vs {}",
        mh.rms_e4,
        mf.rms_e4
    );
}

#[test]
fn zero_order_hold_timing_and_observer_wiring() {
    let mut cfg = short(0.5);
    cfg.velocity = VelocitySource::Observer;
    cfg.observer_qd0 = [1.0, 2.0, 3.0, 4.0];
    // No projection, so the configured first estimate reaches the controller as it is.
    let mut ocfg = ObserverConfig::<f64>::tuned();
    ocfg.projection = VelocityProjection::None;
    let mut oc = ObservedController::new(ocfg, PdFf::new(None)).unwrap();
    let run = run_closed_loop(&mut oc, &cfg).unwrap();
    // The first velocity estimate is the configured one and reaches the controller.
    assert_eq!(run.samples[0].qd_hat, [1.0, 2.0, 3.0, 4.0]);
    let seen = &oc.controller().seen;
    assert_eq!(seen[0].0.qd, Vector4::new(1.0, 2.0, 3.0, 4.0));
    // The observer at sample k sees q_meas[k] and the force held over [t_{k-1}, t_k]: an
    // observer fed exactly that reproduces every recorded estimate bit for bit.
    let mut obs = Observer::new(ocfg).unwrap();
    obs.reset(
        &Vector4::from(run.samples[0].q_meas),
        &Vector4::from(cfg.observer_qd0),
    )
    .unwrap();
    let mut held = 0.0;
    for (k, s) in run.samples.iter().enumerate() {
        let est = obs.update(&Vector4::from(s.q_meas), held, 1e-3);
        assert_eq!(<[f64; 4]>::from(est.qd_hat), s.qd_hat, "k = {k}");
        // ... and reach the controller, with the sample's time.
        assert_eq!(seen[k].0.qd, est.qd_hat);
        assert_eq!(seen[k].1, s.t);
        held = s.force;
    }
    // The force at t_k changes the state only after t_k: the state at t_1 depends on F_0 only.
    let mut c2 = short(0.002);
    c2.velocity = VelocitySource::True;
    let a = run_closed_loop(&mut Unobserved(&mut Constant(5.0)), &c2).unwrap();
    let b = run_closed_loop(&mut Unobserved(&mut Constant(-5.0)), &c2).unwrap();
    assert_eq!(a.samples[0].q, b.samples[0].q);
    assert!(a.samples[1].q[3] != b.samples[1].q[3]);
}

#[test]
fn observer_required_unless_true_velocities() {
    let mut cfg = short(0.1);
    cfg.velocity = VelocitySource::Observer;
    let e = run_closed_loop(&mut Unobserved(&mut Constant(0.0)), &cfg).unwrap_err();
    assert_eq!(e, ClosedLoopError::Unsupported("observer"));
    assert_eq!(e.argument(), Some("observer"));
}

#[test]
fn noise_is_seeded_and_has_the_requested_spread() {
    let mut cfg = short(2.0);
    cfg.noise_std = [1e-3, 0.0, 0.0, 1e-4];
    cfg.seed = 11;
    let r1 = run_closed_loop(&mut Unobserved(&mut PdFf::new(None)), &cfg).unwrap();
    let r2 = run_closed_loop(&mut Unobserved(&mut PdFf::new(None)), &cfg).unwrap();
    assert_eq!(r1, r2, "same seed, same run");
    cfg.seed = 12;
    let r3 = run_closed_loop(&mut Unobserved(&mut PdFf::new(None)), &cfg).unwrap();
    assert!(r1.signal(|s| s.force).ne(r3.signal(|s| s.force)));
    let n = r1.len() as f64;
    let sd = |i: usize| {
        let s: f64 = r1.signal(|s| (s.q_meas[i] - s.q[i]).powi(2)).sum();
        (s / n).sqrt()
    };
    assert!((sd(0) / 1e-3 - 1.0).abs() < 0.06, "{}", sd(0));
    assert_eq!(sd(1), 0.0);
    assert!((sd(3) / 1e-4 - 1.0).abs() < 0.06, "{}", sd(3));
}

#[test]
fn encoder_quantization() {
    let mut cfg = short(0.5);
    cfg.quant_m = 1e-5;
    cfg.quant_rad = 2.0 * std::f64::consts::PI / 4096.0;
    let run = run_closed_loop(&mut Unobserved(&mut PdFf::new(None)), &cfg).unwrap();
    for (m, q) in run.signal(|s| (s.q_meas, s.q)) {
        let a = m[3] / 1e-5;
        assert!((a - a.round()).abs() < 1e-6);
        assert!((m[3] - q[3]).abs() <= 0.5e-5 + 1e-12);
        let th = m[0] / cfg.quant_rad;
        assert!((th - th.round()).abs() < 1e-6);
        assert!((m[0] - q[0]).abs() <= 0.5 * cfg.quant_rad + 1e-12);
    }
}

#[test]
fn force_limit_clips_and_flags() {
    let mut cfg = short(0.3);
    cfg.force_limit = Some(10.0);
    let run = run_closed_loop(&mut Unobserved(&mut Constant(1000.0)), &cfg).unwrap();
    assert!(run.signal(|s| s.force).all(|f| f == 10.0));
    assert!(run.signal(|s| s.saturated).all(|b| b));
    let m = Metrics::of_run(
        &run,
        &MetricsConfig {
            t_start: 0.0,
            ..MetricsConfig::default()
        },
    );
    assert_eq!(m.saturation_fraction, 1.0);
    assert_eq!(m.max_force, 10.0);
}

#[test]
fn non_finite_controller_output_is_held_and_flagged() {
    let cfg = short(0.2);
    let run = run_closed_loop(&mut Unobserved(&mut Constant(f64::NAN)), &cfg).unwrap();
    assert!(run.status.is_completed());
    assert!(run.signal(|s| s.force).all(|f| f == 0.0));
    assert!(run.signal(|s| s.fault).all(|f| f == 2));
    assert!(run.samples.iter().flat_map(|s| s.q).all(|v| v.is_finite()));
}

#[test]
fn divergence_stops_the_run_and_says_so() {
    // A positive-feedback PD pushes the slider away from its reference.
    let mut bad = PdFf::new(None);
    bad.kp = -5000.0;
    bad.kd = -50.0;
    let mut cfg = short(10.0);
    cfg.divergence_bound = 0.05;
    let run = run_closed_loop(&mut Unobserved(&mut bad), &cfg).unwrap();
    match run.status {
        RunStatus::Diverged { t, why } => {
            assert!(t < 10.0);
            assert_eq!(run.len(), (t / 1e-3).round() as usize + 1);
            let e4 = run.samples.last().unwrap().e4;
            assert!(e4.abs() > 0.05);
            assert_eq!(why, Divergence::TrackingError { e4, bound: 0.05 });
            assert!(run.status.to_string().contains("divergence_bound = 0.05 m"));
        }
        other => panic!("expected divergence, got {other}"),
    }
}

#[test]
fn bad_settings_are_rejected_by_name() {
    let mut cfg = short(1.0);
    cfg.plant_params.m1 = -1.0;
    let e = run_closed_loop(&mut Unobserved(&mut Constant(0.0)), &cfg).unwrap_err();
    assert_eq!(e.argument(), Some("m1"));
    let mut cfg = short(1.0);
    cfg.theta0 = Some(f64::NAN);
    let e = run_closed_loop(&mut Unobserved(&mut Constant(0.0)), &cfg).unwrap_err();
    assert_eq!(e.argument(), Some("theta0"));
}

#[test]
fn dyn_controller_works() {
    let cfg = short(0.1);
    let mut c: Box<dyn Controller<f64> + Send> = Box::new(PdFf::new(None));
    let run = run_closed_loop(&mut Unobserved(c.as_mut()), &cfg).unwrap();
    assert_eq!(run.len(), 100);
}

/// Records the crank reference it is given and applies a small constant force.
struct RefSpy(Vec<f64>);

impl Controller<f64> for RefSpy {
    fn update(
        &mut self,
        _m: &Measurement<f64>,
        r: &ReferenceSample<f64>,
        _dt: f64,
    ) -> ControlOutput<f64> {
        self.0.push(r.theta1);
        ControlOutput {
            force: 1.0,
            u_smc: 1.0,
            ..Default::default()
        }
    }
    fn reset(&mut self) {
        self.0.clear();
    }
}

/// The controller's crank reference comes from its nominal geometry, the recorded
/// `theta1_d` from the plant's: with a longer true rod they differ by the geometry alone.
#[test]
fn crank_reference_from_the_nominal_geometry() {
    let nominal = Params::paper();
    let mut cfg = short(0.5);
    cfg.divergence_bound = 10.0;
    cfg.plant_params = Params {
        l2: nominal.l2 * 1.1,
        ..nominal
    };
    cfg.reference_params = Some(nominal);
    let mut spy = RefSpy(Vec::new());
    let run = run_closed_loop(&mut Unobserved(&mut spy), &cfg).unwrap();
    assert_eq!(spy.0.len(), run.len());
    let (m_nom, m_true) = (
        SliderCrank::new(nominal).unwrap(),
        SliderCrank::new(cfg.plant_params).unwrap(),
    );
    let mut largest_gap: f64 = 0.0;
    for (k, (&given, s)) in spy.0.iter().zip(&run.samples).enumerate() {
        let (t, recorded) = (s.t, s.theta1_d);
        let a_d = cfg.reference.slider(t).0;
        // Each one puts its own mechanism's slider at a_d.
        assert!(
            (m_nom.kinematics(given).q[3] - a_d).abs() < 1e-12,
            "k = {k}"
        );
        assert!(
            (m_true.kinematics(recorded).q[3] - a_d).abs() < 1e-12,
            "k = {k}"
        );
        largest_gap = largest_gap.max((given - recorded).abs());
    }
    assert!(
        largest_gap > 1e-2,
        "the geometries should differ: {largest_gap}"
    );

    // Without reference_params (or with the plant's own) both are the plant's.
    cfg.reference_params = None;
    let run = run_closed_loop(&mut Unobserved(&mut spy), &cfg).unwrap();
    assert_eq!(spy.0, run.signal(|s| s.theta1_d).collect::<Vec<_>>());
}

/// Commands 1 N, 2 N, 3 N, ... (one more each sample).
struct Counter(f64);

impl Controller<f64> for Counter {
    fn update(
        &mut self,
        _m: &Measurement<f64>,
        _r: &ReferenceSample<f64>,
        _dt: f64,
    ) -> ControlOutput<f64> {
        self.0 += 1.0;
        ControlOutput {
            force: self.0,
            u_smc: self.0,
            ..Default::default()
        }
    }
    fn reset(&mut self) {
        self.0 = 0.0;
    }
}

/// With a computation delay of d samples the force computed at sample k is applied at k + d.
#[test]
fn computation_delay_shifts_the_applied_force() {
    for d in [0u64, 1, 3] {
        let mut cfg = short(0.05);
        cfg.delay = d;
        let run = run_closed_loop(&mut Unobserved(Counter(0.0)), &cfg).unwrap();
        for (k, s) in run.samples.iter().enumerate() {
            let want = if k >= d as usize {
                (k - d as usize + 1) as f64
            } else {
                0.0
            };
            assert_eq!(s.force, want, "delay {d}, sample {k}");
            assert_eq!(s.u_smc, (k + 1) as f64);
        }
    }
    let mut cfg = short(0.05);
    cfg.delay = 101;
    assert_eq!(
        run_closed_loop(&mut Unobserved(Counter(0.0)), &cfg).unwrap_err(),
        ClosedLoopError::OutOfRange("delay")
    );
}
