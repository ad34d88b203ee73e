// Designed by `slidercrank design` (seed 5, 2 trials per controller)
// for the mechanism of mech.toml; generated, do not edit.

// SRWNN weights exported by slidercrank (SRWNN.to_rust): n_inputs = 5, n_wavelons = 8, f32.
// Flat order [a_k, m_jk, d_jk, theta_jk, w_j], j major; the values are bit-exact.

/// Weights of the exported SRWNN (5 inputs, 8 product nodes).
pub const DESIGN_WEIGHTS: slidercrank_control::srwnn::Weights<f32, 5, 8> =
    slidercrank_control::srwnn::Weights {
        a: [0.11362567, 0.13285586, -0.01430836, -0.07323879, -0.15742402],
        m: [
            [-0.22290613, -0.1652302, -0.92745805, -0.8941854, 0.98893327],
            [0.32891282, -0.555489, -0.15268868, 0.970419, 0.8201521],
            [0.68997616, -0.21172574, -0.01648407, 0.35915244, -0.8567105],
            [0.10488747, -0.44198173, 0.7677062, -0.8527236, 0.3518202],
            [0.7438803, -0.5493195, 0.8027749, 0.7474228, -0.956372],
            [0.420336, -1.0029742, 0.0031583535, -0.13628614, -0.59986645],
            [-0.3661527, 0.6285764, -0.382482, -0.7233507, 0.39860612],
            [-0.112500474, 0.6071818, -0.5357388, -0.38063338, 0.6072592],
        ],
        d: [
            [2.0248232, 2.0234702, 1.4546945, 1.0339683, 2.8769712],
            [1.1461694, 2.6643672, 1.7096304, 2.877396, 1.7725192],
            [2.8716912, 2.1110108, 1.4812443, 2.4812088, 2.3468642],
            [2.3850915, 1.9442414, 1.4599435, 2.2991023, 1.2141099],
            [2.3810508, 2.2673771, 1.7494041, 2.593814, 1.3839334],
            [1.7755269, 2.5905473, 1.7558821, 2.4210913, 2.2197423],
            [2.866089, 2.9674208, 2.431451, 2.6013596, 1.3068374],
            [2.416715, 2.686162, 1.7948982, 2.097381, 1.9509541],
        ],
        theta: [
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
        ],
        w: [0.44773343, -0.20801933, -0.09957443, -0.48230687, -0.08315124, 0.1370056, 0.45078853, 0.43273845],
    };

/// Network configuration of the exported SRWNN.
pub const DESIGN_WEIGHTS_CONFIG: slidercrank_control::srwnn::SrwnnConfig<f32> =
    slidercrank_control::srwnn::SrwnnConfig {
        d_min: 0.001,
        sensitivity_limit: 100000000.0,
    };

/// Input spec the exported SRWNN was trained with.
pub const DESIGN_WEIGHTS_INPUTS: slidercrank_control::hybrid::InputSpec<f32, 5> =
    slidercrank_control::hybrid::InputSpec {
        features: [
            slidercrank_control::hybrid::Feature::E4,
            slidercrank_control::hybrid::Feature::De4,
            slidercrank_control::hybrid::Feature::RefPos,
            slidercrank_control::hybrid::Feature::RefVel,
            slidercrank_control::hybrid::Feature::RefAcc,
        ],
        offset: [0.0, 0.0, 0.3, 0.0, 0.0],
        scale: [1000.0, 100.0, 3.3333333, 1.3262775, 0.52770364],
    };

/// Output scale the exported SRWNN was trained with, N per network unit.
pub const DESIGN_WEIGHTS_OUTPUT_SCALE: f32 = 10.0;


