//! What the closed-loop tests share: the paper's scenario on the simulator's own runner,
//! plant and [`Metrics`], and the adapters that run a single-precision controller or observer
//! in it (the plant stays in f64: it stands for the physical mechanism, the f32 part for the
//! firmware).
//!
//! Every integration test file includes this module; not every file uses every item.
#![allow(dead_code)]

use nalgebra::Vector4;
use slidercrank_control::control::{ControlOutput, Controller, Measurement};
use slidercrank_control::model::{Params, SliderCrank};
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::reference::{ReferenceSample, SineReference};
use slidercrank_control::srwnn::InitRanges;
use slidercrank_control::srwnn::Weights;
use slidercrank_sim::closed_loop::{
    run_closed_loop, ClosedLoopConfig, ClosedLoopRun, NetworkOf, Unobserved, VelocitySource,
};
use slidercrank_sim::metrics::{Metrics, MetricsConfig};

/// The paper's plant with every mass and inertia 30% above the nominal ones.
pub fn heavy() -> Params<f64> {
    Params::paper().scaled_inertia(1.3)
}

/// The paper's scenario for `t_final` seconds at 1 kHz on the plant `plant` (the controller's
/// nominal model is the paper's), with the controller's velocities from `velocity`.
pub fn scenario(plant: Params<f64>, t_final: f64, velocity: VelocitySource) -> ClosedLoopConfig {
    let mut cfg = ClosedLoopConfig::paper();
    cfg.plant_params = plant;
    cfg.reference_params = Some(Params::paper());
    cfg.t_final = t_final;
    cfg.velocity = velocity;
    cfg
}

/// The metrics with the evaluation window starting at `t_start` (the default window is
/// `[2.5, 10] s`).
pub fn metrics_from(run: &ClosedLoopRun, t_start: f64) -> Metrics {
    let cfg = MetricsConfig {
        t_start,
        ..MetricsConfig::default()
    };
    Metrics::of_run(run, &cfg)
}

/// `ctrl` on `plant` with the plant's true velocities (no observer), metrics over
/// `t >= t_start`. Panics if the run does not complete.
pub fn run_true_velocities<C: Controller<f64> + Send + ?Sized>(
    ctrl: &mut C,
    plant: Params<f64>,
    t_final: f64,
    t_start: f64,
) -> Metrics {
    let cfg = scenario(plant, t_final, VelocitySource::True);
    let run = run_closed_loop(&mut Unobserved(ctrl), &cfg).expect("valid scenario");
    assert!(run.status.is_completed(), "{}", run.status);
    metrics_from(&run, t_start)
}

/// A closed-loop run with the observer in the loop (its estimate feeds the controller).
#[derive(Debug)]
pub struct Observed {
    /// The metrics over the default window.
    pub metrics: Metrics,
    /// Whether the run completed.
    pub completed: bool,
}

impl Observed {
    /// Completed, and no fault from the controller or the observer.
    pub fn clean(&self) -> bool {
        self.completed && self.metrics.faults == 0
    }
}

/// `ctrl` (in f64 or f32) behind the sliding-mode observer `obs` (of the same precision) on
/// `plant`, composed as the firmware composes them ([`ObservedController`]), started from a
/// zero velocity estimate.
pub fn run_observed<T, C>(
    ctrl: &mut C,
    obs: ObserverConfig<T>,
    plant: Params<f64>,
    t_final: f64,
) -> Observed
where
    T: slidercrank_control::Real,
    C: Controller<T> + NetworkOf + Clone + Send,
{
    let cfg = scenario(plant, t_final, VelocitySource::Observer);
    let mut oc = ObservedController::new(obs, ctrl.clone()).expect("valid observer config");
    let run = run_closed_loop(&mut oc, &cfg).expect("valid scenario");
    Observed {
        metrics: Metrics::of_run(&run, &MetricsConfig::default()),
        completed: run.status.is_completed(),
    }
}

fn to_f32(v: &Vector4<f64>) -> Vector4<f32> {
    v.map(|x| x as f32)
}

/// A single-precision controller in the f64 runner: measurements and the sample time are
/// rounded to f32, and the reference is evaluated in f32 on the f32 nominal model (as firmware
/// would: only the sample time comes from outside).
pub struct F32Controller<C> {
    pub ctrl: C,
    reference: SineReference<f32>,
    nominal: SliderCrank<f32>,
}

impl<C: Controller<f32>> F32Controller<C> {
    /// Wraps `ctrl`, with the paper's reference on the paper's model.
    pub fn new(ctrl: C) -> Self {
        F32Controller {
            ctrl,
            reference: SineReference::paper(),
            nominal: SliderCrank::paper(),
        }
    }
}

impl<C: Controller<f32>> Controller<f64> for F32Controller<C> {
    fn update(
        &mut self,
        m: &Measurement<f64>,
        r: &ReferenceSample<f64>,
        dt: f64,
    ) -> ControlOutput<f64> {
        let m32 = Measurement {
            q: to_f32(&m.q),
            qd: to_f32(&m.qd),
        };
        let r32 = self.reference.sample(&self.nominal, r.t as f32);
        let o = self.ctrl.update(&m32, &r32, dt as f32);
        ControlOutput {
            force: f64::from(o.force),
            u_smc: f64::from(o.u_smc),
            u_nn: f64::from(o.u_nn),
            e4: f64::from(o.e4),
            s4: f64::from(o.s4),
            weight_norm: f64::from(o.weight_norm),
            saturated: o.saturated,
            fault: o.fault,
        }
    }

    fn reset(&mut self) {
        self.ctrl.reset();
    }
}

/// Small random SRWNN weights (an untrained network) for the hybrid's adaptation tests.
pub fn random_weights<const NI: usize, const NW: usize>(seed: u64) -> Weights<f64, NI, NW> {
    let ranges = InitRanges {
        a: (-0.1, 0.1),
        m: (-1.0, 1.0),
        d: (0.5, 1.5),
        theta: (-0.2, 0.2),
        w: (-0.1, 0.1),
    };
    Weights::random(seed, &ranges)
}
