//! The SRWNN a hybrid scenario starts from, and the adapted one a run gives back, as plain
//! data of any size.
//!
//! The control crate's network has its sizes as const generics (`Srwnn<T, NI, NW>`); a
//! scenario chooses them at run time (from Python, from a weight blob). [`SrwnnWeights`]
//! holds the sizes, the network configuration and the flat weight vector
//! `[a_k, m_jk, d_jk, theta_jk, w_j]` (j major, the order of `Weights::iter`), and the preset
//! layer turns it into a `Hybrid<f64, NI, NW>` of the right size
//! ([`super::presets::build_controller`]).
//!
//! The number of inputs is fixed by the hybrid preset's input spec ([`hybrid_input_spec`]);
//! the number of product nodes may be any of [`HYBRID_NODES`] (the sizes the Python `SRWNN`
//! can be built with).
//!
//! ```
//! use slidercrank_control::srwnn::Srwnn;
//! use slidercrank_sim::closed_loop::network::{check_hybrid_network, SrwnnWeights};
//! use slidercrank_sim::closed_loop::presets::Preset;
//!
//! let net = SrwnnWeights::of(&Srwnn::<f64, 2, 3>::random(7));
//! assert_eq!(net.weights.len(), 2 + 3 * 2 * 3 + 3);
//! assert!(check_hybrid_network(Preset::Paper, &net).is_ok());
//! // The tuned hybrid's input spec has 5 inputs.
//! let e = check_hybrid_network(Preset::Tuned, &net).unwrap_err();
//! assert!(e.to_string().contains("needs 5 inputs"));
//! ```

use slidercrank_control::hybrid::normalization::Normalization;
use slidercrank_control::hybrid::{Feature, InputSpec};
use slidercrank_control::srwnn::{Srwnn, SrwnnConfig, Weights};
use slidercrank_control::Real;

use super::presets::Preset;
use super::ClosedLoopError;

/// Calls the macro `$m` with the numbers of product nodes a hybrid controller can be built
/// with (for either input spec), as literals: the one place they are written. Code that
/// dispatches a run-time node count to the const-generic network (here, and the Python
/// `SRWNN`) expands its `match` arms from it.
#[macro_export]
macro_rules! for_hybrid_nodes {
    ($m:ident) => {
        $m!(1, 2, 3, 4, 5, 6, 8, 10, 12, 16)
    };
}

macro_rules! node_list {
    ($($n:literal),*) => {
        &[$($n),*]
    };
}

/// The numbers of product nodes a hybrid controller can be built with ([`for_hybrid_nodes`]).
pub const HYBRID_NODES: &[usize] = for_hybrid_nodes!(node_list);

/// The input spec of a hybrid preset: its name and its number of inputs (`paper`: `(e4,
/// de4)`, 2 inputs; `tuned`: `extended`, 5 inputs, see `InputSpec::extended`).
pub fn hybrid_input_spec(preset: Preset) -> (&'static str, usize) {
    match preset {
        Preset::Paper => ("paper", 2),
        Preset::Tuned => ("extended", 5),
    }
}

/// An SRWNN's sizes, configuration and flat weights (f64), of any size.
#[derive(Clone, Debug, PartialEq)]
pub struct SrwnnWeights {
    /// Number of inputs `N_i`.
    pub n_inputs: usize,
    /// Number of product nodes `N_w`.
    pub n_wavelons: usize,
    /// Network configuration (dilation guard, sensitivity limit).
    pub config: SrwnnConfig<f64>,
    /// The flat weight vector `[a_k, m_jk, d_jk, theta_jk, w_j]`, j major; its length is
    /// `N_i + 3 N_i N_w + N_w`.
    pub weights: Vec<f64>,
    /// The network's own normalization (input spec and output scale; from a version-2 weight
    /// blob), which replaces the hybrid preset's; `None`: the preset's.
    pub normalization: Option<NetworkNormalization>,
}

/// A hybrid network's input spec and output scale, of any size.
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkNormalization {
    /// The feature of each input.
    pub features: Vec<Feature>,
    /// Subtracted from each feature.
    pub offset: Vec<f64>,
    /// Multiplies each feature after the offset.
    pub scale: Vec<f64>,
    /// Force per unit of network output, N.
    pub output_scale: f64,
}

impl NetworkNormalization {
    /// The plain data of a normalization.
    pub fn of<const NI: usize>(n: &Normalization<f64, NI>) -> Self {
        NetworkNormalization {
            features: n.inputs.features.to_vec(),
            offset: n.inputs.offset.to_vec(),
            scale: n.inputs.scale.to_vec(),
            output_scale: n.output_scale,
        }
    }

    /// As the control crate's type of `NI` inputs, validated (`None` for another length or an
    /// invalid value: an offset not finite, a scale not finite or zero, an output scale not
    /// finite and > 0).
    pub fn to_normalization<const NI: usize>(&self) -> Option<Normalization<f64, NI>> {
        let inputs = InputSpec {
            features: self.features.as_slice().try_into().ok()?,
            offset: self.offset.as_slice().try_into().ok()?,
            scale: self.scale.as_slice().try_into().ok()?,
        };
        inputs.validate().ok()?;
        (self.output_scale.is_finite() && self.output_scale > 0.0).then_some(Normalization {
            inputs,
            output_scale: self.output_scale,
        })
    }
}

