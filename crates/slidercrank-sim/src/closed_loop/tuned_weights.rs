//! Placeholder until the first training run (see `examples/train_hybrid.rs`).

use slidercrank_control::srwnn::Weights;

/// The weights.
pub const TUNED_WEIGHTS: Weights<f64, 5, 8> = Weights {
    a: [0.0; 5],
    m: [[0.0; 5]; 8],
    d: [[1.0; 5]; 8],
    theta: [[0.0; 5]; 8],
    w: [0.0; 8],
};
