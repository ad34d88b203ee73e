/* Designed by `slidercrank design` (seed 5, 2 trials per controller)
 * for the mechanism of mech.toml; generated, do not edit. */
#ifndef SLIDERCRANK_DESIGN_H
#define SLIDERCRANK_DESIGN_H

#include <math.h>
#include "slidercrank.h"

/* The designed observer + hybrid controller (f32): sc_design_init(state, size,
 * &SC_DESIGN). Flat weights [a_k, m_jk, d_jk, theta_jk, w_j], j major; input
 * x_i = (feature_i - offset_i) * scale_i, feature codes as the weight blob's. */
static const ScDesign SC_DESIGN = {
    .version = SC_DESIGN_VERSION,
    .n_inputs = 5,
    .n_wavelons = 8,
    .m1_kg = 2.0f,
    .m2_kg = 1.5f,
    .m3_kg = 0.8f,
    .l1_m = 0.3f,
    .l2_m = 0.5f,
    .lc1_m = 0.15f,
    .lc2_m = 0.25f,
    .izz1_kg_m2 = 0.1f,
    .izz2_kg_m2 = 0.12f,
    .izz3_kg_m2 = 0.1f,
    .gravity_m_s2 = 0.0f,
    .lambda_1_s = 13.898129f,
    .ka_n = 13.690837f,
    .kb_n_s_m = 67.12381f,
    .boundary_layer_m_s = 0.5699447f,
    .paper_literal = 0,
    .ds4_filter_s = 0.005f,
    .force_limit_n = 40.0f,
    .weights = {0.11362567f, 0.13285586f, -0.01430836f, -0.07323879f, -0.15742402f, -0.22290613f, -0.1652302f, -0.92745805f, -0.8941854f, 0.98893327f, 0.32891282f, -0.555489f, -0.15268868f, 0.970419f, 0.8201521f, 0.68997616f, -0.21172574f, -0.01648407f, 0.35915244f, -0.8567105f, 0.10488747f, -0.44198173f, 0.7677062f, -0.8527236f, 0.3518202f, 0.7438803f, -0.5493195f, 0.8027749f, 0.7474228f, -0.956372f, 0.420336f, -1.0029742f, 0.0031583535f, -0.13628614f, -0.59986645f, -0.3661527f, 0.6285764f, -0.382482f, -0.7233507f, 0.39860612f, -0.112500474f, 0.6071818f, -0.5357388f, -0.38063338f, 0.6072592f, 2.0248232f, 2.0234702f, 1.4546945f, 1.0339683f, 2.8769712f, 1.1461694f, 2.6643672f, 1.7096304f, 2.877396f, 1.7725192f, 2.8716912f, 2.1110108f, 1.4812443f, 2.4812088f, 2.3468642f, 2.3850915f, 1.9442414f, 1.4599435f, 2.2991023f, 1.2141099f, 2.3810508f, 2.2673771f, 1.7494041f, 2.593814f, 1.3839334f, 1.7755269f, 2.5905473f, 1.7558821f, 2.4210913f, 2.2197423f, 2.866089f, 2.9674208f, 2.431451f, 2.6013596f, 1.3068374f, 2.416715f, 2.686162f, 1.7948982f, 2.097381f, 1.9509541f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.44773343f, -0.20801933f, -0.09957443f, -0.48230687f, -0.08315124f, 0.1370056f, 0.45078853f, 0.43273845f},
    .d_min = 0.001f,
    .sensitivity_limit = 100000000.0f,
    .input_features = {0, 1, 3, 4, 5},
    .input_offset = {0.0f, 0.0f, 0.3f, 0.0f, 0.0f},
    .input_scale = {1000.0f, 100.0f, 3.3333333f, 1.3262775f, 0.52770364f},
    .output_scale_n = 29.98338f,
    .adapt = 1,
    .rate_a = 276729.8f,
    .rate_m = 27.988232f,
    .rate_d = 115.779434f,
    .rate_theta = 11.848734f,
    .rate_w = 15388.702f,
    .exact_gradient = 1,
    .sigma_1_s = 0.003657326f,
    .radius = 30.0f,
    .dead_zone_m_s = 0.0001f,
    .s4_limit_m_s = 0.05f,
    .normalize = 1,
    .freeze_when_saturated = 0,
    .freeze_delay_s = 0.0f,
    .s4_filter_s = 0.0f,
    .e_modification_1_m = 21.036093f,
    .authority_weighting = 0,
    .observer_k0 = {0.5f, 0.5f, 0.5f, 0.5f},
    .observer_k1 = {2500.0f, 2500.0f, 2500.0f, 2500.0f},
    .observer_lp = {100.0f, 100.0f, 100.0f, 100.0f},
    .observer_ki = {0.0f, 0.0f, 0.0f, 0.0f},
    .observer_boundary_layer = 0.001f,
    .observer_model_term = 0,
    .observer_project = 1,
    .gate = 1,
    .gate_closure_m = 0.06f,
    .gate_theta_rad = 0.05f,
    .gate_a_m = 0.005f,
    .gate_reacquire_s = 0.05f,
    .gate_arm_s = 0.2f,
};

#endif /* SLIDERCRANK_DESIGN_H */
