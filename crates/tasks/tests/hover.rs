//! Hover task: observation layout, rewards, crashes, start distribution, integration accuracy.

use glam::{DMat3, DVec3};
use slung_dynamics::{Input, Integrator, Scratch, State, StateRef};
use slung_tasks::{EpisodeState, ResetMode, Rng, Task, Termination};

fn sample(task: &Task, mode: ResetMode, seed: u64) -> Vec<f64> {
    let mut s = vec![0.0; task.state_dim()];
    task.reset(
        mode,
        &mut Rng::new(seed, 0),
        &mut s,
        &mut EpisodeState::default(),
    );
    s
}

/// The static hover equilibrium on the built-in goal and a fresh training episode for it.
fn at_rest_on_goal(task: &Task) -> (Vec<f64>, EpisodeState) {
    let s = State::hover(task.model(), [0.0, 0.0, 5.0])
        .as_slice()
        .to_vec();
    let ep = EpisodeState {
        max_steps: task.max_episode_steps(),
        ..EpisodeState::default()
    };
    (s, ep)
}

#[test]
fn observation_layout_is_the_seeds() {
    for (name, n) in [("hover1", 1), ("hover3", 3)] {
        let task = Task::builtin(name).unwrap();
        assert_eq!(task.obs_dim(), 3 + 15 * n);
        assert_eq!(task.act_dim(), 4 * n);
        let s = sample(&task, ResetMode::Eval, 3);
        let mut obs = vec![0.0f32; task.obs_dim()];
        task.observe(&s, &EpisodeState::default(), &mut obs);
        let v = StateRef::new(&s, task.model().layout());
        let goal = DVec3::new(0.0, 0.0, 5.0);
        let close = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-5;
        let p = v.payload_position() - goal;
        assert!(close(obs[0], p.x) && close(obs[1], p.y) && close(obs[2], p.z));
        for i in 0..n {
            let o = &obs[3 + 15 * i..18 + 15 * i];
            let qp = v.quad_position(task.model(), i) - goal;
            assert!(close(o[0], qp.x) && close(o[1], qp.y) && close(o[2], qp.z));
            let r: DMat3 = v.quad_rotation(i);
            for row in 0..3 {
                for col in 0..3 {
                    assert!(
                        close(o[3 + 3 * row + col], r.col(col)[row]),
                        "R[{row}][{col}]"
                    );
                }
            }
            let qv = v.quad_velocity(task.model(), i);
            assert!(close(o[12], qv.x) && close(o[13], qv.y) && close(o[14], qv.z));
        }
    }
}

#[test]
fn eval_starts_respect_the_documented_distribution() {
    for name in ["hover1", "hover3"] {
        let task = Task::builtin(name).unwrap();
        let n = task.model().n();
        for seed in 0..300 {
            let s = sample(&task, ResetMode::Eval, seed);
            let v = StateRef::new(&s, task.model().layout());
            let d = v.payload_position() - DVec3::new(0.0, 0.0, 5.0);
            assert!(d.abs().max_element() <= 2.0);
            assert!(v.payload_velocity().length() <= 0.5 + 1e-12);
            for i in 0..n {
                let q = v.link_direction(i);
                let tilt = (-q.z).acos().to_degrees();
                if n == 1 {
                    assert!(tilt <= 20.0 + 1e-9, "tilt {tilt}");
                } else {
                    assert!((20.0 - 1e-9..=40.0 + 1e-9).contains(&tilt), "cone {tilt}");
                }
                assert!(q.dot(v.link_angular_velocity(i)).abs() < 1e-12);
                let up = v.quad_attitude(i) * DVec3::Z;
                assert!(up.z >= 10f64.to_radians().cos() - 1e-12, "quad tilt");
                let rel = v.quad_velocity(task.model(), i) - v.payload_velocity();
                assert!(rel.length() <= 0.5 + 1e-9);
                assert!(v.quad_position(task.model(), i).z > v.payload_position().z);
            }
        }
    }
}

