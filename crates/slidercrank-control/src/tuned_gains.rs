//! The tuned constants of every controller, from the equal-effort tuning (generated,
//! do not edit).
//!
//! Written by `python -m slidercrank.equal_effort --out results/equal_effort --write-rust crates/slidercrank-control/src/tuned_gains.rs` from the tunings of
//! `python -m slidercrank.equal_effort` (Optuna TPE, 200 trials per controller, seed 1,
//! 2026-12-21; the cases and the criterion: `docs/equal-effort.md`). Observer settings are
//! each controller's own tuned observer (`wn`, `zeta` of `ObserverConfig::tuned`).

// PID: criterion value 0.0640 mm.
/// PID, derivative gain (N s/m).
pub const PID_KD: f64 = 4457.220854777562;
/// PID, integral gain (N/(m s)).
pub const PID_KI: f64 = 2077668.5049184456;
/// PID, proportional gain (N/m).
pub const PID_KP: f64 = 55740.0534313191;
/// PID, observer: natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate; the damping zeta is kept) (rad/s).
pub const PID_OBSERVER_WN: f64 = 246.2206489566643;
/// PID, observer: damping of the linear error dynamics (lp = 2 zeta wn on every coordinate).
pub const PID_OBSERVER_ZETA: f64 = 2.1108498501904696;

// Wai's WNN: criterion value 0.0316 mm.
/// Wai's WNN, learning rate of the dilations.
pub const WNN_ETA_D: f64 = 2.468289190888989;
/// Wai's WNN, learning rate of the translations.
pub const WNN_ETA_M: f64 = 54.66636913082897;
/// Wai's WNN, learning rate of the output weights.
pub const WNN_ETA_W: f64 = 1011517.3006086089;
/// Wai's WNN, initial gain of the robust term (N).
pub const WNN_K_RB: f64 = 2.83899037470187;
/// Wai's WNN, derivative gain on the slider error (N s/m).
pub const WNN_KD: f64 = 160.7577418787347;
/// Wai's WNN, slope of the sliding surface (1/s).
pub const WNN_LAMBDA: f64 = 21.309295019966743;
/// Wai's WNN, observer: natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate; the damping zeta is kept) (rad/s).
pub const WNN_OBSERVER_WN: f64 = 289.78399674279126;
/// Wai's WNN, observer: damping of the linear error dynamics (lp = 2 zeta wn on every coordinate).
pub const WNN_OBSERVER_ZETA: f64 = 0.4849389420808651;

// computed torque (paper form): criterion value 0.4841 mm.
/// computed torque (paper form), position gain of the slider error (1/s^2).
pub const COMPUTED_TORQUE_KP: f64 = 80359.30569349072;
/// computed torque (paper form), velocity gain of the slider error (1/s).
pub const COMPUTED_TORQUE_KV: f64 = 928.944347141251;
/// computed torque (paper form), observer: natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate; the damping zeta is kept) (rad/s).
pub const COMPUTED_TORQUE_OBSERVER_WN: f64 = 15.008262703176449;
/// computed torque (paper form), observer: damping of the linear error dynamics (lp = 2 zeta wn on every coordinate).
pub const COMPUTED_TORQUE_OBSERVER_ZETA: f64 = 0.7414645915766227;

// full computed torque: criterion value 0.0508 mm.
/// full computed torque, position gain of the slider error (1/s^2).
pub const COMPUTED_TORQUE_FULL_KP: f64 = 4924.26771731124;
/// full computed torque, position gain of the crank error (1/s^2).
pub const COMPUTED_TORQUE_FULL_KP_CRANK: f64 = 40.30865413317136;
/// full computed torque, velocity gain of the slider error (1/s).
pub const COMPUTED_TORQUE_FULL_KV: f64 = 18.112994244594457;
/// full computed torque, velocity gain of the crank error (1/s).
pub const COMPUTED_TORQUE_FULL_KV_CRANK: f64 = 26.655213853277843;
/// full computed torque, observer: natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate; the damping zeta is kept) (rad/s).
pub const COMPUTED_TORQUE_FULL_OBSERVER_WN: f64 = 27.586167668648933;
/// full computed torque, observer: damping of the linear error dynamics (lp = 2 zeta wn on every coordinate).
pub const COMPUTED_TORQUE_FULL_OBSERVER_ZETA: f64 = 0.4220507166153149;

