//! Bindings of the self-recurrent wavelet neural network: the `SRWNN` class, the training
//! loop `train_srwnn` (releases the GIL, reports every epoch to a Python callback) and the
//! plant teacher data as a hybrid controller's network sees it, `hybrid_teacher_data`; the
//! weight blob and Rust-source export.
//!
//! The Rust network has its sizes as const generics; Python chooses them at run time, so this
//! file instantiates a fixed set of sizes ([`SUPPORTED`]) behind one object-safe trait
//! ([`DynNet`]). Everything is `f64` here.

use numpy::{PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use pyo3::types::{PyDict, PyList, PyTuple};
use slidercrank_control::hybrid::normalization::Normalization;
use slidercrank_control::hybrid::{Feature, InputSpec};
use slidercrank_control::observer::ObserverConfig;
use slidercrank_control::srwnn::{
    decode_normalized, encode, encode_normalized, BlobError, BlobHeader, Dtype, GradientMode,
    LearningRates, Srwnn, SrwnnConfig, SrwnnError, SrwnnState, Weights,
};
use slidercrank_sim::closed_loop::network::{NetworkNormalization, SrwnnWeights};
use slidercrank_sim::train::{
    self, OptimizerKind, Sequence, TeacherDataConfig, TrainConfig, TrainError, TrainReport,
};

use slidercrank_control::model::SliderCrank;

/// The tuned hybrid's configuration (its network, input spec, output scale and observer): the
/// one constructor firmware uses too.
fn tuned_hybrid_config() -> slidercrank_control::hybrid::HybridConfig<f64, 5, 8> {
    slidercrank_control::hybrid::HybridConfig::tuned()
}

use crate::arrays::{positive, read_array, shape_str, vec_to_py1};
use crate::errors::{Error, Result};
use crate::mechanism::PySliderCrank;
use crate::reference::extract_reference;
use slidercrank_control::reference::Reference as _;
use slidercrank_sim::closed_loop::ReferenceSpec;

/// The supported numbers of inputs, and of product nodes for each (those of the hybrid
/// controller: [`slidercrank_sim::for_hybrid_nodes`], the one place they are written).
const SUPPORTED_NI: &str = "1, 2, 3, 4, 5, 6";

/// The supported numbers of product nodes, as text.
macro_rules! nodes_text {
    ($($nw:literal),*) => {
        stringify!($($nw),*)
    };
}
const SUPPORTED_NW: &str = slidercrank_sim::for_hybrid_nodes!(nodes_text);

/// Human-readable list of the supported sizes (for the error message).
macro_rules! sizes_text {
    ($($nw:literal),*) => {
        concat!(
            "n_inputs in {1, 2, 3, 4, 5, 6} and n_wavelons in {",
            stringify!($($nw),*),
            "}"
        )
    };
}
const SUPPORTED: &str = slidercrank_sim::for_hybrid_nodes!(sizes_text);

/// Converts a network error into a binding error naming `arg`.
fn net_err(arg: &str, e: SrwnnError) -> Error {
    match e {
        SrwnnError::NonFiniteInput { index } => Error::value(
            arg,
            format!("must be finite (input {index} is NaN or infinite)"),
        ),
        SrwnnError::NonFiniteWeight { index } => {
            Error::value(arg, format!("must be finite (entry {index} is not)"))
        }
        SrwnnError::NonFiniteTarget => Error::value(arg, "must be finite"),
        SrwnnError::NonFiniteResult => Error::value(
            arg,
            "gives a non-finite network output (input too large for the dilations); state left unchanged",
        ),
        SrwnnError::InvalidConfig(name) => Error::value(arg, format!("is invalid ({name})")),
        SrwnnError::BadLength { expected, got } => {
            Error::value(arg, format!("must have length {expected}, got {got}"))
        }
        SrwnnError::IndexOutOfRange { index, len } => {
            Error::value(arg, format!("index {index} out of range for length {len}"))
        }
    }
}

/// A refused weight blob: `ValueError` naming `data` (the argument of `from_bytes`).
fn blob_err(e: BlobError) -> Error {
    Error::value("data", format!("is not a valid SRWNN weight blob: it {e}"))
}

fn parse_dtype(dtype: &str) -> Result<Dtype> {
    match dtype {
        "f64" | "float64" => Ok(Dtype::F64),
        "f32" | "float32" => Ok(Dtype::F32),
        other => Err(Error::value(
            "dtype",
            format!("must be 'f32' or 'f64', got {other:?}"),
        )),
    }
}

/// `name` is a Rust identifier usable as a constant's name (ASCII letters, digits and `_`,
/// not starting with a digit, not `_` alone, not a keyword).
fn check_rust_name(name: &str) -> Result<()> {
    const KEYWORDS: &[&str] = &[
        "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum",
        "extern", "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move",
        "mut", "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait",
        "true", "type", "unsafe", "use", "where", "while", "abstract", "become", "box", "do",
        "final", "gen", "macro", "override", "priv", "try", "typeof", "unsized", "virtual",
        "yield",
    ];
    let mut chars = name.chars();
    let ok_start = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    let ok_rest = name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !ok_start || !ok_rest || name == "_" || KEYWORDS.contains(&name) {
        return Err(Error::value(
            "name",
            format!("must be a Rust identifier (letters, digits, _; not a keyword), got {name:?}"),
        ));
    }
    Ok(())
}

/// What a training or teacher-data setting must be, for the message of its `ValueError`.
fn expected(name: &str) -> &'static str {
    match name {
        "lr" => "must hold finite, non-negative learning rates (a, m, d, theta, w)",
        "beta" | "beta1" | "beta2" => "must be in [0, 1)",
        "eps" => "must be finite and positive",
        "kp" | "kv" | "theta0_offset" | "omega0_offset" => "must be finite and >= 0",
        "delta" | "dt" => "must be finite and positive",
        "force_limit" => "must be positive (inf: no limit)",
        "t_final" => "must be finite, at least dt, and give at most 1e7 samples over all runs",
        "runs" => "must be at least 1",
        "inertia_scale" | "inertia_range" => {
            "must be (low, high) with 0 < low <= high, both finite"
        }
        "noise_std" => "must be finite and >= 0",
        "observer" => "is invalid for this mechanism",
        _ => "is invalid",
    }
}

fn train_err(e: TrainError) -> Error {
    match e {
        TrainError::Empty => Error::value("x", "must contain at least one non-empty sequence"),
        TrainError::LengthMismatch {
            sequence,
            inputs,
            targets,
        } => Error::value(
            "y_target",
            format!("sequence {sequence} has {targets} targets for {inputs} input samples"),
        ),
        TrainError::NonFiniteData { sequence, sample } => Error::value(
            "x",
            format!("sequence {sequence}, sample {sample}: must be finite"),
        ),
        TrainError::InvalidConfig(n) => Error::value(n, expected(n)),
        TrainError::Network {
            epoch,
            sequence,
            sample,
            error,
        } => match error {
            // The data were checked before training, so non-finite weights come from steps
            // that are too large.
            SrwnnError::NonFiniteWeight { .. } | SrwnnError::NonFiniteResult => Error::value(
                "lr",
                format!(
                    "is too large for these data: training diverged at epoch {epoch}, \
                     sequence {sequence}, sample {sample} ({error}); the weights are those \
                     before that step"
                ),
            ),
            other => Error::Runtime(format!(
                "training stopped at epoch {epoch}, sequence {sequence}, sample {sample}: {other}"
            )),
        },
        TrainError::Plant(p) => Error::from(p),
        TrainError::Model(m) => Error::from(m),
        TrainError::Reference { index, error } => reference_err(index, true, error),
    }
}

fn parse_mode(mode: &str) -> Result<GradientMode> {
    match mode {
        "exact" => Ok(GradientMode::Exact),
        "truncated" => Ok(GradientMode::Truncated),
        other => Err(Error::value(
            "mode",
            format!("must be 'exact' or 'truncated', got {other:?}"),
        )),
    }
}

