//! The `rates` input path: mixer, motor limits, rate controller.

mod common;

use common::{random_state, Rng};
use glam::DVec3;
use slung_dynamics::{derivative, presets, Input, Model, Scratch};

/// Mixer and its inverse are exact inverses.
#[test]
fn mixer_round_trip() {
    let model = Model::new(&presets::race3()).unwrap();
    let mix = model.actuator.mixer;
    let mut rng = Rng(1);
    for _ in 0..100 {
        let f = rng.uniform(0.0, 30.0);
        let m = rng.vec3(0.5);
        let (f2, m2) = mix.wrench_from_motors(mix.motors_from_wrench(f, m));
        assert!((f - f2).abs() < 1e-12 && (m - m2).length() < 1e-12);
    }
}

/// Whatever is commanded, no motor ever exceeds 8.299 N or goes negative, so the applied
/// collective thrust never exceeds 4 × 8.299 N, and the applied wrench is one the clipped
/// motors can produce.
#[test]
fn saturated_motors_never_exceed_their_limit() {
    let model = Model::new(&presets::race3()).unwrap();
    let fmax = model.actuator.max_motor_thrust;
    assert_eq!(fmax, 8.299);
    let mut rng = Rng(2);
    let mut scratch = Scratch::new(&model);
    let mut saturated = 0;
    for _ in 0..2000 {
        let s = random_state(&mut rng, &model, 20.0);
        let values: Vec<f64> = (0..12)
            .map(|k| {
                if k % 4 == 0 {
                    rng.uniform(-50.0, 200.0)
                } else {
                    rng.uniform(-100.0, 100.0)
                }
            })
            .collect();
        let mut ds = vec![0.0; s.as_slice().len()];
        derivative(
            &model,
            s.as_slice(),
            &Input::rates(&values),
            &mut ds,
            &mut scratch,
        );
        for i in 0..3 {
            let f = scratch.thrust[i];
            assert!(f <= 4.0 * fmax + 1e-12 && f >= 0.0, "thrust {f}");
            let motors = model
                .actuator
                .mixer
                .motors_from_wrench(f, scratch.moment[i]);
            for t in motors {
                assert!(t >= -1e-9 && t <= fmax + 1e-9, "motor {t}");
                if (t - fmax).abs() < 1e-9 {
                    saturated += 1;
                }
            }
        }
    }
    assert!(
        saturated > 100,
        "the test must actually saturate motors ({saturated})"
    );
}

/// Desaturation keeps the commanded moment when only the collective thrust is too large.
#[test]
fn desaturation_keeps_moment_at_full_throttle() {
    let model = Model::new(&presets::race1()).unwrap();
    let act = model.actuator;
    let m = DVec3::new(0.2, -0.1, 0.0);
    let motors = act.saturate(40.0, m);
    let (f, m2) = act.mixer.wrench_from_motors(motors);
    assert!((m - m2).length() < 1e-12, "moment kept: {m2}");
    assert!(f < 4.0 * act.max_motor_thrust);
}

/// The rate controller drives body rates to the (clipped) command.
#[test]
fn rate_controller_tracks_commands_and_clips_them() {
    use slung_dynamics::{Integrator, State};
    let model = Model::new(&presets::hover1()).unwrap();
    let mut s = State::hover(&model, [0.0, 0.0, 5.0]);
    let mut scratch = Scratch::new(&model);
    // 20 rad/s about z is clipped to 4 rad/s; 1 rad/s about x is kept.
    let values = [model.static_hover_thrusts()[0], 1.0, 0.0, 20.0];
    for _ in 0..500 {
        Integrator::Rk4.step(
            &model,
            s.as_mut_slice(),
            &Input::rates(&values),
            1e-3,
            &mut scratch,
        );
    }
    let w = s.view().quad_angular_velocity(0);
    assert!((w.x - 1.0).abs() < 1e-3, "{w}");
    assert!((w.z - 4.0).abs() < 0.05, "{w}");
}
