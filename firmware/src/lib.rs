//! The computation the firmware runs, shared by the Cortex-M binaries and the host binary that
//! checks them bit for bit.
//!
//! A closed loop at 1 kHz: the project's tuned observer + hybrid controller
//! (`HybridConfig::tuned()`, 5 x 8 SRWNN) of `slidercrank-control` against a stand-in
//! plant (the model's reduced equation, semi-implicit Euler, in the same precision),
//! tracking the paper's sine reference. Every commanded force goes into an FNV-1a hash of its
//! bit pattern, so two runs agree only if every force is bit-identical.
//!
//! The controller the firmware runs is named once, in [`firmware_config`]. The Cortex-M0 board
//! (16 KB of RAM) cannot hold it and runs the paper-size hybrid instead ([`tuned_fits`]).
#![no_std]

use nalgebra::Vector4;
use slidercrank_control::control::{ConfigError, ControlOutput, Controller};
use slidercrank_control::hybrid::{Hybrid, HybridConfig, TUNED_NI, TUNED_NW, TUNED_WEIGHTS};
use slidercrank_control::model::SliderCrank;
use slidercrank_control::observed::ObservedController;
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::reference::{ReferenceSample, SineReference};
use slidercrank_control::srwnn::Weights;
use slidercrank_control::{c, Real};

/// Samples of one closed-loop run (2 s at 1 kHz, one period of the paper's reference is 2.5 s).
pub const STEPS: usize = 2000;
/// The sample time, s.
pub const DT_S: f64 = 1e-3;

/// Input and product-node counts of the network the firmware runs (the tuned hybrid's).
pub const FW_NI: usize = TUNED_NI;
/// See [`FW_NI`].
pub const FW_NW: usize = TUNED_NW;

/// The controller and observer configuration the firmware runs: the project's tuned hybrid,
/// [`HybridConfig::tuned`] (5 x 8 SRWNN, its gains and 40 N limit) behind
/// [`ObserverConfig::tuned`], the controller the README reports. In `f32` its offline weights
/// are the same table rounded once at compile time ([`Bits::tuned_weights`]), which is what
/// `tuned()` computes at run time; every other value is `tuned()`'s own.
pub fn firmware_config<T: Bits>() -> (HybridConfig<T, FW_NI, FW_NW>, ObserverConfig<T>) {
    let hybrid = HybridConfig {
        weights: T::tuned_weights(),
        ..HybridConfig::tuned()
    };
    (hybrid, ObserverConfig::tuned())
}

/// The paper-size (2 x 2) hybrid, `HybridConfig::paper()` behind the paper's observer: the
/// step-cost probe measures the paper-size step's instruction budget on it, and boards too
/// small for the tuned controller run it ([`tuned_fits`]).
pub fn paper_size_config<T: Real>() -> (HybridConfig<T, 2, 2>, ObserverConfig<T>) {
    (HybridConfig::paper(), ObserverConfig::paper())
}

/// An `f64` weight table rounded to `f32` at compile time, so that the f32-only image does not
/// rely on the optimiser folding a run-time conversion (which would link the software
/// `__aeabi_d2f`). `as f32` rounds to nearest, as `tuned()`'s `c()` does, so the
/// values are the same.
const fn weights_f32<const NI: usize, const NW: usize>(
    w: &Weights<f64, NI, NW>,
) -> Weights<f32, NI, NW> {
    let mut out = Weights {
        a: [0.0; NI],
        m: [[0.0; NI]; NW],
        d: [[0.0; NI]; NW],
        theta: [[0.0; NI]; NW],
        w: [0.0; NW],
    };
    let mut i = 0;
    while i < NI {
        out.a[i] = w.a[i] as f32;
        let mut j = 0;
        while j < NW {
            out.m[j][i] = w.m[j][i] as f32;
            out.d[j][i] = w.d[j][i] as f32;
            out.theta[j][i] = w.theta[j][i] as f32;
            j += 1;
        }
        i += 1;
    }
    let mut j = 0;
    while j < NW {
        out.w[j] = w.w[j] as f32;
        j += 1;
    }
    out
}

const TUNED_WEIGHTS_F32: Weights<f32, 5, 8> = weights_f32(&TUNED_WEIGHTS);

/// The composition of a `(controller, observer)` configuration pair: the observer in front of
/// the hybrid.
pub fn observed<T: Real, const NI: usize, const NW: usize>(
    (hybrid, observer): (HybridConfig<T, NI, NW>, ObserverConfig<T>),
) -> Result<ObservedController<T, Hybrid<T, NI, NW>>, ConfigError> {
    ObservedController::new(observer, Hybrid::new(hybrid)?)
}

