//! The closed loop's controller side: the sliding-mode observer and a controller run together
//! at one sample, with one fault policy. This is the composition the simulator, the firmware
//! and the C ABI all run (there is no other).
//!
//! Per sample `k`, given the measured positions `q_k`, the reference sample and `dt`:
//!
//! 1. the observer is given `q_k` and the force this composition commanded over the last
//!    interval (a real controller knows what it commanded, not what an actuator further down
//!    the line did with it) and estimates `(q_hat, qd_hat)`;
//! 2. the controller sees the measured positions and the estimated velocities (or, for the
//!    ablation [`ObservedController::update_with_velocity`], velocities given from outside)
//!    and returns the force to hold until the next sample.
//!
//! # Fault policy
//!
//! * With its gates on ([`crate::observer::Gate`], the tuned observer), the observer rejects
//!   an implausible measurement (not finite, off the stroke, off the mechanism's closure, too
//!   far from its prediction) and runs on its model; the controller then runs on the
//!   prediction, and the output is flagged [`Fault::MeasurementRejected`]. After a while the
//!   observer re-acquires from the first plausible measurement.
//! * Without gates, the observer holds its last estimate on a non-finite input or result
//!   ([`crate::observer`]); the controller is then not called and the last output is held,
//!   flagged with the observer's fault.
//! * After a non-finite *result* (finite but absurd inputs, say `1e30` rad, drove the
//!   observer's state where it can no longer give a finite estimate) the observer re-acquires
//!   from the measurement at rest, so that tracking recovers as soon as the inputs are sane.
//! * The controller's own policy ([`crate::control`]) covers its inputs and outputs.
//!
//! ```
//! use nalgebra::Vector4;
//! use slidercrank_control::hybrid::{Hybrid, HybridConfig};
//! use slidercrank_control::model::SliderCrank;
//! use slidercrank_control::observed::ObservedController;
//! use slidercrank_control::observer::ObserverConfig;
//! use slidercrank_control::reference::SineReference;
//!
//! let mech = SliderCrank::<f32>::paper();
//! let ctl = Hybrid::new(HybridConfig::tuned()).unwrap();
//! let mut oc = ObservedController::new(ObserverConfig::tuned(), ctl).unwrap();
//! let r = SineReference::paper().sample(&mech, 0.0);
//! let (q, _) = mech.state_from_reduced(r.theta1, r.omega1);
//! oc.reset(&q, &Vector4::zeros()).unwrap();
//! let (est, out) = oc.update(&q, &r, 1e-3);
//! assert!(out.force.is_finite() && out.force.abs() <= 40.0);
//! assert_eq!(est.q_hat, q);
//! ```

use nalgebra::Vector4;

use crate::control::{ConfigError, ControlOutput, Controller, Fault, Measurement};
use crate::observer::{Observer, ObserverConfig, ObserverOutput};
use crate::reference::ReferenceSample;
use crate::Real;

/// An observer and a controller run together at one sample (see the [module](self)).
#[derive(Clone, Copy, Debug)]
pub struct ObservedController<T: Real, C> {
    observer: Observer<T>,
    controller: C,
    last: ControlOutput<T>,
}

impl<T: Real, C: Controller<T>> ObservedController<T, C> {
    /// Pairs an observer (built from `observer`) with `controller`.
    pub fn new(observer: ObserverConfig<T>, controller: C) -> Result<Self, ConfigError> {
        Ok(ObservedController {
            observer: Observer::new(observer)?,
            controller,
            last: ControlOutput::zero(),
        })
    }

    /// The observer.
    pub fn observer(&self) -> &Observer<T> {
        &self.observer
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The last output (held on a fault).
    pub fn last(&self) -> &ControlOutput<T> {
        &self.last
    }

    /// Byte offsets of the observer, the controller and the last output inside the
    /// composition: for a caller that validates the bytes of a composition it did not build
    /// before using it (the C ABI checks the discriminants of a state handed to it).
    pub const FIELD_OFFSETS: (usize, usize, usize) = (
        core::mem::offset_of!(Self, observer),
        core::mem::offset_of!(Self, controller),
        core::mem::offset_of!(Self, last),
    );

    /// Resets both; the observer's estimate at the next measurement is `(q0, qd0)`.
    /// Non-finite values are rejected and nothing changes.
    pub fn reset(&mut self, q0: &Vector4<T>, qd0: &Vector4<T>) -> Result<(), ConfigError> {
        self.observer.reset(q0, qd0)?;
        self.controller.reset();
        self.last = ControlOutput::zero();
        Ok(())
    }

    /// One sample: measured positions at `t_k`, the reference at `t_k`, the sample time.
    /// Returns the observer's estimate and the controller's output (the force to hold until
    /// the next sample; it is also what the observer is given at the next call).
    pub fn update(
        &mut self,
        q_measured: &Vector4<T>,
        reference: &ReferenceSample<T>,
        dt: T,
    ) -> (ObserverOutput<T>, ControlOutput<T>) {
        self.step(q_measured, None, reference, dt)
    }

    /// [`ObservedController::update`] for the ablation without the observer's lag: the
    /// observer runs (and is returned) as usual, but the controller is given the velocities
    /// `qd` (for example the plant's true ones) and is called whatever the observer reports.
    pub fn update_with_velocity(
        &mut self,
        q_measured: &Vector4<T>,
        qd: &Vector4<T>,
        reference: &ReferenceSample<T>,
        dt: T,
    ) -> (ObserverOutput<T>, ControlOutput<T>) {
        self.step(q_measured, Some(qd), reference, dt)
    }

    fn step(
        &mut self,
        q_measured: &Vector4<T>,
        qd_given: Option<&Vector4<T>>,
        reference: &ReferenceSample<T>,
        dt: T,
    ) -> (ObserverOutput<T>, ControlOutput<T>) {
        let est = self.observer.update(q_measured, self.last.force, dt);
        if est.fault == Fault::NonFiniteOutput {
            // The reset cannot fail: a non-finite measurement gives NonFiniteInput instead.
            let _ = self.observer.reset(q_measured, &Vector4::zeros());
        }
        let rejected = est.fault == Fault::MeasurementRejected;
        let qd = match qd_given {
            Some(qd) => *qd,
            None if est.fault != Fault::None && !rejected => {
                let mut out = self.last;
                out.fault = est.fault;
                return (est, out);
            }
            None => est.qd_hat,
        };
        // A rejected measurement is replaced by the observer's prediction.
        let m = Measurement {
            q: if rejected { est.q_hat } else { *q_measured },
            qd,
        };
        let mut out = self.controller.update(&m, reference, dt);
        if rejected && out.fault == Fault::None {
            out.fault = Fault::MeasurementRejected;
        }
        self.last = out;
        (est, out)
    }
}
