//! Flies the tutorial's waypoint policy (`examples/waypoints/policy.onnx`) with nothing but
//! slung-dynamics and slung-policy-runtime: the race observation of `docs/tasks.md` and the
//! waypoint passages written out by hand. Usage: `embed-waypoints [POLICY.onnx]`.
use slung_dynamics::glam::{DQuat, DVec3};
use slung_dynamics::{presets, Input, Integrator, Model, Scratch, State};
use slung_policy_runtime::Policy;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or("examples/waypoints/policy.onnx".into());
    let policy = Policy::load(path)?;
    policy.expect_sizes(15 + 15, 4)?; // race observation, n = 1, the next waypoint only
    let model = Model::new(&presets::race1())?;
    // examples/waypoints/task.toml: centres [m] and passing directions (yaw) [deg]; 3 m x 3 m.
    let gates = [([3.0, -3.0], 45.0), ([3.0, 3.0], 135.0), ([-3.0, 3.0], 225.0), ([-3.0, -3.0], 315.0)].map(
        |(c, yaw): ([f64; 2], f64)| (DVec3::new(c[0], c[1], 2.5), DQuat::from_rotation_z(yaw.to_radians())),
    );
    let mut state = State::hover(&model, [1.5, -4.5, 2.5]); // the track's start, at rest
    let yaw = DQuat::from_rotation_z(45f64.to_radians());
    state.view_mut().set_payload_attitude(yaw);
    state.view_mut().set_quad_attitude(0, yaw);
    let (mut scratch, act) = (Scratch::new(&model), &model.actuator);
    let (mut obs, mut a, mut passages) = ([0f32; 30], [0f32; 4], Vec::<f64>::new());
    for step in 0..1600 {
        // 32 s at 50 Hz. Observation: the next waypoint's corners relative to the payload,
        // payload velocity, then the quad's R (row-major), velocity and link direction.
        let s = state.view();
        let (p, (c, q)) = (s.payload_position(), gates[passages.len() % 4]);
        for (k, (y, z)) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)].into_iter().enumerate() {
            let corner = c + q * DVec3::new(0.0, 1.5 * y, 1.5 * z) - p;
            (0..3).for_each(|i| obs[3 * k + i] = corner[i] as f32);
        }
        let (r, v, l, v0) =
            (s.quad_rotation(0), s.quad_velocity(&model, 0), s.link_direction(0), s.payload_velocity());
        for i in 0..3 {
            (obs[12 + i], obs[24 + i], obs[27 + i]) = (v0[i] as f32, v[i] as f32, l[i] as f32);
            (0..3).for_each(|j| obs[15 + 3 * i + j] = r.col(j)[i] as f32);
        }
        policy.run_one(&obs, &mut a)?;
        let u = a.map(|x| f64::from(x).clamp(-1.0, 1.0));
        let w = act.max_body_rate * DVec3::new(u[0], u[1], u[2]);
        let input = [0.5 * (u[3] + 1.0) * 4.0 * act.max_motor_thrust, w.x, w.y, w.z];
        let mut prev = p;
        for sub in 0..4 {
            Integrator::Rk4.step(&model, state.as_mut_slice(), &Input::rates(&input), 0.005, &mut scratch);
            // Passed: behind the waypoint's plane a substep ago, past it now, inside its opening
            // (the task interpolates the crossing point; this keeps the endpoint).
            let ((c, q), now) = (gates[passages.len() % 4], state.payload_position());
            let (before, after) = (q.inverse() * (prev - c), q.inverse() * (now - c));
            if before.x < 0.0 && after.x >= 0.0 && after.y.abs() <= 1.5 && after.z.abs() <= 1.5 {
                passages.push(0.02 * f64::from(step) + 0.005 * f64::from(sub + 1));
            }
            prev = now;
        }
    }
    let end = state.payload_position().to_array();
    let laps: Vec<f64> = passages.chunks_exact(4).map(|c| c[3]).collect();
    println!(
        "{{\"passages\": {}, \"lap_ends_s\": {laps:.3?}, \"final_payload_m\": {end:.3?}}}",
        passages.len()
    );
    Ok(())
}
