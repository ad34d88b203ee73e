//! What the runner drives at each sample: the control crate's composition of observer and
//! controller ([`ObservedController`], the one the firmware and the C ABI run), in the
//! controller's own precision, or, for ablations without any observer, a bare controller
//! given the plant's true velocities ([`Unobserved`]).
//!
//! The runner works in `f64`; an `f32` composition gets its measurement, reference sample and
//! sample time rounded to `f32` (as a firmware would receive them) and its outputs widened
//! back, so that the simulator runs exactly the numbers the target computes.

use nalgebra::Vector4;
use slidercrank_control::computed_torque::{FullComputedTorque, SlaveRowComputedTorque};
use slidercrank_control::control::{ControlOutput, Controller, Fault, Measurement};
use slidercrank_control::hybrid::Hybrid;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::pid::Pid;
use slidercrank_control::reference::ReferenceSample;
use slidercrank_control::smc::Smc;
use slidercrank_control::wnn::WaiWnn;
use slidercrank_control::Real;

use super::network::{NetworkNormalization, SrwnnWeights};

/// The estimate and the output of one sample, in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopStep {
    /// The observer's position estimate (the measurement when there is no observer).
    pub q_hat: Vector4<f64>,
    /// The observer's velocity estimate (the true velocities when there is no observer).
    pub qd_hat: Vector4<f64>,
    /// The controller's output (held, with a fault code, on a fault).
    pub out: ControlOutput<f64>,
}

/// The controller side of a closed loop as the runner drives it.
pub trait LoopController: Send {
    /// Whether an observer estimates the velocities.
    fn has_observer(&self) -> bool;

    /// Restarts at the first measurement `q0` with the velocity estimate `qd0`.
    fn start(&mut self, q0: &Vector4<f64>, qd0: &Vector4<f64>);

    /// One sample: the measured positions, the true velocities if the controller is to use
    /// them instead of the observer's (`None`: the observer's), the reference, the sample time.
    fn step(
        &mut self,
        q_measured: &Vector4<f64>,
        qd_true: Option<&Vector4<f64>>,
        reference: &ReferenceSample<f64>,
        dt: f64,
    ) -> LoopStep;

    /// The controller's SRWNN now (weights and configuration), if it has one.
    fn network(&self) -> Option<SrwnnWeights>;

    /// A copy of the composition in its present state, for a caller that tries a sample
    /// without committing it (python-control asks a system for its output several times per
    /// sample); `None` (the default) if it cannot be copied. The presets' compositions can
    /// ([`Copyable`]).
    fn boxed_clone(&self) -> Option<Box<dyn LoopController>> {
        None
    }
}

/// A composition that can be copied ([`LoopController::boxed_clone`]); everything else is
/// the wrapped composition's own.
#[derive(Clone, Debug)]
pub struct Copyable<L>(pub L);

impl<L: LoopController + Clone + 'static> LoopController for Copyable<L> {
    fn has_observer(&self) -> bool {
        self.0.has_observer()
    }

    fn start(&mut self, q0: &Vector4<f64>, qd0: &Vector4<f64>) {
        self.0.start(q0, qd0);
    }

    fn step(
        &mut self,
        q_measured: &Vector4<f64>,
        qd_true: Option<&Vector4<f64>>,
        reference: &ReferenceSample<f64>,
        dt: f64,
    ) -> LoopStep {
        self.0.step(q_measured, qd_true, reference, dt)
    }

    fn network(&self) -> Option<SrwnnWeights> {
        self.0.network()
    }

    fn boxed_clone(&self) -> Option<Box<dyn LoopController>> {
        Some(Box::new(self.clone()))
    }
}

/// A controller's SRWNN, for the record of a run (only the hybrid has one: the WNN
/// baseline's network has no self-recurrent weights and no linear part).
pub trait NetworkOf {
    /// The network's weights and configuration, if any.
    fn network_of(&self) -> Option<SrwnnWeights> {
        None
    }
}

impl<T: Real> NetworkOf for Smc<T> {}
impl<T: Real> NetworkOf for SlaveRowComputedTorque<T> {}
impl<T: Real> NetworkOf for FullComputedTorque<T> {}
impl<T: Real, const NW: usize> NetworkOf for WaiWnn<T, NW> {}
impl<T: Real> NetworkOf for Pid<T> {}
impl<T: Real, const NI: usize, const NW: usize> NetworkOf for Hybrid<T, NI, NW> {
    /// The adapted network, with the normalization it ran with (so that carrying it into
    /// another run keeps its input spec and output scale).
    fn network_of(&self) -> Option<SrwnnWeights> {
        let cfg = self.config();
        let mut w = SrwnnWeights::of(self.network());
        w.normalization = Some(NetworkNormalization {
            features: cfg.inputs.features.to_vec(),
            offset: cfg.inputs.offset.iter().map(|&x| up(x)).collect(),
            scale: cfg.inputs.scale.iter().map(|&x| up(x)).collect(),
            output_scale: up(cfg.output_scale),
        });
        Some(w)
    }
}