/// A network of any supported size, seen through flat `f64` slices.
pub(crate) trait DynNet: Send + Sync {
    fn n_inputs(&self) -> usize;
    fn n_wavelons(&self) -> usize;
    fn n_weights(&self) -> usize;
    fn weights(&self) -> Vec<f64>;
    fn set_weights(&mut self, w: &[f64]) -> core::result::Result<(), SrwnnError>;
    fn config(&self) -> SrwnnConfig<f64>;
    fn reset(&mut self);
    /// `(memory, sens)` flattened: memory `(NW, NI)`, sens `(NW, NI, 3)`, row-major.
    fn state(&self) -> (Vec<f64>, Vec<f64>);
    fn set_state(&mut self, memory: &[f64], sens: &[f64]) -> Result<()>;
    fn sensitivity_clips(&self) -> u32;
    /// Runs a row-major `(N, NI)` input; all or nothing.
    fn run(&mut self, x: &[f64]) -> core::result::Result<Vec<f64>, SrwnnError>;
    fn gradient(
        &mut self,
        x: &[f64],
        mode: GradientMode,
    ) -> core::result::Result<(f64, Vec<f64>), SrwnnError>;
    fn train(
        &mut self,
        seqs: &[(Vec<f64>, Vec<f64>)],
        cfg: &TrainConfig,
        on_epoch: &mut dyn FnMut(usize, f64) -> bool,
    ) -> core::result::Result<TrainReport, TrainError>;
    fn evaluate(&self, seqs: &[(Vec<f64>, Vec<f64>)]) -> core::result::Result<f64, TrainError>;
    fn boxed_clone(&self) -> Box<dyn DynNet>;
    /// The weight blob of the network in `dtype` (the control crate's writer): version 2 with
    /// `norm` (which must have `NI` inputs), else version 1.
    fn to_blob(
        &self,
        dtype: Dtype,
        norm: Option<&NetworkNormalization>,
    ) -> core::result::Result<Vec<u8>, BlobError>;
    /// The weights as the body of a Rust `const` of type `Weights<T, NI, NW>` in `dtype`.
    fn rust_literal(&self, dtype: Dtype) -> String;
}

fn rows<const NI: usize>(x: &[f64]) -> Vec<[f64; NI]> {
    x.chunks_exact(NI)
        .map(|c| core::array::from_fn(|k| c[k]))
        .collect()
}

fn sequences<const NI: usize>(seqs: &[(Vec<f64>, Vec<f64>)]) -> Vec<Sequence<NI>> {
    seqs.iter()
        .map(|(x, y)| Sequence {
            x: rows::<NI>(x),
            y: y.clone(),
        })
        .collect()
}

impl<const NI: usize, const NW: usize> DynNet for Srwnn<f64, NI, NW> {
    fn n_inputs(&self) -> usize {
        NI
    }
    fn n_wavelons(&self) -> usize {
        NW
    }
    fn n_weights(&self) -> usize {
        Weights::<f64, NI, NW>::LEN
    }
    fn weights(&self) -> Vec<f64> {
        Srwnn::weights(self).iter().collect()
    }
    fn set_weights(&mut self, w: &[f64]) -> core::result::Result<(), SrwnnError> {
        let w = Weights::from_slice(w)?;
        Srwnn::set_weights(self, w)
    }
    fn config(&self) -> SrwnnConfig<f64> {
        *Srwnn::config(self)
    }
    fn reset(&mut self) {
        Srwnn::reset(self)
    }
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let s = Srwnn::state(self);
        (
            s.memory.iter().flatten().copied().collect(),
            s.sens.iter().flatten().flatten().copied().collect(),
        )
    }
    fn set_state(&mut self, memory: &[f64], sens: &[f64]) -> Result<()> {
        if memory.len() != NI * NW {
            return Err(Error::value(
                "memory",
                format!("must have {} entries, got {}", NI * NW, memory.len()),
            ));
        }
        if sens.len() != 3 * NI * NW {
            return Err(Error::value(
                "sensitivities",
                format!("must have {} entries, got {}", 3 * NI * NW, sens.len()),
            ));
        }
        let mut s = SrwnnState::<f64, NI, NW>::zeros();
        for j in 0..NW {
            for k in 0..NI {
                s.memory[j][k] = memory[j * NI + k];
                for p in 0..3 {
                    s.sens[j][k][p] = sens[(j * NI + k) * 3 + p];
                }
            }
        }
        Srwnn::set_state(self, s).map_err(|_| {
            Error::value(
                "memory",
                "must be finite with |memory| <= exp(-1/2) (the range of the wavelet)",
            )
        })
    }
    fn sensitivity_clips(&self) -> u32 {
        Srwnn::sensitivity_clips(self)
    }
    fn run(&mut self, x: &[f64]) -> core::result::Result<Vec<f64>, SrwnnError> {
        let mut t = *self;
        let out = x
            .chunks_exact(NI)
            .map(|c| t.forward(&core::array::from_fn(|k| c[k])))
            .collect::<core::result::Result<Vec<f64>, _>>()?;
        *self = t;
        Ok(out)
    }
    fn gradient(
        &mut self,
        x: &[f64],
        mode: GradientMode,
    ) -> core::result::Result<(f64, Vec<f64>), SrwnnError> {
        let mut g = Weights::zeros();
        let xa: [f64; NI] = core::array::from_fn(|k| x[k]);
        let y = self.forward_gradient(&xa, mode, &mut g)?;
        Ok((y, g.iter().collect()))
    }
    fn train(
        &mut self,
        seqs: &[(Vec<f64>, Vec<f64>)],
        cfg: &TrainConfig,
        on_epoch: &mut dyn FnMut(usize, f64) -> bool,
    ) -> core::result::Result<TrainReport, TrainError> {
        let data = sequences::<NI>(seqs);
        train::train(self, &data, cfg, on_epoch)
    }
    fn evaluate(&self, seqs: &[(Vec<f64>, Vec<f64>)]) -> core::result::Result<f64, TrainError> {
        train::evaluate(self, &sequences::<NI>(seqs))
    }
    fn boxed_clone(&self) -> Box<dyn DynNet> {
        Box::new(*self)
    }
    fn to_blob(
        &self,
        dtype: Dtype,
        norm: Option<&NetworkNormalization>,
    ) -> core::result::Result<Vec<u8>, BlobError> {
        let cfg = *Srwnn::config(self);
        let w = Srwnn::weights(self);
        let norm = match norm {
            None => None,
            Some(n) => Some(
                n.to_normalization::<NI>()
                    .ok_or(BlobError::InvalidNormalization("inputs"))?,
            ),
        };
        let len = match norm {
            None => slidercrank_control::srwnn::blob_len(dtype, NI, NW),
            Some(_) => slidercrank_control::srwnn::blob_len_v2(dtype, NI, NW),
        };
        let mut out = vec![0u8; len];
        match dtype {
            Dtype::F64 => match &norm {
                None => encode(w, &cfg, &mut out)?,
                Some(n) => encode_normalized(w, &cfg, n, &mut out)?,
            },
            Dtype::F32 => {
                // Rounded to the nearest f32; a weight beyond the f32 range becomes infinite
                // and the writer refuses it.
                let flat: Vec<f32> = w.iter().map(|v| v as f32).collect();
                let w32 = Weights::<f32, NI, NW>::from_slice(&flat)
                    .map_err(|_| BlobError::InconsistentSizes)?;
                let c32 = SrwnnConfig {
                    d_min: cfg.d_min as f32,
                    sensitivity_limit: cfg.sensitivity_limit as f32,
                };
                match &norm {
                    None => encode(&w32, &c32, &mut out)?,
                    Some(n) => {
                        let n32 = Normalization {
                            inputs: InputSpec {
                                features: n.inputs.features,
                                offset: n.inputs.offset.map(|v| v as f32),
                                scale: n.inputs.scale.map(|v| v as f32),
                            },
                            output_scale: n.output_scale as f32,
                        };
                        encode_normalized(&w32, &c32, &n32, &mut out)?
                    }
                }
            }
        };
        Ok(out)
    }
    fn rust_literal(&self, dtype: Dtype) -> String {
        let w = Srwnn::weights(self);
        // `{:?}` prints the shortest decimal that reads back to the same value (of f64, or of
        // the f32 it is rounded to), and Rust's float literals are correctly rounded, so the
        // constant is bit-exact.
        let fmt = |v: f64| match dtype {
            Dtype::F64 => format!("{v:?}"),
            Dtype::F32 => format!("{:?}", v as f32),
        };
        let row = |v: &[f64]| v.iter().map(|x| fmt(*x)).collect::<Vec<_>>().join(", ");
        let mut s = String::from("Weights {\n");
        s.push_str(&format!("    a: [{}],\n", row(&w.a)));
        for (name, g) in [("m", &w.m), ("d", &w.d), ("theta", &w.theta)] {
            s.push_str(&format!("    {name}: [\n"));
            for r in g.iter() {
                s.push_str(&format!("        [{}],\n", row(r)));
            }
            s.push_str("    ],\n");
        }
        s.push_str(&format!("    w: [{}],\n}}", row(&w.w)));
        s
    }
}

