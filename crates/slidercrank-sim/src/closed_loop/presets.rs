//! Controller kinds and presets: which controller, with which gains, on which nominal model.
//!
//! (Filled in as the controllers of `slidercrank-control` land.)

use super::ClosedLoopError;

/// The controllers the runner knows by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// The paper's hybrid SRWNN + sliding-mode controller (eq. 35).
    Hybrid,
    /// The sliding-mode part alone (eq. 36).
    Smc,
    /// Computed torque in the paper's form (slider row of the model only).
    ComputedTorque,
    /// Full model-based computed torque on the closed-chain model (the ideal reference).
    ComputedTorqueFull,
    /// Wai's (2003) wavelet-neural-network controller.
    Wnn,
    /// PID with anti-windup.
    Pid,
}

impl ControllerKind {
    /// All kinds, in a fixed order.
    pub const ALL: [ControllerKind; 6] = [
        ControllerKind::Hybrid,
        ControllerKind::Smc,
        ControllerKind::ComputedTorque,
        ControllerKind::ComputedTorqueFull,
        ControllerKind::Wnn,
        ControllerKind::Pid,
    ];

    /// The name used by Python and the command line.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Hybrid => "hybrid",
            ControllerKind::Smc => "smc",
            ControllerKind::ComputedTorque => "computed_torque",
            ControllerKind::ComputedTorqueFull => "computed_torque_full",
            ControllerKind::Wnn => "wnn",
            ControllerKind::Pid => "pid",
        }
    }

    /// The kind of a name (see [`ControllerKind::name`]).
    pub fn parse(name: &str) -> Result<Self, ClosedLoopError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or(ClosedLoopError::Unsupported("controller"))
    }
}

/// Which gains and weights a controller gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// Exactly the paper's gains and weights (eqs. 56–58) where the paper gives them.
    Paper,
    /// The project's own tuning (`docs/tuning.md`).
    Tuned,
}

impl Preset {
    /// The name used by Python and the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Tuned => "tuned",
        }
    }

    /// The preset of a name.
    pub fn parse(name: &str) -> Result<Self, ClosedLoopError> {
        match name {
            "paper" => Ok(Preset::Paper),
            "tuned" => Ok(Preset::Tuned),
            _ => Err(ClosedLoopError::Unsupported("preset")),
        }
    }
}
