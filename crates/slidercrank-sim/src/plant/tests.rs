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

/// The memory room comes from the process's own cgroup and its ancestors (v2 and v1), not
/// from the root of the hierarchy.
#[test]
fn cgroup_room_reads_the_own_cgroup_and_its_ancestors() {
    let root = std::env::temp_dir().join(format!("slidercrank-cgroup-{}", std::process::id()));
    let write = |rel: &str, text: &str| {
        let p = root.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    // v2: the root has no limit; the job's slice allows 3 GB with 1 GB used; the process's
    // own cgroup allows 8 GB with 0.5 GB used: the slice's 2 GB room applies.
    write("memory.max", "max\n");
    write("memory.current", "40000000000\n");
    write("job.slice/memory.max", "3000000000\n");
    write("job.slice/memory.current", "1000000000\n");
    write("job.slice/run-7.scope/memory.max", "8000000000\n");
    write("job.slice/run-7.scope/memory.current", "500000000\n");
    assert_eq!(
        cgroup_room("0::/job.slice/run-7.scope\n", &root),
        Some(2_000_000_000)
    );
    // Only the root (as before this fix): no limit there, so none found.
    assert_eq!(cgroup_room("0::/\n", &root), None);
    // v1: the memory controller's line names the cgroup.
    write("memory/api/7/memory.limit_in_bytes", "1000000000\n");
    write("memory/api/7/memory.usage_in_bytes", "250000000\n");
    let v1 = "9:name=systemd:/\n4:memory:/api/7\n1:cpu:/\n";
    assert_eq!(cgroup_room(v1, &root), Some(750_000_000));
    assert_eq!(cgroup_room("garbage", &root), None);
    std::fs::remove_dir_all(&root).unwrap();
}