/// A normalization from Python values, checked against `ni` inputs; errors name the argument.
fn parse_normalization(
    ni: usize,
    features: &[String],
    offset: Vec<f64>,
    scale: Vec<f64>,
    output_scale: f64,
) -> Result<NetworkNormalization> {
    for (name, len) in [
        ("features", features.len()),
        ("offset", offset.len()),
        ("scale", scale.len()),
    ] {
        if len != ni {
            return Err(Error::value(
                name,
                format!("must have one entry per input ({ni}), got {len}"),
            ));
        }
    }
    let features = features
        .iter()
        .map(|f| {
            Feature::parse(f).ok_or_else(|| {
                let names: Vec<&str> = Feature::ALL.iter().map(|f| f.name()).collect();
                Error::value(
                    "features",
                    format!("{f:?} is not a feature (valid: {})", names.join(", ")),
                )
            })
        })
        .collect::<Result<Vec<_>>>()?;
    if let Some(v) = offset.iter().find(|v| !v.is_finite()) {
        return Err(Error::value("offset", format!("must be finite, got {v}")));
    }
    if let Some(v) = scale.iter().find(|v| !(v.is_finite() && **v != 0.0)) {
        return Err(Error::value(
            "scale",
            format!("must be finite and non-zero, got {v}"),
        ));
    }
    if !(output_scale.is_finite() && output_scale > 0.0) {
        return Err(Error::value(
            "output_scale",
            format!("must be finite and > 0, got {output_scale}"),
        ));
    }
    Ok(NetworkNormalization {
        features,
        offset,
        scale,
        output_scale,
    })
}

/// How a new network gets its weights.
enum Init<'a> {
    Random(u64),
    Given(&'a [f64]),
    /// A weight blob (its configuration replaces the one passed to `build`).
    Blob(&'a [u8], Dtype),
}

/// A network and the normalization its blob carried (version 2; `None` otherwise).
type Built = (Box<dyn DynNet>, Option<NetworkNormalization>);

fn build<const NI: usize, const NW: usize>(init: Init<'_>, cfg: SrwnnConfig<f64>) -> Result<Built> {
    let (w, cfg, norm) = match init {
        Init::Random(seed) => (*Srwnn::<f64, NI, NW>::random(seed).weights(), cfg, None),
        Init::Given(v) => (
            Weights::from_slice(v).map_err(|e| net_err("weights", e))?,
            cfg,
            None,
        ),
        Init::Blob(bytes, Dtype::F64) => {
            let (w, c, n) = decode_normalized::<f64, NI, NW>(bytes).map_err(blob_err)?;
            (w, c, n.as_ref().map(NetworkNormalization::of))
        }
        Init::Blob(bytes, Dtype::F32) => {
            let (w, c, n) = decode_normalized::<f32, NI, NW>(bytes).map_err(blob_err)?;
            let flat: Vec<f64> = w.iter().map(f64::from).collect();
            (
                Weights::from_slice(&flat).map_err(|e| net_err("data", e))?,
                SrwnnConfig {
                    d_min: f64::from(c.d_min),
                    sensitivity_limit: f64::from(c.sensitivity_limit),
                },
                n.map(|n| NetworkNormalization {
                    features: n.inputs.features.to_vec(),
                    offset: n.inputs.offset.iter().map(|v| f64::from(*v)).collect(),
                    scale: n.inputs.scale.iter().map(|v| f64::from(*v)).collect(),
                    output_scale: f64::from(n.output_scale),
                }),
            )
        }
    };
    let net = Srwnn::<f64, NI, NW>::new(w, cfg).map_err(|e| match e {
        SrwnnError::InvalidConfig(n) => Error::value(n, "must be finite and > 0"),
        other => net_err("weights", other),
    })?;
    Ok((Box::new(net), norm))
}

fn build_dyn(ni: usize, nw: usize, init: Init<'_>, cfg: SrwnnConfig<f64>) -> Result<Built> {
    // One arm per supported size: every input count with every node count of the hybrid.
    macro_rules! dispatch {
        ($($nw:literal),*) => {
            match (ni, nw) {
                $((1, $nw) => Some(build::<1, $nw>(init, cfg)),)*
                $((2, $nw) => Some(build::<2, $nw>(init, cfg)),)*
                $((3, $nw) => Some(build::<3, $nw>(init, cfg)),)*
                $((4, $nw) => Some(build::<4, $nw>(init, cfg)),)*
                $((5, $nw) => Some(build::<5, $nw>(init, cfg)),)*
                $((6, $nw) => Some(build::<6, $nw>(init, cfg)),)*
                _ => None,
            }
        };
    }
    match slidercrank_sim::for_hybrid_nodes!(dispatch) {
        Some(net) => net,
        None => {
            let arg = if (1..=6).contains(&ni) {
                "n_wavelons"
            } else {
                "n_inputs"
            };
            Err(Error::value(
                arg,
                format!("is not supported: (n_inputs, n_wavelons) = ({ni}, {nw}); supported: {SUPPORTED}"),
            ))
        }
    }
}

fn make_config(d_min: f64, sensitivity_limit: f64) -> Result<SrwnnConfig<f64>> {
    Ok(SrwnnConfig {
        d_min: positive("d_min", d_min)?,
        sensitivity_limit: positive("sensitivity_limit", sensitivity_limit)?,
    })
}

/// The network of a weight blob (`SRWNN.to_bytes`, either dtype) as the plain data a
/// closed-loop scenario carries; errors name the argument `name`.
pub(crate) fn weights_of_blob(name: &str, bytes: &[u8]) -> Result<SrwnnWeights> {
    let bad = |why: String| Error::value(name, format!("is not a valid SRWNN weight blob: {why}"));
    let h = BlobHeader::parse(bytes).map_err(|e| bad(format!("it {e}")))?;
    let (net, normalization) = build_dyn(
        h.n_inputs,
        h.n_wavelons,
        Init::Blob(bytes, h.dtype),
        SrwnnConfig::default(),
    )
    .map_err(|e| match e {
        Error::Value(m) | Error::Type(m) => bad(m),
        other => other,
    })?;
    Ok(SrwnnWeights {
        n_inputs: net.n_inputs(),
        n_wavelons: net.n_wavelons(),
        config: net.config(),
        weights: net.weights(),
        normalization,
    })
}

/// The `SRWNN` object of a network's plain data (memory reset), e.g. a run's final network.
pub(crate) fn srwnn_of_weights(w: &SrwnnWeights) -> Result<PySrwnn> {
    Ok(PySrwnn {
        inner: NetCell::new(
            build_dyn(w.n_inputs, w.n_wavelons, Init::Given(&w.weights), w.config)?.0,
        ),
        norm: w.normalization.clone(),
    })
}

/// A network behind a lock, so that one `SRWNN` shared by threads is safe: a call waits (with
/// the GIL released) for another thread's call on the same network to finish (`run` and
/// `train` release the GIL while they work). A call from inside one's own training callback
/// on the network being trained is an error that says so (it would wait for itself).
pub(crate) struct NetCell {
    net: std::sync::Mutex<Box<dyn DynNet>>,
    /// The thread holding the lock (`thread_key`), 0 when free.
    owner: std::sync::atomic::AtomicUsize,
}

/// A key of the current thread (the address of a thread-local), never 0.
fn thread_key() -> usize {
    thread_local!(static KEY: u8 = const { 0 });
    KEY.with(|k| core::ptr::from_ref(k) as usize)
}

/// The locked network of a [`NetCell`] (frees it on drop).
pub(crate) struct NetGuard<'a> {
    guard: std::sync::MutexGuard<'a, Box<dyn DynNet>>,
    owner: &'a std::sync::atomic::AtomicUsize,
}

impl Drop for NetGuard<'_> {
    fn drop(&mut self) {
        self.owner.store(0, std::sync::atomic::Ordering::Release);
    }
}

impl core::ops::Deref for NetGuard<'_> {
    type Target = dyn DynNet;
    fn deref(&self) -> &Self::Target {
        &**self.guard
    }
}

impl core::ops::DerefMut for NetGuard<'_> {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut **self.guard
    }
}

