use super::*;

/// The projected sine, cosine and secant stay those of the integrated angle (to 1e-14)
/// over many samples, at crank speeds on both sides of the rotation's range limit.
#[test]
fn projection_tracks_the_angle() {
    let model = SliderCrank::<f64>::paper();
    for (omega, dt) in [(-2.5, 1e-3), (40.0, 1e-3), (-150.0, 1e-3), (3.0, 0.05)] {
        let mut plant = Plant::new(model, PlantConfig::default()).unwrap();
        plant.set_state(0.4, omega).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..3000 {
            plant.step(5.0 * (k as f64 * 0.01).sin(), dt).unwrap();
            let (s, co) = plant.theta().sin_cos();
            worst = worst
                .max((plant.y[2] - s).abs())
                .max((plant.y[3] - co).abs())
                .max((plant.y[4] - model.rod_secant(s)).abs());
        }
        assert!(worst < 1e-14, "omega {omega}, dt {dt}: {worst:e}");
    }
}

/// The plant's positions, velocities and energy equal the model's kinematics and its
/// four-coordinate energy.
#[test]
fn sample_matches_model_kinematics_and_energy() {
    let model = SliderCrank::<f64>::paper();
    let mut plant = Plant::new(model, PlantConfig::default()).unwrap();
    for k in -300..=300 {
        let theta = k as f64 * 0.0217;
        let omega = 3.0 * (k as f64 * 0.1).sin();
        plant.set_state(theta, omega).unwrap();
        let (q, qd) = model.state_from_reduced(theta, omega);
        let (pq, pqd) = plant.state();
        assert!((pq - q).amax() < 1e-15, "q at {theta}");
        assert!((pqd - qd).amax() < 1e-14, "qd at {theta}");
        let e = model.energy(&q, &qd);
        assert!(
            (plant.energy() - e).abs() < 1e-14 * e.max(1.0),
            "E at {theta}"
        );
        let acc = model.reduced_acceleration(theta, omega, 2.5, 0.0);
        assert!((plant.acceleration(2.5) - acc).abs() < 1e-13 * acc.abs().max(1.0));
    }
}