/// The designed hybrid's tuned settings (schema names, SI units).
pub const HYBRID_BOUNDARY_LAYER: f32 = 0.5699447_f32;
pub const HYBRID_E_MODIFICATION: f32 = 21.036093_f32;
pub const HYBRID_KA: f32 = 13.690837_f32;
pub const HYBRID_KB: f32 = 67.12381_f32;
pub const HYBRID_LAMBDA: f32 = 13.898129_f32;
pub const HYBRID_OUTPUT_SCALE: f32 = 29.98338_f32;
pub const HYBRID_RATE_A: f32 = 276729.8_f32;
pub const HYBRID_RATE_D: f32 = 115.779434_f32;
pub const HYBRID_RATE_M: f32 = 27.988232_f32;
pub const HYBRID_RATE_THETA: f32 = 11.848734_f32;
pub const HYBRID_RATE_W: f32 = 15388.702_f32;
pub const HYBRID_SIGMA: f32 = 0.003657326_f32;

/// The complete designed configuration, in `f32`: the hybrid (its network, gains,
/// adaptation law and force limit) and its observer, both on the design's nominal
/// mechanism; the same values as `design.h`'s `SC_DESIGN`. Build the controller with
/// `ObservedController::new(observer, Hybrid::new(hybrid)?)`.
pub fn design_config() -> Result<(slidercrank_control::hybrid::HybridConfig<f32, 5, 8>, slidercrank_control::observer::ObserverConfig<f32>), slidercrank_control::control::ConfigError> {
    use slidercrank_control as sc;
    let model = sc::model::SliderCrank::new(sc::model::Params { m1: 2.0_f32, m2: 1.5_f32, m3: 0.8_f32, l1: 0.3_f32, l2: 0.5_f32, lc1: 0.15_f32, lc2: 0.25_f32, izz1: 0.1_f32, izz2: 0.12_f32, izz3: 0.1_f32, gravity: 0.0_f32 })
        .map_err(sc::control::ConfigError::Model)?;
    let hybrid = sc::hybrid::HybridConfig {
        smc: sc::smc::SmcConfig { lambda: 13.898129_f32, ka: 13.690837_f32, kb: 67.12381_f32, law: sc::smc::SlidingLaw::Usual, switching: sc::observer::Switching::Saturation { boundary_layer: 0.5699447_f32 }, ds4_filter: 0.005_f32, force_limit: sc::control::ForceLimit::new(40.0_f32).ok_or(sc::control::ConfigError::NotPositive("force_limit"))?, lambda_i: 0.0_f32, integral_limit: sc::smc::DEFAULT_INTEGRAL_LIMIT as f32 },
        model,
        weights: DESIGN_WEIGHTS,
        net: DESIGN_WEIGHTS_CONFIG,
        inputs: DESIGN_WEIGHTS_INPUTS,
        output_scale: 29.98338_f32,
        adaptation: sc::hybrid::Adaptation { enabled: true, rates: sc::srwnn::PerGroup { a: 276729.8_f32, m: 27.988232_f32, d: 115.779434_f32, theta: 11.848734_f32, w: 15388.702_f32 }, gradient: sc::srwnn::GradientMode::Exact, sigma: 0.003657326_f32, radius: 30.0_f32, s4_dead_zone: 0.0001_f32, s4_limit: 0.05_f32, normalize: true, freeze_when_saturated: false, freeze_delay: 0.0_f32, s4_filter: 0.0_f32, e_modification: 21.036093_f32, authority_weighting: false },
    };
    let observer = sc::observer::ObserverConfig {
        model,
        k0: [0.5_f32, 0.5_f32, 0.5_f32, 0.5_f32],
        k1: [2500.0_f32, 2500.0_f32, 2500.0_f32, 2500.0_f32],
        lp: [100.0_f32, 100.0_f32, 100.0_f32, 100.0_f32],
        switching: sc::observer::Switching::Saturation { boundary_layer: 0.001_f32 },
        model_term: sc::observer::ModelTerm::Constrained,
        projection: sc::observer::VelocityProjection::Tangent,
        ki: [0.0_f32, 0.0_f32, 0.0_f32, 0.0_f32],
        gate: sc::observer::Gate { enabled: true, closure: 0.06_f32, innovation_theta: 0.05_f32, innovation_a: 0.005_f32, reacquire_after: 0.05_f32, arm_after: 0.2_f32 },
    };
    Ok((hybrid, observer))
}