/// The stand-in plant and the reference: the model's reduced equation
/// `theta1'' = f(theta1, omega1, F1)` integrated by semi-implicit Euler at the sample time.
#[derive(Clone, Copy, Debug)]
pub struct Plant<T: Real> {
    mech: SliderCrank<T>,
    reference: SineReference<T>,
    theta: T,
    omega: T,
    t: T,
    dt: T,
}

impl<T: Real> Plant<T> {
    /// The paper's mechanism and reference, started on the reference.
    pub fn paper() -> Self {
        let mech = SliderCrank::<T>::paper();
        let reference = SineReference::<T>::paper();
        let (theta, omega) = reference.initial_state(&mech);
        Plant {
            mech,
            reference,
            theta,
            omega,
            t: T::zero(),
            dt: c(DT_S),
        }
    }

    /// The sample time, s.
    pub fn dt(&self) -> T {
        self.dt
    }

    /// The measured positions `q` now.
    pub fn measurement(&self) -> Vector4<T> {
        self.mech.kinematics(self.theta).q
    }

    /// The initial positions and velocities (for the observer's reset).
    pub fn initial(&self) -> (Vector4<T>, Vector4<T>) {
        self.mech.state_from_reduced(self.theta, self.omega)
    }

    /// The reference now.
    pub fn reference(&self) -> ReferenceSample<T> {
        self.reference.sample(&self.mech, self.t)
    }

    /// Holds `force` (N) over one sample.
    pub fn advance(&mut self, force: T) {
        let acc = self
            .mech
            .reduced_acceleration(self.theta, self.omega, force, T::zero());
        self.omega += acc * self.dt;
        self.theta += self.omega * self.dt;
        self.t += self.dt;
    }
}

/// The bit pattern of a float, widened to 64 bits.
pub trait Bits: Real {
    /// `to_bits` as a `u64`.
    fn bits64(self) -> u64;
    /// The tuned hybrid's offline weights in this precision (for `f32`, rounded at compile
    /// time).
    fn tuned_weights() -> Weights<Self, TUNED_NI, TUNED_NW>;
}
impl Bits for f32 {
    fn bits64(self) -> u64 {
        u64::from(self.to_bits())
    }
    fn tuned_weights() -> Weights<Self, 5, 8> {
        TUNED_WEIGHTS_F32
    }
}
impl Bits for f64 {
    fn bits64(self) -> u64 {
        self.to_bits()
    }
    fn tuned_weights() -> Weights<Self, 5, 8> {
        TUNED_WEIGHTS
    }
}

/// FNV-1a over 64-bit words (8 bytes each, little-endian).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv1a(pub u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Feeds one word.
    pub fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// The result of a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Summary {
    /// FNV-1a hash of every commanded force's bits, in order.
    pub hash: u64,
    /// Bits of the last force.
    pub last: u64,
    /// Samples whose output carried a fault flag.
    pub faults: u32,
    /// Samples whose force was not finite (must be 0).
    pub non_finite: u32,
}

/// Runs `ctrl` (already constructed) for `steps` samples against the plant; `each` sees every
/// output.
pub fn run<T: Bits, C: Controller<T>>(
    ctrl: &mut ObservedController<T, C>,
    steps: usize,
    mut each: impl FnMut(&ControlOutput<T>),
) -> Result<Summary, ConfigError> {
    let mut plant = Plant::<T>::paper();
    let (q0, _) = plant.initial();
    ctrl.reset(&q0, &Vector4::zeros())?;
    let dt = plant.dt();
    let mut hash = Fnv1a::default();
    let mut s = Summary {
        hash: 0,
        last: 0,
        faults: 0,
        non_finite: 0,
    };
    for _ in 0..steps {
        let (_, out) = ctrl.update(&plant.measurement(), &plant.reference(), dt);
        each(&out);
        hash.word(out.force.bits64());
        s.last = out.force.bits64();
        s.faults += u32::from(out.fault != slidercrank_control::control::Fault::None);
        s.non_finite += u32::from(!out.force.is_finite());
        plant.advance(out.force);
    }
    s.hash = hash.0;
    Ok(s)
}

/// One line of the report both the firmware and the host print, e.g.
/// `f32 hybrid-tuned-5x8 steps=2000 hash=0x... last=0x... faults=0 non_finite=0`.
pub struct Line<'a> {
    /// `f32` or `f64`.
    pub precision: &'a str,
    /// The controller's name.
    pub name: &'a str,
    /// Samples run.
    pub steps: usize,
    /// The run's result.
    pub summary: Outcome,
}