impl NetCell {
    fn new(net: Box<dyn DynNet>) -> Self {
        NetCell {
            net: std::sync::Mutex::new(net),
            owner: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    /// Locks the network, waiting with the GIL released while another thread holds it.
    fn lock(&self) -> Result<NetGuard<'_>> {
        use std::sync::atomic::Ordering;
        use std::sync::TryLockError;
        let me = thread_key();
        loop {
            match self.net.try_lock() {
                Ok(guard) => {
                    self.owner.store(me, Ordering::Release);
                    return Ok(NetGuard {
                        guard,
                        owner: &self.owner,
                    });
                }
                // A panic cannot reach here (no Rust panic crosses this module), but a
                // poisoned lock still holds a consistent network: every change is committed
                // only on success.
                Err(TryLockError::Poisoned(p)) => {
                    self.owner.store(me, Ordering::Release);
                    return Ok(NetGuard {
                        guard: p.into_inner(),
                        owner: &self.owner,
                    });
                }
                Err(TryLockError::WouldBlock) => {
                    if self.owner.load(Ordering::Acquire) == me {
                        return Err(Error::Runtime(
                            "this SRWNN is in use by a call of this same thread (e.g. a training \
                             callback using the network being trained): use a copy, \
                             net.copy(), inside the callback"
                                .to_owned(),
                        ));
                    }
                    Python::attach(|py| py.detach(|| drop(self.net.lock())));
                }
            }
        }
    }
}

/// The self-recurrent wavelet neural network of the paper (eqs. 18-23), in f64.
///
/// `SRWNN(n_inputs, n_wavelons, *, seed=0, weights=None, d_min=1e-3, sensitivity_limit=1e8)`:
/// `n_wavelons` product nodes, each with `n_inputs` self-recurrent wavelets. Without
/// `weights`, they are drawn from a seeded uniform distribution suited to inputs of order one.
/// The flat weight vector is `[a_k, m_jk, d_jk, theta_jk, w_j]` (j major).
///
/// One network may be shared by threads: calls on it take turns.
#[pyclass(name = "SRWNN", module = "slidercrank._native", frozen)]
pub(crate) struct PySrwnn {
    inner: NetCell,
    /// The hybrid normalization the network was trained for (written into its blob).
    norm: Option<NetworkNormalization>,
}

impl PySrwnn {
    /// The blob in `dt`, with the error of `to_bytes` (for the checks `to_rust` shares).
    fn to_bytes_checked(&self, dt: Dtype, dtype: &str) -> Result<Vec<u8>> {
        let net = self.inner.lock()?;
        net.to_blob(dt, self.norm.as_ref()).map_err(|e| match e {
            BlobError::NonFiniteWeight { index } => Error::value(
                "dtype",
                format!(
                    "{dtype:?} cannot hold the weight at index {index} of the flat weight \
                     vector (value {:e}, outside the {dtype} range)",
                    net.weights().get(index).copied().unwrap_or(f64::NAN)
                ),
            ),
            other => Error::value("dtype", format!("{dtype:?}: the blob {other}")),
        })
    }

    fn read_weights(&self, name: &str, obj: &Bound<'_, PyAny>) -> Result<Vec<f64>> {
        let (shape, data) = read_array(name, obj)?;
        let n = self.inner.lock()?.n_weights();
        if shape != [n] {
            return Err(Error::value(
                name,
                format!("must have shape ({n},), got {}", shape_str(&shape)),
            ));
        }
        Ok(data)
    }
}

#[pymethods]
impl PySrwnn {
    #[new]
    #[pyo3(signature = (n_inputs, n_wavelons, *, seed=0, weights=None, d_min=1e-3, sensitivity_limit=1e8))]
    fn py_new(
        n_inputs: usize,
        n_wavelons: usize,
        seed: u64,
        weights: Option<&Bound<'_, PyAny>>,
        d_min: f64,
        sensitivity_limit: f64,
    ) -> Result<Self> {
        let cfg = make_config(d_min, sensitivity_limit)?;
        let given = match weights {
            Some(w) if !w.is_none() => {
                let (shape, data) = read_array("weights", w)?;
                if shape.len() != 1 {
                    return Err(Error::value(
                        "weights",
                        format!("must be 1-D, got shape {}", shape_str(&shape)),
                    ));
                }
                Some(data)
            }
            _ => None,
        };
        let init = match &given {
            Some(v) => Init::Given(v),
            None => Init::Random(seed),
        };
        Ok(Self {
            inner: NetCell::new(build_dyn(n_inputs, n_wavelons, init, cfg)?.0),
            norm: None,
        })
    }

    /// The paper's initial weights, eq. (58): 2 inputs (e4, de4), 2 product nodes.
    #[staticmethod]
    fn paper() -> Self {
        Self {
            inner: NetCell::new(Box::new(Srwnn::<f64, 2, 2>::paper())),
            norm: None,
        }
    }

    /// The network the tuned hybrid controller starts from: its offline-trained weights and
    /// network configuration (inputs: the tuned hybrid's input spec; output: times the tuned
    /// output scale, N).
    #[staticmethod]
    fn tuned() -> Result<Self> {
        let cfg = tuned_hybrid_config();
        let net = Srwnn::new(cfg.weights, cfg.net)
            .map_err(|e| Error::Runtime(format!("the tuned preset's network is invalid: {e}")))?;
        Ok(Self {
            inner: NetCell::new(Box::new(net)),
            norm: Some(NetworkNormalization::of(&Normalization {
                inputs: cfg.inputs,
                output_scale: cfg.output_scale,
            })),
        })
    }