#[test]
fn reward_is_largest_at_rest_on_the_goal_and_crashes_are_penalized_by_impact_speed() {
    let task = Task::builtin("hover3").unwrap();
    let model = task.model();
    let state = State::hover(model, [0.0, 0.0, 5.0]);
    let hc = slung_tasks::config::HoverConfig {
        goal: [0.0, 0.0, 5.0],
    };
    let terms = slung_tasks::hover::reward_terms(&hc, 0.1, model, &state.view(), 1.0);
    assert!(terms.iter().all(|t| (t - 1.0).abs() < 1e-12), "{terms:?}");
    // The precision term is the position term on its own scale: 5 cm off on a 0.1 m scale is
    // worth what 0.5 m off is on the position term's 1 m.
    let off = State::hover(model, [0.05, 0.0, 5.0]);
    let near = slung_tasks::hover::reward_terms(&hc, 0.1, model, &off.view(), 1.0);
    assert!((near[5] - (-0.5f64).exp()).abs() < 1e-12, "{near:?}");
    assert!((near[0] - (-0.05f64).exp()).abs() < 1e-12, "{near:?}");
    // A payload falling onto the ground.
    let mut s = State::hover(model, [0.0, 0.0, 0.02]).as_slice().to_vec();
    s[5] = -3.0;
    let mut ep = EpisodeState::default();
    let thrust = -1.0; // zero thrust
    let out = task.step(
        &mut s,
        &mut ep,
        &[0.0, 0.0, 0.0, thrust].repeat(3),
        &mut task.scratch(),
    );
    match out.termination {
        Some(Termination::Crash(c)) => {
            assert_eq!(c.kind.name(), "ground");
            assert!((c.impact_speed - 3.0).abs() < 0.1, "{}", c.impact_speed);
            assert!((out.reward + task.config().crash.crash_per_mps * c.impact_speed).abs() < 1e-9);
        }
        other => panic!("expected a ground crash, got {other:?}"),
    }
    assert!(!out.truncated);
}

#[test]
fn non_finite_actions_terminate_and_time_limit_truncates() {
    let task = Task::builtin("hover1").unwrap();
    let mut s = sample(&task, ResetMode::Eval, 1);
    let mut ep = EpisodeState::default();
    let out = task.step(
        &mut s,
        &mut ep,
        &[0.0, f32::NAN, 0.0, 0.0],
        &mut task.scratch(),
    );
    assert_eq!(out.termination, Some(Termination::InvalidAction));
    let (mut s, mut ep) = at_rest_on_goal(&task);
    let hover = (task.model().static_hover_thrusts()[0] / task.model().max_collective_thrust()
        * 2.0
        - 1.0) as f32;
    let mut scratch = task.scratch();
    for k in 1..=task.max_episode_steps() {
        let out = task.step(&mut s, &mut ep, &[0.0, 0.0, 0.0, hover], &mut scratch);
        assert!(out.termination.is_none());
        assert_eq!(out.truncated, k == task.max_episode_steps());
    }
    assert_eq!(task.max_episode_steps(), 400);
}