impl SrwnnWeights {
    /// The weights and configuration of a network of either precision, in `f64` (its
    /// recurrent state is not kept: a run starts from a reset memory).
    pub fn of<T: Real, const NI: usize, const NW: usize>(net: &Srwnn<T, NI, NW>) -> Self {
        let up = |x: T| nalgebra::try_convert::<T, f64>(x).unwrap_or(f64::NAN);
        let cfg = net.config();
        SrwnnWeights {
            n_inputs: NI,
            n_wavelons: NW,
            config: SrwnnConfig {
                d_min: up(cfg.d_min),
                sensitivity_limit: up(cfg.sensitivity_limit),
            },
            weights: net.weights().iter().map(up).collect(),
            normalization: None,
        }
    }

    /// The weights as the control crate's type of sizes `NI`, `NW` (which must be this
    /// network's), checked finite.
    pub fn to_weights<const NI: usize, const NW: usize>(
        &self,
    ) -> Result<Weights<f64, NI, NW>, ClosedLoopError> {
        if (self.n_inputs, self.n_wavelons) != (NI, NW)
            || self.weights.len() != Weights::<f64, NI, NW>::LEN
        {
            return Err(ClosedLoopError::NetworkLength {
                n_inputs: self.n_inputs,
                n_wavelons: self.n_wavelons,
                got: self.weights.len(),
            });
        }
        if self.weights.iter().any(|v| !v.is_finite()) {
            return Err(ClosedLoopError::NonFinite("network"));
        }
        Weights::from_slice(&self.weights).map_err(|_| ClosedLoopError::NetworkLength {
            n_inputs: self.n_inputs,
            n_wavelons: self.n_wavelons,
            got: self.weights.len(),
        })
    }
}

/// The length of the flat weight vector of a network of `ni` inputs and `nw` nodes.
pub fn weight_count(ni: usize, nw: usize) -> usize {
    ni + 3 * ni * nw + nw
}

/// Checks that `net` fits the hybrid controller of `preset`: as many inputs as its input
/// spec, a supported number of nodes ([`HYBRID_NODES`]), a weight vector of the right length,
/// finite weights and a valid configuration. Errors name the sizes on both sides.
pub fn check_hybrid_network(preset: Preset, net: &SrwnnWeights) -> Result<(), ClosedLoopError> {
    let (spec, needs) = hybrid_input_spec(preset);
    if net.n_inputs != needs {
        return Err(ClosedLoopError::NetworkInputs {
            n_inputs: net.n_inputs,
            n_wavelons: net.n_wavelons,
            preset: preset.name(),
            spec,
            needs,
        });
    }
    if !HYBRID_NODES.contains(&net.n_wavelons) {
        return Err(ClosedLoopError::NetworkNodes {
            n_inputs: net.n_inputs,
            n_wavelons: net.n_wavelons,
        });
    }
    if net.weights.len() != weight_count(net.n_inputs, net.n_wavelons) {
        return Err(ClosedLoopError::NetworkLength {
            n_inputs: net.n_inputs,
            n_wavelons: net.n_wavelons,
            got: net.weights.len(),
        });
    }
    if net.weights.iter().any(|v| !v.is_finite()) {
        return Err(ClosedLoopError::NonFinite("network"));
    }
    if let Some(n) = &net.normalization {
        let ok = n.features.len() == needs
            && match needs {
                2 => n.to_normalization::<2>().is_some(),
                5 => n.to_normalization::<5>().is_some(),
                _ => false,
            };
        if !ok {
            return Err(ClosedLoopError::Setting(
                "network normalization",
                "must have one feature, finite offset and finite non-zero scale per input and a finite output scale > 0",
            ));
        }
    }
    let c = net.config;
    if !(c.d_min.is_finite() && c.d_min > 0.0) {
        return Err(ClosedLoopError::Setting(
            "network d_min",
            "must be finite and > 0",
        ));
    }
    if !(c.sensitivity_limit.is_finite() && c.sensitivity_limit > 0.0) {
        return Err(ClosedLoopError::Setting(
            "network sensitivity_limit",
            "must be finite and > 0",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_checked_against_the_input_spec() {
        let net = SrwnnWeights::of(&Srwnn::<f64, 5, 8>::random(1));
        assert_eq!(check_hybrid_network(Preset::Tuned, &net), Ok(()));
        let e = check_hybrid_network(Preset::Paper, &net).unwrap_err();
        assert_eq!(
            e.to_string(),
            "network has 5 inputs and 8 nodes, the hybrid's input spec 'paper' (preset 'paper') \
             needs 2 inputs"
        );
        assert_eq!(e.argument(), Some("network"));

        let mut odd = net.clone();
        odd.n_wavelons = 7;
        odd.weights = vec![0.1; weight_count(5, 7)];
        assert!(matches!(
            check_hybrid_network(Preset::Tuned, &odd),
            Err(ClosedLoopError::NetworkNodes { n_wavelons: 7, .. })
        ));

        let mut short = net.clone();
        short.weights.pop();
        assert!(matches!(
            check_hybrid_network(Preset::Tuned, &short),
            Err(ClosedLoopError::NetworkLength { got: 132, .. })
        ));

        let mut nan = net.clone();
        nan.weights[3] = f64::NAN;
        assert_eq!(
            check_hybrid_network(Preset::Tuned, &nan),
            Err(ClosedLoopError::NonFinite("network"))
        );

        let mut cfg = net;
        cfg.config.d_min = 0.0;
        assert!(check_hybrid_network(Preset::Tuned, &cfg).is_err());
    }

    #[test]
    fn weights_round_trip() {
        let n = Srwnn::<f64, 2, 3>::random(3);
        let flat = SrwnnWeights::of(&n);
        assert_eq!(flat.to_weights::<2, 3>().unwrap(), *n.weights());
        assert!(flat.to_weights::<2, 4>().is_err());
    }
}