    /// The little-endian weight blob (weights and configuration, no memory) in `dtype`
    /// ("f64" or "f32"); layout in docs/srwnn.md. Loaded by `from_bytes` here and by
    /// `Srwnn::from_le_bytes` in the firmware crate.
    #[pyo3(signature = (dtype="f64"))]
    fn to_bytes<'py>(&self, py: Python<'py>, dtype: &str) -> Result<Bound<'py, PyBytes>> {
        let blob = self.to_bytes_checked(parse_dtype(dtype)?, dtype)?;
        Ok(PyBytes::new(py, &blob))
    }

    /// The network of a weight blob written by `to_bytes` (any supported size, f32 or f64;
    /// f32 weights are widened exactly). Memory reset.
    #[staticmethod]
    fn from_bytes(data: &Bound<'_, PyAny>) -> Result<Self> {
        let bytes: Vec<u8> = if let Ok(b) = data.cast::<PyBytes>() {
            b.as_bytes().to_vec()
        } else if let Ok(b) = data.cast::<pyo3::types::PyByteArray>() {
            b.to_vec()
        } else if data.is_instance_of::<pyo3::types::PyMemoryView>() {
            // bytes(memoryview) copies the viewed bytes (any contiguity).
            let b = data
                .py()
                .get_type::<PyBytes>()
                .call1((data,))?
                .cast_into::<PyBytes>()
                .map_err(|_| Error::type_("data", "must be bytes-like"))?;
            b.as_bytes().to_vec()
        } else {
            return Err(Error::type_(
                "data",
                format!(
                    "must be bytes, bytearray or memoryview, got {}",
                    data.get_type().name()?
                ),
            ));
        };
        let h = BlobHeader::parse(&bytes).map_err(blob_err)?;
        let init = Init::Blob(&bytes, h.dtype);
        let (inner, norm) = build_dyn(h.n_inputs, h.n_wavelons, init, SrwnnConfig::default())
            .map_err(|e| match e {
                Error::Value(m) if m.starts_with("n_") => Error::value(
                    "data",
                    format!("holds a network of a size this build does not support: {m}"),
                ),
                other => other,
            })?;
        Ok(Self {
            inner: NetCell::new(inner),
            norm,
        })
    }

    /// Rust source declaring the weights as `pub const {name}:
    /// slidercrank_control::srwnn::Weights<{dtype}, NI, NW>` and the network configuration
    /// as `pub const {name}_CONFIG: slidercrank_control::srwnn::SrwnnConfig<{dtype}>`.
    #[pyo3(signature = (name, dtype="f64"))]
    fn to_rust(&self, name: &str, dtype: &str) -> Result<String> {
        check_rust_name(name)?;
        let dt = parse_dtype(dtype)?;
        // The same checks as the blob (finite, in range of the dtype).
        self.to_bytes_checked(dt, dtype)?;
        let net = self.inner.lock()?;
        let (ni, nw) = (net.n_inputs(), net.n_wavelons());
        let ty = dt.name();
        let cfg = net.config();
        let num = |v: f64| match dt {
            Dtype::F64 => format!("{v:?}"),
            Dtype::F32 => format!("{:?}", v as f32),
        };
        Ok(format!(
            "// SRWNN weights exported by slidercrank (SRWNN.to_rust): n_inputs = {ni}, n_wavelons = {nw}, {ty}.\n\
             // Flat order [a_k, m_jk, d_jk, theta_jk, w_j], j major; the values are bit-exact.\n\
             \n\
             /// Weights of the exported SRWNN ({ni} inputs, {nw} product nodes).\n\
             pub const {name}: slidercrank_control::srwnn::Weights<{ty}, {ni}, {nw}> =\n    slidercrank_control::srwnn::{body};\n\
             \n\
             /// Network configuration of the exported SRWNN.\n\
             pub const {name}_CONFIG: slidercrank_control::srwnn::SrwnnConfig<{ty}> =\n    slidercrank_control::srwnn::SrwnnConfig {{\n        d_min: {dmin},\n        sensitivity_limit: {lim},\n    }};\n",
            body = net.rust_literal(dt).replace('\n', "\n    "),
            dmin = num(cfg.d_min),
            lim = num(cfg.sensitivity_limit),
        ) + &match &self.norm {
            None => String::new(),
            Some(n) => {
                let list = |v: &[f64]| v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ");
                let feats = n
                    .features
                    .iter()
                    .map(|f| format!("slidercrank_control::hybrid::Feature::{}", f.rust_name()))
                    .collect::<Vec<_>>()
                    .join(",\n            ");
                format!(
                    "\n/// Input spec the exported SRWNN was trained with.\n\
                     pub const {name}_INPUTS: slidercrank_control::hybrid::InputSpec<{ty}, {ni}> =\n    slidercrank_control::hybrid::InputSpec {{\n        features: [\n            {feats},\n        ],\n        offset: [{off}],\n        scale: [{sc}],\n    }};\n\
                     \n/// Output scale the exported SRWNN was trained with, N per network unit.\n\
                     pub const {name}_OUTPUT_SCALE: {ty} = {os};\n",
                    off = list(&n.offset),
                    sc = list(&n.scale),
                    os = num(n.output_scale),
                )
            }
        })
    }

    /// Number of inputs N_i.
    #[getter]
    fn n_inputs(&self) -> Result<usize> {
        Ok(self.inner.lock()?.n_inputs())
    }

    /// Number of product nodes N_w (there are N_i * N_w wavelons).
    #[getter]
    fn n_wavelons(&self) -> Result<usize> {
        Ok(self.inner.lock()?.n_wavelons())
    }

    /// Length of the flat weight vector, N_i + 3 N_i N_w + N_w.
    #[getter]
    fn n_weights(&self) -> Result<usize> {
        Ok(self.inner.lock()?.n_weights())
    }

    /// Smallest allowed |d_jk| (dilation guard).
    #[getter]
    fn d_min(&self) -> Result<f64> {
        Ok(self.inner.lock()?.config().d_min)
    }

    /// Clip bound of the recurrent sensitivities of exact mode.
    #[getter]
    fn sensitivity_limit(&self) -> Result<f64> {
        Ok(self.inner.lock()?.config().sensitivity_limit)
    }

    /// A copy of the flat weight vector `[a_k, m_jk, d_jk, theta_jk, w_j]`.
    #[getter]
    fn get_weights<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray1<f64>>> {
        Ok(vec_to_py1(py, self.inner.lock()?.weights()))
    }

    /// Sets the weights (dilations below d_min in magnitude are raised to it, sign kept).
    /// The memory is kept: call reset() for a clean start.
    #[setter]
    fn set_weights(&self, value: &Bound<'_, PyAny>) -> Result<()> {
        let w = self.read_weights("weights", value)?;
        self.inner
            .lock()?
            .set_weights(&w)
            .map_err(|e| net_err("weights", e))
    }

    /// The memory phi_jk(n-1), shape (n_wavelons, n_inputs).
    #[getter]
    fn memory<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f64>>> {
        let net = self.inner.lock()?;
        let (m, _) = net.state();
        crate::arrays::rows_to_py(py, net.n_wavelons(), net.n_inputs(), m)
    }

    /// The recurrent sensitivities d phi_jk(n-1) / d(m_jk, d_jk, theta_jk), shape
    /// (n_wavelons, n_inputs, 3).
    #[getter]
    fn sensitivities<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray3<f64>>> {
        let net = self.inner.lock()?;
        let (_, s) = net.state();
        let a = numpy::ndarray::Array3::from_shape_vec((net.n_wavelons(), net.n_inputs(), 3), s)
            .map_err(|e| Error::Runtime(format!("internal shape error: {e}")))?;
        Ok(numpy::IntoPyArray::into_pyarray(a, py))
    }

    /// How many sensitivity entries were clipped since the last reset (non-zero: the exact
    /// gradient is no longer exact).
    #[getter]
    fn sensitivity_clips(&self) -> Result<u32> {
        Ok(self.inner.lock()?.sensitivity_clips())
    }

    /// Restores the recurrent state (memory (n_wavelons, n_inputs) and sensitivities
    /// (n_wavelons, n_inputs, 3)).
    fn set_state(&self, memory: &Bound<'_, PyAny>, sensitivities: &Bound<'_, PyAny>) -> Result<()> {
        let mut net = self.inner.lock()?;
        let (nw, ni) = (net.n_wavelons(), net.n_inputs());
        let (ms, m) = read_array("memory", memory)?;
        if ms != [nw, ni] {
            return Err(Error::value(
                "memory",
                format!("must have shape ({nw}, {ni}), got {}", shape_str(&ms)),
            ));
        }
        let (ss, s) = read_array("sensitivities", sensitivities)?;
        if ss != [nw, ni, 3] {
            return Err(Error::value(
                "sensitivities",
                format!("must have shape ({nw}, {ni}, 3), got {}", shape_str(&ss)),
            ));
        }
        net.set_state(&m, &s)
    }

    /// Zeroes the memory and the recurrent sensitivities.
    fn reset(&self) -> Result<()> {
        self.inner.lock()?.reset();
        Ok(())
    }

    /// Runs the network over `x` of shape (N, n_inputs), carrying the memory; returns y (N,).
    /// On an error the state is left as it was before the call.
    fn run<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let mut net = self.inner.lock()?;
        let ni = net.n_inputs();
        let (shape, data) = read_array("x", x)?;
        if shape.len() != 2 || shape[1] != ni {
            return Err(Error::value(
                "x",
                format!("must have shape (N, {ni}), got {}", shape_str(&shape)),
            ));
        }
        let y = if data.len() > 4096 {
            let inner: &mut dyn DynNet = &mut *net;
            py.detach(|| inner.run(&data))
        } else {
            net.run(&data)
        }
        .map_err(|e| net_err("x", e))?;
        Ok(vec_to_py1(py, y))
    }

    /// One more step like `run` for a single sample `x_n` (n_inputs,), returning
    /// `(y_n, dy_n/dW)`. mode "exact": through the whole sequence since reset();
    /// "truncated": phi(n-1) held fixed (the paper's eqs. 29-33 with the product rule).
    #[pyo3(signature = (x_n, mode="exact"))]
    fn gradient<'py>(
        &self,
        py: Python<'py>,
        x_n: &Bound<'py, PyAny>,
        mode: &str,
    ) -> Result<(f64, Bound<'py, PyArray1<f64>>)> {
        let mode = parse_mode(mode)?;
        let mut net = self.inner.lock()?;
        let ni = net.n_inputs();
        let (shape, data) = read_array("x_n", x_n)?;
        if shape != [ni] {
            return Err(Error::value(
                "x_n",
                format!("must have shape ({ni},), got {}", shape_str(&shape)),
            ));
        }
        let (y, g) = net.gradient(&data, mode).map_err(|e| net_err("x_n", e))?;
        Ok((y, vec_to_py1(py, g)))
    }

    /// Mean e^2/2 over sequences (each from a reset memory); the network is not changed.
    #[pyo3(signature = (x, y_target))]
    fn evaluate(&self, x: &Bound<'_, PyAny>, y_target: &Bound<'_, PyAny>) -> Result<f64> {
        let net = self.inner.lock()?;
        let seqs = read_sequences(x, y_target, net.n_inputs())?;
        net.evaluate(&seqs).map_err(train_err)
    }

    /// An independent copy (weights, configuration and state).
    fn copy(&self) -> Result<Self> {
        Ok(Self {
            inner: NetCell::new(self.inner.lock()?.boxed_clone()),
            norm: self.norm.clone(),
        })
    }

    /// The hybrid normalization the network carries (written into its blob, version 2), as a
    /// dict `features` (names), `offset`, `scale`, `output_scale` (N); None if it has none (a
    /// hybrid then takes its preset's).
    #[getter]
    fn input_spec<'py>(&self, py: Python<'py>) -> Result<Option<Bound<'py, PyDict>>> {
        let Some(n) = &self.norm else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        let names: Vec<&str> = n.features.iter().map(|f| f.name()).collect();
        d.set_item("features", names)?;
        d.set_item("offset", n.offset.clone())?;
        d.set_item("scale", n.scale.clone())?;
        d.set_item("output_scale", n.output_scale)?;
        Ok(Some(d))
    }

    /// A copy that carries the hybrid normalization `features` (one name per input), `offset`,
    /// `scale` (finite, scales non-zero) and `output_scale` (N, finite and > 0); `None` for
    /// every argument removes it.
    #[pyo3(signature = (features, offset, scale, output_scale))]
    fn with_input_spec(
        &self,
        features: Option<Vec<String>>,
        offset: Option<Vec<f64>>,
        scale: Option<Vec<f64>>,
        output_scale: Option<f64>,
    ) -> Result<Self> {
        let norm = match (features, offset, scale, output_scale) {
            (None, None, None, None) => None,
            (Some(f), Some(o), Some(s), Some(c)) => Some(parse_normalization(
                self.inner.lock()?.n_inputs(),
                &f,
                o,
                s,
                c,
            )?),
            _ => {
                return Err(Error::value(
                    "features",
                    "offset, scale and output_scale must be given together (or all None)",
                ))
            }
        };
        Ok(Self {
            inner: NetCell::new(self.inner.lock()?.boxed_clone()),
            norm,
        })
    }

    fn __copy__(&self) -> Result<Self> {
        self.copy()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Result<Self> {
        self.copy()
    }

    fn __repr__(&self) -> Result<String> {
        let net = self.inner.lock()?;
        Ok(format!(
            "SRWNN(n_inputs={}, n_wavelons={}, n_weights={})",
            net.n_inputs(),
            net.n_wavelons(),
            net.n_weights()
        ))
    }
}

