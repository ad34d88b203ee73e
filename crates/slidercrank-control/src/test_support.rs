//! Helpers the controllers' unit tests share: a measurement on the paper's trajectory and
//! the fault policy of [`crate::control`] checked for any controller. (No plant here: the
//! closed-loop tests run on the simulator, in `slidercrank-sim/tests`.)

use crate::c;
use crate::control::{ControlOutput, Controller, Fault, Measurement};
use crate::model::SliderCrank;
use crate::reference::{ReferenceSample, SineReference};
use crate::Real;

/// A measurement and reference on the paper's trajectory at time `t` (in `T`).
pub fn on_reference<T: Real>(t: f64) -> (Measurement<T>, ReferenceSample<T>) {
    let mech = SliderCrank::<T>::paper();
    let r = SineReference::<T>::paper().sample(&mech, c::<T>(t));
    // A small offset so that the feedback terms are exercised.
    let (q, qd) = mech.state_from_reduced(r.theta1 + c::<T>(0.01), r.omega1);
    (Measurement { q, qd }, r)
}

/// The fault policy of `crate::control` for any controller built by `make` (with a force
/// limit `limit`): non-finite inputs hold the last safe output and flag the fault; huge
/// finite inputs give a finite, limited output; `reset` restores the initial behaviour.
pub fn check_fault_policy<T: Real, C: Controller<T>>(make: impl Fn() -> C, limit: T) {
    let dt = c::<T>(1e-3);
    let mut ctrl = make();
    let mut last = ControlOutput::<T>::zero();
    for k in 0..50 {
        let (m, r) = on_reference::<T>(0.3 + 1e-3 * k as f64);
        last = ctrl.update(&m, &r, dt);
        assert_eq!(last.fault, Fault::None);
        assert!(last.force.is_finite() && last.force.abs() <= limit);
    }
    let (m0, r0) = on_reference::<T>(0.35);
    let nan = T::zero() / T::zero();
    let inf = T::one() / T::zero();
    // Non-finite measurements, references and sample times.
    let mut bad = [(m0, r0, dt); 7];
    bad[0].0.q[3] = nan;
    bad[1].0.qd[0] = inf;
    bad[2].0.q[0] = -inf;
    bad[3].1.a = nan;
    bad[4].1.alpha1 = inf;
    bad[5].2 = nan;
    bad[6].2 = T::zero();
    for (m, r, h) in bad.iter() {
        let out = ctrl.update(m, r, *h);
        assert_eq!(out.fault, Fault::NonFiniteInput);
        assert_eq!(out.force, last.force, "held output");
        assert!(out.force.is_finite() && out.force.abs() <= limit);
    }
    // Huge finite inputs: finite and limited, whatever the fault flag says.
    let big = T::max_value().unwrap_or(inf) * c::<T>(0.5);
    for v in [c::<T>(1e6), c::<T>(1e30), big, -big] {
        let mut m = m0;
        m.q[3] = v;
        m.qd[3] = v;
        m.qd[0] = v;
        let out = ctrl.update(&m, &r0, dt);
        assert!(
            out.force.is_finite() && out.force.abs() <= limit,
            "huge {v:?}"
        );
        if out.fault != Fault::None {
            assert_eq!(out.fault, Fault::NonFiniteOutput);
        }
    }
    // Recovers with the next finite sample (finite output, no fault) ...
    let out = ctrl.update(&m0, &r0, dt);
    assert_eq!(out.fault, Fault::None);
    assert!(out.force.is_finite() && out.force.abs() <= limit);
    // ... and after reset behaves exactly like a new controller.
    ctrl.reset();
    let mut fresh = make();
    for k in 0..20 {
        let (m, r) = on_reference::<T>(0.5 + 1e-3 * k as f64);
        let a = ctrl.update(&m, &r, dt);
        let b = fresh.update(&m, &r, dt);
        assert_eq!(a, b);
    }
}
