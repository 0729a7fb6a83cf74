//! The seeded torque and sensor noise of the plant.

mod common;

use common::*;
use tompc_sim::{Plant, PlantConfig};

/// The noise is reproducible per seed, differs between seeds, and has the configured spread.
#[test]
fn torque_noise_is_seeded_and_has_the_configured_std() {
    let model = zero_gravity(&panda());
    let std = 0.3;
    let make = |seed: u64| {
        let mut cfg = PlantConfig::default();
        cfg.mismatch.torque_noise_std = std;
        cfg.mismatch.seed = seed;
        Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap()
    };
    let run = |plant: &mut Plant, steps: usize| {
        for _ in 0..steps {
            plant.step(&[0.0; 7]).unwrap();
            // no friction: the applied torque is the commanded one plus the noise
            assert_eq!(plant.tau_applied(), plant.torque_noise());
        }
        plant.state()
    };
    let (mut a, mut b, mut c) = (make(42), make(42), make(43));
    let (xa, xb, xc) = (run(&mut a, 300), run(&mut b, 300), run(&mut c, 300));
    assert_eq!(xa, xb, "same seed, bit-identical trajectory");
    assert!(max_abs_diff(&xa, &xc) > 1e-6, "different seeds must differ");
    assert!(max_abs_diff(&xa, &Q0) > 1e-6, "the noise moves the arm");
    // reset restarts the noise stream
    a.reset(&Q0, &[0.0; 7]).unwrap();
    assert_eq!(run(&mut a, 300), xb);

    let mut plant = make(7);
    let n = 10_000;
    let (mut s1, mut s2) = ([0.0; 7], [0.0; 7]);
    for _ in 0..n {
        plant.step(&[0.0; 7]).unwrap();
        for (i, &e) in plant.torque_noise().iter().enumerate() {
            s1[i] += e;
            s2[i] += e * e;
        }
    }
    for i in 0..7 {
        let mean = s1[i] / n as f64;
        let sample_std = ((s2[i] - n as f64 * mean * mean) / (n - 1) as f64).sqrt();
        assert!(
            (sample_std - std).abs() < 0.05 * std,
            "joint {i}: std {sample_std}"
        );
        assert!(mean.abs() < 0.05 * std, "joint {i}: mean {mean}");
    }
    // noise off: exactly zero
    let mut quiet = Plant::new(&model, &PlantConfig::default(), &Q0, &V0).unwrap();
    quiet.step(&[0.0; 7]).unwrap();
    assert!(quiet.torque_noise().iter().all(|&e| e == 0.0));
}

/// Sensor noise: the measured state is the truth without noise, and with noise it scatters
/// around the truth with the configured spreads, reproducibly, while the true trajectory stays
/// exactly what it is without sensor noise.
#[test]
fn measurement_noise_leaves_the_truth_alone() {
    let model = zero_gravity(&panda());
    let make = |sq: f64, sv: f64| {
        let mut cfg = PlantConfig::default();
        cfg.mismatch.torque_noise_std = 0.1;
        cfg.mismatch.position_noise_std = sq;
        cfg.mismatch.velocity_noise_std = sv;
        cfg.mismatch.seed = 3;
        Plant::new(&model, &cfg, &Q0, &V0).unwrap()
    };
    let mut clean = make(0.0, 0.0);
    assert_eq!(clean.measured_state(), clean.state().as_slice());
    let (sq, sv) = (1e-4, 5e-3);
    let (mut noisy, mut again) = (make(sq, sv), make(sq, sv));
    let n = 5000;
    let (mut s2q, mut s2v) = (0.0, 0.0);
    for _ in 0..n {
        for p in [&mut clean, &mut noisy, &mut again] {
            p.step(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        }
        assert_eq!(
            noisy.state(),
            clean.state(),
            "sensor noise never reaches the plant"
        );
        assert_eq!(noisy.measured_state(), again.measured_state(), "seeded");
        assert_eq!(clean.measured_state(), clean.state().as_slice());
        let (m, x) = (noisy.measured_state(), noisy.state());
        s2q += (0..7).map(|i| (m[i] - x[i]).powi(2)).sum::<f64>();
        s2v += (7..14).map(|i| (m[i] - x[i]).powi(2)).sum::<f64>();
    }
    let (std_q, std_v) = ((s2q / (7 * n) as f64).sqrt(), (s2v / (7 * n) as f64).sqrt());
    assert!((std_q - sq).abs() < 0.05 * sq, "position noise std {std_q}");
    assert!((std_v - sv).abs() < 0.05 * sv, "velocity noise std {std_v}");
    let mut cfg = PlantConfig::default();
    cfg.mismatch.velocity_noise_std = -1.0;
    assert!(Plant::new(&model, &cfg, &Q0, &V0).is_err());
}