/// Reads one 2-D `(N, ni)` input and 1-D `(N,)` target, or lists of them, or a 3-D
/// `(S, N, ni)` input with a 2-D `(S, N)` target.
fn read_sequences(
    x: &Bound<'_, PyAny>,
    y: &Bound<'_, PyAny>,
    ni: usize,
) -> Result<Vec<(Vec<f64>, Vec<f64>)>> {
    let is_seq =
        |o: &Bound<'_, PyAny>| o.is_instance_of::<PyList>() || o.is_instance_of::<PyTuple>();
    if is_seq(x) {
        if !is_seq(y) {
            return Err(Error::type_(
                "y_target",
                "must be a list of 1-D arrays when x is a list of sequences",
            ));
        }
        let xl: Vec<Bound<'_, PyAny>> = x.try_iter()?.collect::<PyResult<_>>()?;
        let yl: Vec<Bound<'_, PyAny>> = y.try_iter()?.collect::<PyResult<_>>()?;
        if xl.len() != yl.len() {
            return Err(Error::value(
                "y_target",
                format!("has {} sequences, x has {}", yl.len(), xl.len()),
            ));
        }
        if xl.is_empty() {
            return Err(Error::value("x", "must contain at least one sequence"));
        }
        let mut out = Vec::with_capacity(xl.len());
        for (i, (xo, yo)) in xl.iter().zip(&yl).enumerate() {
            let xn = format!("x[{i}]");
            let yn = format!("y_target[{i}]");
            let (xs, xd) = read_array(&xn, xo)?;
            let (ys, yd) = read_array(&yn, yo)?;
            if xs.len() != 2 || xs[1] != ni || xs[0] == 0 {
                return Err(Error::value(
                    &xn,
                    format!(
                        "must have shape (N, {ni}) with N >= 1, got {}",
                        shape_str(&xs)
                    ),
                ));
            }
            if ys != [xs[0]] {
                return Err(Error::value(
                    &yn,
                    format!("must have shape ({},), got {}", xs[0], shape_str(&ys)),
                ));
            }
            out.push((xd, yd));
        }
        return Ok(out);
    }
    let (xs, xd) = read_array("x", x)?;
    let (ys, yd) = read_array("y_target", y)?;
    match xs.as_slice() {
        [n, k] if *k == ni && *n > 0 => {
            if ys != [*n] {
                return Err(Error::value(
                    "y_target",
                    format!("must have shape ({n},), got {}", shape_str(&ys)),
                ));
            }
            Ok(vec![(xd, yd)])
        }
        [s, n, k] if *k == ni && *n > 0 && *s > 0 => {
            if ys != [*s, *n] {
                return Err(Error::value(
                    "y_target",
                    format!("must have shape ({s}, {n}), got {}", shape_str(&ys)),
                ));
            }
            Ok((0..*s)
                .map(|i| {
                    (
                        xd[i * n * ni..(i + 1) * n * ni].to_vec(),
                        yd[i * n..(i + 1) * n].to_vec(),
                    )
                })
                .collect())
        }
        _ => Err(Error::value(
            "x",
            format!(
                "must have shape (N, {ni}) or (S, N, {ni}) with N, S >= 1, or be a list of (N_i, {ni}) arrays; got {}",
                shape_str(&xs)
            ),
        )),
    }
}

fn parse_lr(lr: &Bound<'_, PyAny>) -> Result<LearningRates<f64>> {
    let check = |name: &str, v: f64| -> Result<f64> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(Error::value(
                name,
                format!("must be finite and >= 0, got {v}"),
            ))
        }
    };
    if let Ok(d) = lr.cast::<PyDict>() {
        let mut out = [None; 5];
        let names = ["a", "m", "d", "theta", "w"];
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| Error::type_("lr", "keys must be strings"))?;
            let Some(i) = names.iter().position(|n| *n == key) else {
                return Err(Error::value(
                    "lr",
                    format!("has unknown key {key:?} (allowed: a, m, d, theta, w)"),
                ));
            };
            let x: f64 = v
                .extract()
                .map_err(|_| Error::type_(&format!("lr['{key}']"), "must be a number"))?;
            out[i] = Some(check(&format!("lr['{key}']"), x)?);
        }
        let get = |i: usize| {
            out[i].ok_or_else(|| Error::value("lr", format!("is missing the key '{}'", names[i])))
        };
        return Ok(LearningRates {
            a: get(0)?,
            m: get(1)?,
            d: get(2)?,
            theta: get(3)?,
            w: get(4)?,
        });
    }
    let x: f64 = lr.extract().map_err(|_| {
        Error::type_(
            "lr",
            "must be a number or a dict with keys a, m, d, theta, w",
        )
    })?;
    Ok(LearningRates::uniform(check("lr", x)?))
}

/// Trains `net` in place over sequences (see `slidercrank.train`). Releases the GIL while Rust
/// works; `callback(epoch, loss)` is called after every epoch (with the GIL) and may return
/// False to stop. Returns the per-epoch loss history (mean e^2/2, online).
#[pyfunction]
#[pyo3(signature = (net, x, y_target, *, epochs=200, lr=None, mode="exact", optimizer="sgd",
    momentum=0.9, beta1=0.9, beta2=0.999, eps=1e-8, shuffle=true, seed=0, callback=None))]
#[allow(clippy::too_many_arguments)]
fn train_srwnn<'py>(
    py: Python<'py>,
    net: &Bound<'py, PySrwnn>,
    x: &Bound<'py, PyAny>,
    y_target: &Bound<'py, PyAny>,
    epochs: usize,
    lr: Option<&Bound<'py, PyAny>>,
    mode: &str,
    optimizer: &str,
    momentum: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    shuffle: bool,
    seed: u64,
    callback: Option<Py<PyAny>>,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let mode = parse_mode(mode)?;
    let lr = match lr {
        Some(l) if !l.is_none() => parse_lr(l)?,
        _ => LearningRates::uniform(0.01),
    };
    let in01 = |name: &str, v: f64| -> Result<f64> {
        if (0.0..1.0).contains(&v) {
            Ok(v)
        } else {
            Err(Error::value(name, format!("must be in [0, 1), got {v}")))
        }
    };
    let optimizer = match optimizer {
        "sgd" => OptimizerKind::Sgd,
        "momentum" => OptimizerKind::Momentum {
            beta: in01("momentum", momentum)?,
        },
        "adam" => OptimizerKind::Adam {
            beta1: in01("beta1", beta1)?,
            beta2: in01("beta2", beta2)?,
            eps: positive("eps", eps)?,
        },
        other => {
            return Err(Error::value(
                "optimizer",
                format!("must be 'sgd', 'momentum' or 'adam', got {other:?}"),
            ))
        }
    };
    let cfg = TrainConfig {
        epochs,
        lr,
        mode,
        optimizer,
        shuffle,
        seed,
    };
    let cell = net.get();
    let mut guard = cell.inner.lock()?;
    let seqs = read_sequences(x, y_target, guard.n_inputs())?;
    let inner: &mut dyn DynNet = &mut *guard;
    let mut py_err: Option<PyErr> = None;
    let result = py.detach(|| {
        let mut on_epoch = |epoch: usize, loss: f64| -> bool {
            Python::attach(|py| {
                if let Err(e) = py.check_signals() {
                    py_err = Some(e);
                    return false;
                }
                match &callback {
                    None => true,
                    Some(cb) => match cb.call1(py, (epoch, loss)) {
                        // Only an explicit False stops training.
                        Ok(r) => {
                            let r = r.bind(py);
                            !r.is_instance_of::<pyo3::types::PyBool>()
                                || r.extract::<bool>().unwrap_or(true)
                        }
                        Err(e) => {
                            py_err = Some(e);
                            false
                        }
                    },
                }
            })
        };
        inner.train(&seqs, &cfg, &mut on_epoch)
    });
    if let Some(e) = py_err {
        return Err(Error::Python(e));
    }
    let report = result.map_err(train_err)?;
    Ok(vec_to_py1(py, report.loss))
}