// SMC alone (the hybrid with its network off): criterion value 0.2494 mm.
/// SMC alone (the hybrid with its network off), boundary layer of the saturated switching function (0: sign) (m/s).
pub const SMC_BOUNDARY_LAYER: f64 = 0.33041449081085783;
/// SMC alone (the hybrid with its network off), switching gain of ka sw(s4) (N).
pub const SMC_KA: f64 = 7.798515735427798;
/// SMC alone (the hybrid with its network off), linear gain of kb s4 (N s/m).
pub const SMC_KB: f64 = 2950.546632681635;
/// SMC alone (the hybrid with its network off), slope of the sliding surface s4 = de4 + lambda e4 (1/s).
pub const SMC_LAMBDA: f64 = 22.41142073889349;
/// SMC alone (the hybrid with its network off), observer: natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate; the damping zeta is kept) (rad/s).
pub const SMC_OBSERVER_WN: f64 = 206.26369441708275;
/// SMC alone (the hybrid with its network off), observer: damping of the linear error dynamics (lp = 2 zeta wn on every coordinate).
pub const SMC_OBSERVER_ZETA: f64 = 0.5336422140691198;

// hybrid SRWNN + SMC, e-modification (shipped law): criterion value 0.0791 mm.
/// hybrid SRWNN + SMC, e-modification (shipped law), boundary layer of the saturated switching function (0: sign) (m/s).
pub const HYBRID_BOUNDARY_LAYER: f64 = 0.5954901629082914;
/// hybrid SRWNN + SMC, e-modification (shipped law), e-modification: the leak is sigma + e_modification |s4| (0: plain sigma leak) (1/m).
pub const HYBRID_E_MODIFICATION: f64 = 3531.8312955244137;
/// hybrid SRWNN + SMC, e-modification (shipped law), switching gain of ka sw(s4) (N).
pub const HYBRID_KA: f64 = 0.01423907439244831;
/// hybrid SRWNN + SMC, e-modification (shipped law), linear gain of kb s4 (N s/m).
pub const HYBRID_KB: f64 = 23.08505746289223;
/// hybrid SRWNN + SMC, e-modification (shipped law), slope of the sliding surface s4 = de4 + lambda e4 (1/s).
pub const HYBRID_LAMBDA: f64 = 98.34881123767698;
/// hybrid SRWNN + SMC, e-modification (shipped law), force per unit of network output (N).
pub const HYBRID_OUTPUT_SCALE: f64 = 52.47348492523272;
/// hybrid SRWNN + SMC, e-modification (shipped law), adaptation rate of the linear weights a.
pub const HYBRID_RATE_A: f64 = 687671.2674634324;
/// hybrid SRWNN + SMC, e-modification (shipped law), adaptation rate of the wavelet dilations d.
pub const HYBRID_RATE_D: f64 = 136.1505280858221;
/// hybrid SRWNN + SMC, e-modification (shipped law), adaptation rate of the wavelet translations m.
pub const HYBRID_RATE_M: f64 = 0.7534040853093658;
/// hybrid SRWNN + SMC, e-modification (shipped law), adaptation rate of the self-recurrent weights theta.
pub const HYBRID_RATE_THETA: f64 = 0.6614660320963167;
/// hybrid SRWNN + SMC, e-modification (shipped law), adaptation rate of the output weights w.
pub const HYBRID_RATE_W: f64 = 6124228.751003033;
/// hybrid SRWNN + SMC, e-modification (shipped law), leak of the weights towards their offline values (1/s).
pub const HYBRID_SIGMA: f64 = 0.6866588084464269;
/// hybrid SRWNN + SMC, e-modification (shipped law), observer: natural frequency of the linear error dynamics (k1 = wn^2 on every coordinate; the damping zeta is kept) (rad/s).
pub const HYBRID_OBSERVER_WN: f64 = 274.46051812256786;
/// hybrid SRWNN + SMC, e-modification (shipped law), observer: damping of the linear error dynamics (lp = 2 zeta wn on every coordinate).
pub const HYBRID_OBSERVER_ZETA: f64 = 1.221538866881417;