#[inline]
fn down<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

#[inline]
fn up<T: Real>(x: T) -> f64 {
    nalgebra::try_convert(x).unwrap_or(f64::NAN)
}

fn down4<T: Real>(v: &Vector4<f64>) -> Vector4<T> {
    v.map(down)
}

fn up4<T: Real>(v: &Vector4<T>) -> Vector4<f64> {
    v.map(up)
}

/// The reference sample rounded to `T` (as a firmware receives it).
pub(crate) fn down_reference<T: Real>(r: &ReferenceSample<f64>) -> ReferenceSample<T> {
    ReferenceSample {
        t: down(r.t),
        a: down(r.a),
        da: down(r.da),
        dda: down(r.dda),
        theta1: down(r.theta1),
        omega1: down(r.omega1),
        alpha1: down(r.alpha1),
    }
}

/// The force the runner's actuator applies for an output `out`, whether a limit clipped it
/// and the sample's fault: a non-finite force (which the controllers promise never to give;
/// the runner does not rely on it) is replaced by `last_force`, the force applied before, and
/// flagged [`Fault::NonFiniteOutput`]; the result is then clipped to `|F1| <= limit` (N;
/// `f64::INFINITY`: no limit). One place for the rule, shared by the runner and by a
/// controller stepped from outside it (the Python `Controller`).
pub fn actuate(out: &ControlOutput<f64>, last_force: f64, limit: f64) -> (f64, bool, Fault) {
    let (mut force, mut fault) = (out.force, out.fault);
    if !force.is_finite() {
        force = last_force;
        fault = Fault::NonFiniteOutput;
    }
    let mut saturated = out.saturated;
    if force.abs() > limit {
        force = force.clamp(-limit, limit);
        saturated = true;
    }
    (force, saturated, fault)
}

/// An output of precision `T` widened to `f64`.
pub(crate) fn up_output<T: Real>(o: &ControlOutput<T>) -> ControlOutput<f64> {
    ControlOutput {
        force: up(o.force),
        u_smc: up(o.u_smc),
        u_nn: up(o.u_nn),
        e4: up(o.e4),
        s4: up(o.s4),
        weight_norm: up(o.weight_norm),
        saturated: o.saturated,
        fault: o.fault,
    }
}

impl<T: Real, C: Controller<T> + NetworkOf + Send> LoopController for ObservedController<T, C> {
    fn has_observer(&self) -> bool {
        true
    }

    fn start(&mut self, q0: &Vector4<f64>, qd0: &Vector4<f64>) {
        // The runner checked both finite, so the reset cannot fail.
        let _ = self.reset(&down4(q0), &down4(qd0));
    }

    fn step(
        &mut self,
        q_measured: &Vector4<f64>,
        qd_true: Option<&Vector4<f64>>,
        reference: &ReferenceSample<f64>,
        dt: f64,
    ) -> LoopStep {
        let q = down4::<T>(q_measured);
        let r = down_reference::<T>(reference);
        let (est, out) = match qd_true {
            Some(qd) => self.update_with_velocity(&q, &down4(qd), &r, down(dt)),
            None => self.update(&q, &r, down(dt)),
        };
        LoopStep {
            q_hat: up4(&est.q_hat),
            qd_hat: up4(&est.qd_hat),
            out: up_output(&out),
        }
    }

    fn network(&self) -> Option<SrwnnWeights> {
        self.controller().network_of()
    }
}

/// A bare `f64` controller without an observer: it is given the measured positions and the
/// plant's true velocities (ablations, and controllers tested on their own).
#[derive(Clone, Debug)]
pub struct Unobserved<C>(pub C);

impl<C: Controller<f64> + Send> LoopController for Unobserved<C> {
    fn has_observer(&self) -> bool {
        false
    }

    fn start(&mut self, _q0: &Vector4<f64>, _qd0: &Vector4<f64>) {
        self.0.reset();
    }

    fn step(
        &mut self,
        q_measured: &Vector4<f64>,
        qd_true: Option<&Vector4<f64>>,
        reference: &ReferenceSample<f64>,
        dt: f64,
    ) -> LoopStep {
        let qd = qd_true.copied().unwrap_or_else(Vector4::zeros);
        let m = Measurement { q: *q_measured, qd };
        LoopStep {
            q_hat: *q_measured,
            qd_hat: qd,
            out: self.0.update(&m, reference, dt),
        }
    }

    fn network(&self) -> Option<SrwnnWeights> {
        None
    }
}