/// The named input specs of `hybrid_teacher_data`: what the hybrid preset of that name feeds
/// its network (input spec, output scale, sliding-surface slope, observer).
const INPUT_SPECS: &str = "'tuned' (the tuned hybrid: 5 scaled inputs e4, de4, a_d, da_d, dda_d; \
output scale 10 N) or 'paper' (the paper's hybrid: e4, de4 in SI units; output scale 1 N)";

/// The inputs and targets of teacher runs as the hybrid of a preset sees them: rows of
/// `(runs * N * NI)` inputs and `(runs * N)` targets (force / output scale).
fn hybrid_xy<const NI: usize>(
    runs: &[train::TeacherRun],
    spec: &slidercrank_control::hybrid::InputSpec<f64, NI>,
    lambda: f64,
    output_scale: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n: usize = runs.iter().map(|r| r.samples.len()).sum();
    let mut x = Vec::with_capacity(n * NI);
    let mut y = Vec::with_capacity(n);
    for r in runs {
        for s in &r.samples {
            x.extend_from_slice(&train::hybrid_inputs(spec, lambda, s));
            y.push(s.force / output_scale);
        }
    }
    (x, y)
}

/// The references of the teacher runs and whether they came as a list (for the messages):
/// `None` is the paper's sine on `mech` (full stroke, offset = amplitude = stroke / 2, which is
/// the paper's `0.3 sin(2.5133 t) + 0.3` m on the paper's mechanism, at 2.5133 rad/s); one
/// reference serves every run; a list or tuple must hold one per run. Each is checked against
/// `mech` here, so that the error names it (`reference[3]: ...`).
fn teacher_references(
    reference: Option<&Bound<'_, PyAny>>,
    runs: usize,
    mech: &SliderCrank<f64>,
) -> Result<(Vec<ReferenceSpec>, bool)> {
    let (refs, listed) = match reference {
        None => {
            let half = 0.5 * mech.stroke();
            let sine = slidercrank_control::reference::SineReference {
                offset: half,
                amplitude: half,
                ..slidercrank_control::reference::SineReference::paper()
            };
            (vec![ReferenceSpec::Sine(sine)], false)
        }
        Some(r) if r.is_none() => return teacher_references(None, runs, mech),
        Some(r) if r.is_instance_of::<PyList>() || r.is_instance_of::<PyTuple>() => {
            let items: Vec<Bound<'_, PyAny>> = r.try_iter()?.collect::<PyResult<_>>()?;
            if items.len() != runs {
                return Err(Error::value(
                    "reference",
                    format!(
                        "must be one reference or a list of one per run ({runs} for runs={runs}),                          got a list of {}",
                        items.len()
                    ),
                ));
            }
            let refs = items
                .iter()
                .enumerate()
                .map(|(i, o)| extract_reference(&format!("reference[{i}]"), o))
                .collect::<Result<Vec<_>>>()?;
            (refs, true)
        }
        Some(r) => (vec![extract_reference("reference", r)?], false),
    };
    for (i, r) in refs.iter().enumerate() {
        r.validate(mech).map_err(|e| reference_err(i, listed, e))?;
    }
    Ok((refs, listed))
}

/// A reference that does not fit the mechanism: `reference: ...` or `reference[i]: ...`.
fn reference_err(
    index: usize,
    listed: bool,
    e: slidercrank_control::reference::ReferenceError,
) -> Error {
    let name = if listed {
        format!("reference[{index}]")
    } else {
        "reference".to_owned()
    };
    Error::Value(format!("{name}: {e}"))
}

/// `(x, y, inertia_scale)` of [`hybrid_teacher_data`].
type TeacherArrays<'py> = (
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Option<Bound<'py, PyDict>>,
);

/// A data set too large because of `runs` (one run of `t_final` fits) is an error naming
/// `runs` (the generator names `t_final` for both).
fn teacher_size_check(runs: usize, t_final: f64, dt: f64) -> Result<()> {
    if !(t_final.is_finite() && dt.is_finite() && dt > 0.0 && t_final >= dt) {
        return Ok(());
    }
    let per_run = (t_final / dt).round();
    let total = per_run * runs as f64;
    if per_run <= train::MAX_TEACHER_SAMPLES && total > train::MAX_TEACHER_SAMPLES {
        return Err(Error::value(
            "runs",
            format!(
                "= {runs} with t_final = {t_final} s at dt = {dt} s gives {total:.3e} samples, \
                 more than the {:.0e} over all runs teacher data may hold (about 250 bytes \
                 each): use fewer runs or a shorter t_final",
                train::MAX_TEACHER_SAMPLES
            ),
        ));
    }
    Ok(())
}

/// The recorded samples of teacher runs as arrays of shape (runs, N) (and (runs, N, 4) for the
/// measured positions and estimated velocities), SI units.
fn teacher_record<'py>(py: Python<'py>, runs: &[train::TeacherRun]) -> Result<Bound<'py, PyDict>> {
    let r = runs.len();
    let n = runs.first().map_or(0, |x| x.samples.len());
    let shape_err =
        |e: numpy::ndarray::ShapeError| Error::Runtime(format!("internal shape error: {e}"));
    let col = |f: &dyn Fn(&train::TeacherSample) -> f64| -> Result<Bound<'py, PyArray2<f64>>> {
        let v: Vec<f64> = runs.iter().flat_map(|x| x.samples.iter().map(f)).collect();
        let a = numpy::ndarray::Array2::from_shape_vec((r, n), v).map_err(shape_err)?;
        Ok(numpy::IntoPyArray::into_pyarray(a, py))
    };
    let vec4 =
        |f: &dyn Fn(&train::TeacherSample) -> [f64; 4]| -> Result<Bound<'py, PyArray3<f64>>> {
            let v: Vec<f64> = runs
                .iter()
                .flat_map(|x| x.samples.iter().flat_map(f))
                .collect();
            let a = numpy::ndarray::Array3::from_shape_vec((r, n, 4), v).map_err(shape_err)?;
            Ok(numpy::IntoPyArray::into_pyarray(a, py))
        };
    let d = PyDict::new(py);
    d.set_item("t", col(&|s| s.t)?)?;
    d.set_item("a_ref", col(&|s| s.reference.a)?)?;
    d.set_item("da_ref", col(&|s| s.reference.da)?)?;
    d.set_item("dda_ref", col(&|s| s.reference.dda)?)?;
    d.set_item("theta1_ref", col(&|s| s.reference.theta1)?)?;
    d.set_item("omega1_ref", col(&|s| s.reference.omega1)?)?;
    d.set_item("alpha1_ref", col(&|s| s.reference.alpha1)?)?;
    d.set_item("a", col(&|s| s.a)?)?;
    d.set_item("da", col(&|s| s.da)?)?;
    d.set_item("theta1", col(&|s| s.theta)?)?;
    d.set_item("omega1", col(&|s| s.omega)?)?;
    d.set_item("force", col(&|s| s.force)?)?;
    d.set_item("q_meas", vec4(&|s| s.q_meas.into())?)?;
    d.set_item("qd_hat", vec4(&|s| s.qd_hat.into())?)?;
    Ok(d)
}

/// Closed-loop data of a mechanism under the model-based teacher, as network inputs of a hybrid
/// preset (see `slidercrank.teacher_data`): returns `(x, y, inertia_scale, record)` with x of
/// shape (runs, N, n_inputs), y (runs, N) in units of the preset's output scale, the plant's
/// inertia factor of every run, and with `record=True` the recorded samples (else None).
#[pyfunction]
#[pyo3(signature = (*, mech=None, reference=None, inputs="tuned", runs=8, t_final=5.0, dt=1e-3,
    inertia_range=(0.7, 1.3), noise_std=None, observer=true, theta0_offset=0.1,
    omega0_offset=0.5, kp=400.0, kv=40.0, delta=0.02, force_limit=200.0, seed=0, record=false,
    input_spec=None))]
