//! Flies `policies/hover1.onnx` with nothing but slung-dynamics (physics) and
//! slung-policy-runtime (the network): the hover observation and action mapping of
//! `docs/tasks.md`, written out by hand. Usage: `embed-hover1 [POLICY.onnx] [x y z]`.
use slung_dynamics::{glam::DVec3, presets, Input, Integrator, Model, Scratch, State};
use slung_policy_runtime::Policy;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let policy = Policy::load(args.first().map_or("policies/hover1.onnx", |s| s.as_str()))?;
    let start: Vec<f64> = args.iter().skip(1).map(|s| s.parse()).collect::<Result<_, _>>()?;
    let model = Model::new(&presets::hover1())?;
    policy.expect_sizes(3 + 15, 4)?; // hover observation, n = 1; 4 actions per quad
    let (goal, act) = (DVec3::new(0.0, 0.0, 5.0), &model.actuator);
    let start = if start.len() == 3 { [start[0], start[1], start[2]] } else { [1.0, -1.0, 4.0] };
    let (mut state, mut scratch) = (State::hover(&model, start), Scratch::new(&model));
    let (mut obs, mut a) = ([0f32; 18], [0f32; 4]);
    for _ in 0..400 {
        // 8 s at 50 Hz: payload and quad positions relative to the goal, R row-major, velocity.
        let s = state.view();
        let (p, q) = (s.payload_position() - goal, s.quad_position(&model, 0) - goal);
        let (r, v) = (s.quad_rotation(0), s.quad_velocity(&model, 0));
        for k in 0..3 {
            (obs[k], obs[3 + k], obs[15 + k]) = (p[k] as f32, q[k] as f32, v[k] as f32);
            (0..3).for_each(|c| obs[6 + 3 * k + c] = r.col(c)[k] as f32);
        }
        policy.run_one(&obs, &mut a)?;
        let u = a.map(|x| f64::from(x).clamp(-1.0, 1.0)); // rates, then thrust, in [-1, 1]
        let w = act.max_body_rate * DVec3::new(u[0], u[1], u[2]);
        let input = [0.5 * (u[3] + 1.0) * 4.0 * act.max_motor_thrust, w.x, w.y, w.z];
        for _ in 0..4 {
            Integrator::Rk4.step(&model, state.as_mut_slice(), &Input::rates(&input), 0.005, &mut scratch);
        }
    }
    let e = state.payload_position() - goal;
    println!("{{\"final_error_m\": {:.4}, \"final_payload_m\": {:?}}}", e.length(), (e + goal).to_array());
    Ok(())
}