/// What became of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// It ran.
    Ran(Summary),
    /// The configuration was rejected.
    Config(ConfigError),
    /// Not run: the controller does not fit the board (the step probe reports its state size).
    DoesNotFit,
}

impl Outcome {
    /// True if it ran and every force was finite.
    pub fn ok(&self) -> bool {
        matches!(self, Outcome::Ran(s) if s.non_finite == 0)
    }
}

impl From<Result<Summary, ConfigError>> for Outcome {
    fn from(r: Result<Summary, ConfigError>) -> Self {
        match r {
            Ok(s) => Outcome::Ran(s),
            Err(e) => Outcome::Config(e),
        }
    }
}

impl core::fmt::Display for Line<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} {} steps={} ", self.precision, self.name, self.steps)?;
        match &self.summary {
            Outcome::Ran(s) => write!(
                f,
                "hash={:#018x} last={:#018x} faults={} non_finite={}",
                s.hash, s.last, s.faults, s.non_finite
            ),
            Outcome::Config(e) => write!(f, "config-error={e:?}"),
            Outcome::DoesNotFit => write!(f, "does-not-fit"),
        }
    }
}

/// Runs the firmware's controller (the tuned hybrid) in precision `T`; its report line.
pub fn firmware_run<T: Bits>(precision: &'static str) -> Line<'static> {
    let summary =
        observed(firmware_config::<T>()).and_then(|mut ctrl| run(&mut ctrl, STEPS, |_| {}));
    Line {
        precision,
        name: "hybrid-tuned-5x8",
        steps: STEPS,
        summary: summary.into(),
    }
}

/// Runs the paper-size (2 x 2) hybrid in precision `T`: what a board too small for the tuned
/// controller runs instead.
pub fn paper_size_run<T: Bits>(precision: &'static str) -> Line<'static> {
    let summary =
        observed(paper_size_config::<T>()).and_then(|mut ctrl| run(&mut ctrl, STEPS, |_| {}));
    Line {
        precision,
        name: "hybrid-paper-2x2",
        steps: STEPS,
        summary: summary.into(),
    }
}

/// Whether the tuned controller fits the board of `target` (a target triple), for the host's
/// mirror of a board's program (the firmware binaries test `cfg!(target_abi = "eabihf")`, the
/// same rule as a compile-time constant). It does not on
/// the Cortex-M0 board (`microbit`, 16 KB of RAM): constructing it moves its 6 KB (f32) state
/// through the stack by value, and the stack overflows (measured: a lockup under QEMU).
pub fn tuned_fits(target: &str) -> bool {
    !target.starts_with("thumbv6m")
}

/// Every line the firmware prints, in order (`f64` unless the `f32-only` build). Where the
/// tuned controller does not fit (`tuned_fits` false) the paper-size hybrid runs instead, after
/// a line saying so.
pub fn report(tuned_fits: bool, mut emit: impl FnMut(&Line<'_>)) {
    if tuned_fits {
        emit(&firmware_run::<f32>("f32"));
        #[cfg(not(feature = "f32-only"))]
        emit(&firmware_run::<f64>("f64"));
    } else {
        emit(&Line {
            precision: "f32",
            name: "hybrid-tuned-5x8",
            steps: 0,
            summary: Outcome::DoesNotFit,
        });
        emit(&paper_size_run::<f32>("f32"));
        #[cfg(not(feature = "f32-only"))]
        emit(&paper_size_run::<f64>("f64"));
    }
}

/// A design's controller: the `design.rs` that `slidercrank design` wrote for the fixture
/// `crates/slidercrank-ffi/tests/design/mech.toml` (a firmware project includes its own
/// design's file the same way). Its [`designed::design_config`] is the complete `f32`
/// configuration pair.
#[allow(clippy::all, missing_docs)]
pub mod designed {
    include!("../../crates/slidercrank-ffi/tests/design/design.rs");
}

/// Runs the design's controller ([`designed::design_config`], f32) against the stand-in plant
/// (the paper's; the fixture has the paper's geometry with masses of its own); its report line.
pub fn design_run() -> Line<'static> {
    let summary = designed::design_config()
        .and_then(observed)
        .and_then(|mut ctrl| run(&mut ctrl, STEPS, |_| {}));
    Line {
        precision: "f32",
        name: "hybrid-designed-5x8",
        steps: STEPS,
        summary: summary.into(),
    }
}