#[allow(clippy::too_many_arguments)]
fn hybrid_teacher_data<'py>(
    py: Python<'py>,
    mech: Option<PyRef<'py, PySliderCrank>>,
    reference: Option<&Bound<'py, PyAny>>,
    inputs: &str,
    runs: usize,
    t_final: f64,
    dt: f64,
    inertia_range: (f64, f64),
    noise_std: Option<&Bound<'py, PyAny>>,
    observer: bool,
    theta0_offset: f64,
    omega0_offset: f64,
    kp: f64,
    kv: f64,
    delta: f64,
    force_limit: f64,
    seed: u64,
    record: bool,
    input_spec: Option<&Bound<'py, PyDict>>,
) -> Result<TeacherArrays<'py>> {
    let nominal = mech.map(|m| m.inner).unwrap_or_else(SliderCrank::paper);
    let noise = match noise_std {
        None => [0.0; 4],
        Some(v) if v.is_none() => [0.0; 4],
        Some(v) => {
            let (shape, d) = read_array("noise_std", v)?;
            let four = match (shape.as_slice(), d.as_slice()) {
                ([], [s]) | ([1], [s]) => [*s; 4],
                ([4], _) => [d[0], d[1], d[2], d[3]],
                _ => {
                    return Err(Error::value(
                        "noise_std",
                        format!(
                            "must be one value or four (rad, rad, rad, m), got shape {}",
                            shape_str(&shape)
                        ),
                    ))
                }
            };
            if let Some(sd) = four.iter().find(|v| **v < 0.0) {
                return Err(Error::value("noise_std", format!("must be >= 0, got {sd}")));
            }
            four
        }
    };
    let (lambda, mut output_scale, mut obs_cfg) = match inputs {
        "tuned" => {
            let c = tuned_hybrid_config();
            (c.smc.lambda, c.output_scale, ObserverConfig::tuned())
        }
        "paper" => {
            let c = slidercrank_control::hybrid::HybridConfig::<f64, 2, 2>::paper();
            (c.smc.lambda, c.output_scale, ObserverConfig::paper())
        }
        other => {
            return Err(Error::value(
                "inputs",
                format!("must be {INPUT_SPECS}, got {other:?}"),
            ))
        }
    };
    obs_cfg.model = nominal;
    // A normalization of the caller's (a design's): its inputs and output scale replace the
    // preset's; the sliding-surface slope and the observer stay the preset's.
    let custom = match input_spec {
        None => None,
        Some(d) => {
            let item = |k: &str| -> Result<Bound<'py, PyAny>> {
                d.get_item(k)?
                    .ok_or_else(|| Error::value("input_spec", format!("needs the key {k:?}")))
            };
            let f: Vec<String> = item("features")?.extract()?;
            let n = parse_normalization(
                f.len(),
                &f,
                item("offset")?.extract()?,
                item("scale")?.extract()?,
                item("output_scale")?.extract()?,
            )?;
            if n.features.len() != 5 {
                return Err(Error::value(
                    "input_spec",
                    format!("must have 5 inputs, got {}", n.features.len()),
                ));
            }
            output_scale = n.output_scale;
            n.to_normalization::<5>()
        }
    };
    teacher_size_check(runs, t_final, dt)?;
    let (references, listed) = teacher_references(reference, runs, &nominal)?;
    let mut cfg = TeacherDataConfig {
        nominal,
        references,
        runs,
        t_final,
        dt,
        inertia_scale: inertia_range,
        theta0_offset,
        omega0_offset,
        seed,
        noise_std: noise,
        observer: observer.then_some(obs_cfg),
        ..TeacherDataConfig::default()
    };
    cfg.teacher.kp = kp;
    cfg.teacher.kv = kv;
    cfg.teacher.delta = delta;
    cfg.teacher.force_limit = force_limit;
    let name = inputs.to_owned();
    let (out, (x, y), ni) = py
        .detach(|| -> core::result::Result<_, TrainError> {
            let out = train::generate_teacher_runs(&cfg)?;
            let (xy, ni) = if let Some(n) = &custom {
                (hybrid_xy(&out, &n.inputs, lambda, output_scale), 5)
            } else if name == "tuned" {
                let spec = slidercrank_control::hybrid::InputSpec::<f64, 5>::extended();
                (hybrid_xy(&out, &spec, lambda, output_scale), 5)
            } else {
                let spec = slidercrank_control::hybrid::InputSpec::<f64, 2>::paper();
                (hybrid_xy(&out, &spec, lambda, output_scale), 2)
            };
            Ok((out, xy, ni))
        })
        .map_err(|e| match e {
            TrainError::Reference { index, error } => reference_err(index, listed, error),
            TrainError::InvalidConfig(n) => {
                let n = match n.trim_start_matches("teacher.") {
                    "inertia_scale" => "inertia_range",
                    other => other,
                };
                Error::value(n, expected(n))
            }
            other => train_err(other),
        })?;
    let n = out.first().map_or(0, |r| r.samples.len());
    let xa = numpy::ndarray::Array3::from_shape_vec((out.len(), n, ni), x)
        .map_err(|e| Error::Runtime(format!("internal shape error: {e}")))?;
    let ya = numpy::ndarray::Array2::from_shape_vec((out.len(), n), y)
        .map_err(|e| Error::Runtime(format!("internal shape error: {e}")))?;
    Ok((
        numpy::IntoPyArray::into_pyarray(xa, py),
        numpy::IntoPyArray::into_pyarray(ya, py),
        vec_to_py1(py, out.iter().map(|r| r.inertia_scale).collect()),
        if record {
            Some(teacher_record(py, &out)?)
        } else {
            None
        },
    ))
}

/// The hybrid's normalization derived from a mechanism, the reference family's characteristic
/// frequency `omega` (rad/s) and the actuator limit `force_limit` (N), as a dict `features`,
/// `offset`, `scale`, `output_scale` and `force_rms` (the RMS inverse-dynamics force of the
/// design reference, N); equations in docs/normalization.md.
#[pyfunction]
#[pyo3(signature = (mech=None, *, omega=2.5133, force_limit=40.0, error_fraction=1.0/600.0,
    error_rate=10.0))]
fn hybrid_normalization<'py>(
    py: Python<'py>,
    mech: Option<PyRef<'py, PySliderCrank>>,
    omega: f64,
    force_limit: f64,
    error_fraction: f64,
    error_rate: f64,
) -> Result<Bound<'py, PyDict>> {
    use slidercrank_control::hybrid::normalization as hn;
    let mech = mech.map(|m| m.inner).unwrap_or_else(SliderCrank::paper);
    positive("omega", omega)?;
    positive("error_fraction", error_fraction)?;
    positive("error_rate", error_rate)?;
    if force_limit.is_nan() || force_limit <= 0.0 {
        return Err(Error::value(
            "force_limit",
            format!("must be > 0 (inf: none), got {force_limit}"),
        ));
    }
    let env = hn::ReferenceEnvelope::full_stroke(&mech, omega);
    let rules = hn::NormalizationRules {
        error_fraction,
        error_rate,
        ..Default::default()
    };
    let n = hn::derive(&mech, &env, force_limit, &rules)
        .map_err(|e| Error::value("mech", format!("gives no normalization: {e}")))?;
    let d = PyDict::new(py);
    let names: Vec<&str> = n.inputs.features.iter().map(|f| f.name()).collect();
    d.set_item("features", names)?;
    d.set_item("offset", n.inputs.offset.to_vec())?;
    d.set_item("scale", n.inputs.scale.to_vec())?;
    d.set_item("output_scale", n.output_scale)?;
    d.set_item(
        "force_rms",
        hn::inverse_dynamics_rms(&mech, &env.design_reference(), rules.force_samples),
    )?;
    Ok(d)
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(hybrid_normalization, m)?)?;
    m.add_class::<PySrwnn>()?;
    m.add_function(wrap_pyfunction!(train_srwnn, m)?)?;
    m.add_function(wrap_pyfunction!(hybrid_teacher_data, m)?)?;
    m.add("SRWNN_SUPPORTED_N_INPUTS", SUPPORTED_NI)?;
    m.add("SRWNN_SUPPORTED_N_WAVELONS", SUPPORTED_NW)?;
    Ok(())
}