/// The `action_rate` term is 1 while every quad repeats its command and falls with the change
/// from the previous step (zeros at the start); it costs nothing while its weight is 0, the
/// default, which a resolved task does not write.
#[test]
fn action_rate_term_rewards_steady_commands() {
    let o = slung_tasks::Override::parse("reward.action_rate=1.0").unwrap();
    let task = slung_tasks::resolve_task("hover1", &[o]).unwrap();
    assert!(task.to_toml().contains("action_rate = 1.0"));
    assert!(!Task::builtin("hover1")
        .unwrap()
        .to_toml()
        .contains("action_rate"));
    let k = slung_tasks::hover::TERM_NAMES
        .iter()
        .position(|n| *n == "action_rate")
        .unwrap();
    let (mut s, mut ep) = at_rest_on_goal(&task);
    let mut scratch = task.scratch();
    let steady = [0.0, 0.0, 0.0, -0.2];
    task.step(&mut s, &mut ep, &steady, &mut scratch);
    let first = ep.terms[k];
    assert!((first - (-0.2f64).exp()).abs() < 1e-6, "{first}"); // from zeros to −0.2
    task.step(&mut s, &mut ep, &steady, &mut scratch);
    assert!((ep.terms[k] - first - 1.0).abs() < 1e-12); // the same command again
    let before = ep.terms[k];
    // A 3 rad/s roll-rate swing (0.375 of the 8 rad/s range) each way, clipped beyond ±1.
    task.step(&mut s, &mut ep, &[0.375, 0.0, 0.0, -0.2], &mut scratch);
    assert!((ep.terms[k] - before - (-0.375f64).exp()).abs() < 1e-6);
    let before = ep.terms[k];
    task.step(&mut s, &mut ep, &[-3.0, 0.0, 0.0, -0.2], &mut scratch);
    assert!((ep.terms[k] - before - (-1.375f64).exp()).abs() < 1e-6);
}

/// The default integration step is accurate: over 5 s under a fixed action sequence, payload
/// positions stay within 1 cm of the same run with a 10× finer step. The sequence is
/// aggressive (the payload travels ~100 m, motors saturate); measured 0.01 mm (hover1) and
/// 4.5 mm (hover3) at 2 substeps; the default is 4 (5 ms), where a 4× finer step moves a
/// full-speed race lap by under 1 cm (docs/model.md, "Integration step").
#[test]
fn default_step_is_within_one_centimetre_of_a_ten_times_finer_step() {
    for name in ["hover1", "hover3", "race1", "race3"] {
        let task = Task::builtin(name).unwrap();
        let model = task.model();
        let n = model.n();
        let sim = task.config().sim;
        let s0 = sample(&task, ResetMode::Eval, 11);
        let hover =
            (model.static_hover_thrusts()[0] / model.max_collective_thrust() * 2.0 - 1.0) as f32;
        let steps = (5.0 / sim.control_dt).round() as usize;
        let run = |substeps: u32| {
            let mut s = s0.clone();
            let mut scratch = Scratch::new(model);
            let mut input = vec![0.0; 4 * n];
            let h = sim.control_dt / f64::from(substeps);
            let mut traj = Vec::new();
            for k in 0..steps {
                let t = k as f64 * sim.control_dt;
                let action: Vec<f32> = (0..n)
                    .flat_map(|i| {
                        let p = i as f64;
                        [
                            (0.5 * (2.0 * t + p).sin()) as f32,
                            (0.5 * (1.3 * t + 2.0 * p).cos()) as f32,
                            (0.2 * (0.7 * t).sin()) as f32,
                            hover + (0.15 * (3.0 * t + p).sin()) as f32,
                        ]
                    })
                    .collect();
                task.action_to_input(&action, &mut input);
                for _ in 0..substeps {
                    Integrator::Rk4.step(model, &mut s, &Input::rates(&input), h, &mut scratch);
                }
                traj.push(StateRef::new(&s, model.layout()).payload_position());
            }
            traj
        };
        let coarse = run(sim.substeps);
        let fine = run(10 * sim.substeps);
        let dev = coarse
            .iter()
            .zip(&fine)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f64::max);
        let travel = (coarse[steps - 1] - coarse[0]).length();
        assert!(
            dev < 0.01,
            "{name}: max deviation {dev} m (travelled {travel} m)"
        );
        assert!(
            travel > 0.1,
            "{name}: the input sequence must actually move the payload"
        );
    }
}

#[test]
fn bad_configs_are_refused_naming_the_field() {
    let base = slung_tasks::builtin_toml("hover1").unwrap();
    let e = Task::from_toml_str(&base.replace("substeps = 4", "substeps = 0"), "t").unwrap_err();
    assert!(e.to_string().contains("sim.substeps"), "{e}");
    let e = Task::from_toml_str(
        &base.replace("goal = [0.0, 0.0, 5.0]", "goal = [0.0, 0.0, 50.0]"),
        "t",
    )
    .unwrap_err();
    assert!(e.to_string().contains("task.hover.goal[2]"), "{e}");
    let e = Task::from_toml_str(&format!("{base}\n[reward]\nposition = -1.0\n"), "t").unwrap_err();
    assert!(e.to_string().contains("reward.position"), "{e}");
    let e = Task::from_toml_str(&format!("{base}\n[reward]\npositon = 1.0\n"), "t").unwrap_err();
    assert!(e.to_string().contains("positon"), "{e}");
    let e = Task::from_toml_str(
        &base.replace("system = \"hover1\"", "system = \"hover7\""),
        "t",
    )
    .unwrap_err();
    assert!(e.to_string().contains("hover7"), "{e}");
    assert!(Task::builtin("nope").is_err());
    // The exported TOML round-trips.
    let t = Task::builtin("hover3").unwrap();
    let again = Task::from_toml_str(t.to_toml(), "roundtrip").unwrap();
    assert_eq!(again.config(), t.config());
}

/// `[observation] body_rates = true` appends each quad's body rates Ω_i [rad/s, quad body]
/// after the unchanged own layout (and after the previous action when both are on), follows the
/// state as the quads turn, and is written into the task's TOML only when on.
#[test]
fn body_rate_term_appends_each_quads_rates_in_its_body_frame() {
    for name in ["hover1", "hover3", "race3"] {
        let base = slung_tasks::builtin_toml(name).unwrap();
        let own = Task::from_toml_str(base, "own").unwrap();
        let rates = Task::from_toml_str(
            &format!("{base}\n[observation]\nbody_rates = true\n"),
            "rates",
        )
        .unwrap();
        let both = Task::from_toml_str(
            &format!("{base}\n[observation]\nprevious_action = true\nbody_rates = true\n"),
            "both",
        )
        .unwrap();
        let (n, od, ad) = (own.model().n(), own.obs_dim(), own.act_dim());
        assert!(!own.to_toml().contains("body_rates"), "{name}");
        assert!(rates.to_toml().contains("body_rates = true"), "{name}");
        assert_eq!(rates.obs_dim(), od + 3 * n, "{name}");
        assert_eq!(both.obs_dim(), od + ad + 3 * n, "{name}");
        let mut s = vec![0.0; own.state_dim()];
        let mut ep = EpisodeState::default();
        both.reset(ResetMode::Eval, &mut Rng::new(3, 0), &mut s, &mut ep);
        let mut scratch = both.scratch();
        // Full roll rate on quad 0, full yaw rate on the last: the rates build up over steps.
        let mut action = vec![0.0f32; ad];
        action[0] = 1.0;
        action[4 * (n - 1) + 2] = -1.0;
        for _ in 0..3 {
            both.step(&mut s, &mut ep, &action, &mut scratch);
        }
        let (mut o, mut r, mut b) = (
            vec![0f32; od],
            vec![0f32; od + 3 * n],
            vec![0f32; od + ad + 3 * n],
        );
        own.observe(&s, &ep, &mut o);
        rates.observe(&s, &ep, &mut r);
        both.observe(&s, &ep, &mut b);
        assert_eq!(&r[..od], &o[..], "{name}: own layout unchanged");
        assert_eq!(
            &b[od + ad..],
            &r[od..],
            "{name}: rates after the previous action"
        );
        let view = StateRef::new(&s, own.model().layout());
        for i in 0..n {
            let w = view.quad_angular_velocity(i);
            assert_eq!(
                &r[od + 3 * i..od + 3 * i + 3],
                &[w.x as f32, w.y as f32, w.z as f32]
            );
        }
        assert!(r[od] > 1.0, "{name}: quad 0 rolls at {} rad/s", r[od]);
        assert!(r[od + 3 * (n - 1) + 2] < -0.5, "{name}: the last quad yaws");
    }
}
