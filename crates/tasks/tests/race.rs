//! Race task: gate passing (incl. fast crossings), crashes, laps, observation layout, tracks.

use glam::DVec3;
use slung_dynamics::{State, StateRef};
use slung_tasks::race::{gate_event, GateEvent};
use slung_tasks::race::{Crossing, Track};
use slung_tasks::registry::BUILTIN_TRACKS;
use slung_tasks::{EpisodeState, ResetMode, Rng, Task, Termination};

mod common;
use common::{coast, split_s};

#[test]
fn builtin_tracks_load_and_split_s_matches_the_reference_table() {
    for name in BUILTIN_TRACKS {
        let t = Track::resolve(name).unwrap();
        assert!(!t.is_empty());
    }
    let t = split_s();
    assert_eq!(t.len(), 7);
    assert_eq!(t.gates[3].centre, DVec3::new(-4.5, -6.0, 3.5));
    let n = t.gates[1].normal();
    assert!(
        (n - DVec3::new(20f64.to_radians().cos(), -20f64.to_radians().sin(), 0.0)).length() < 1e-12
    );
    assert_eq!(t.gates[0].half, [0.75, 0.75]);
}

#[test]
fn passing_requires_the_right_direction_and_the_opening() {
    let t = split_s();
    let g = &t.gates[0]; // at (-1.1, -1.6, 3.6), passing +x
    let c = g.centre;
    assert!(
        matches!(g.crossing(c - DVec3::X, c + DVec3::X), Crossing::Passed(t) if (t - 0.5).abs() < 1e-12)
    );
    assert_eq!(g.crossing(c + DVec3::X, c - DVec3::X), Crossing::Reverse);
    // Inside the frame border (0.75 < |y| ≤ 1.0): a crash, at the crossing point.
    let off = DVec3::new(0.0, 0.9, 0.0);
    assert_eq!(
        g.crossing(c - DVec3::X + off, c + DVec3::X + off),
        Crossing::Frame(c + off)
    );
    // Outside the frame: nothing.
    let far = DVec3::new(0.0, 1.5, 0.0);
    assert_eq!(
        g.crossing(c - DVec3::X + far, c + DVec3::X + far),
        Crossing::None
    );
    // Not reaching the plane: nothing.
    assert_eq!(g.crossing(c - DVec3::X, c - 0.1 * DVec3::X), Crossing::None);
}

/// A crossing at 100 m/s within one 20 ms control step (2 m per step) is still detected: the
/// test is on the segment, never on sampled positions.
#[test]
fn fast_crossing_within_one_control_step_is_detected() {
    let t = split_s();
    let c = t.gates[0].centre;
    let a = c - DVec3::new(0.999, 0.0, 0.0);
    let b = c + DVec3::new(1.001, 0.0, 0.0);
    assert!(matches!(gate_event(&t, 0, a, b), GateEvent::Passed(_)));
    // Through a non-target gate's opening: neither a pass nor a crash.
    assert_eq!(gate_event(&t, 1, a, b), GateEvent::None);
    // And through the task's step: a payload at 60 m/s right in front of gate 1.
    let task = Task::builtin("race1").unwrap();
    let model = task.model();
    let (s, ep, out) = coast(&task, c - DVec3::new(0.5, 0.0, 0.0), 60.0, false);
    assert_eq!(ep.race.gates_passed, 1, "{out:?}");
    assert_eq!(ep.race.next_gate, 1);
    assert!(StateRef::new(&s, model.layout()).payload_position().x > c.x + 0.5);
    assert!(out.reward > 0.9, "progress reward ≈ 1.2 m: {}", out.reward);
}

#[test]
fn hitting_a_gate_frame_is_a_crash_with_impact_speed() {
    let task = Task::builtin("race1").unwrap();
    let c = task.track().unwrap().gates[0].centre;
    let (_, _, out) = coast(&task, c + DVec3::new(-0.1, 0.85, 0.0), 10.0, false);
    match out.termination {
        Some(Termination::Crash(cr)) => {
            assert_eq!(cr.kind.name(), "gate");
            assert!((cr.impact_speed - 10.0).abs() < 0.2);
            assert!((cr.position.x - c.x).abs() < 1e-9);
        }
        other => panic!("expected a gate crash, got {other:?}"),
    }
}

/// Gates must be passed in order; a lap is counted at the last gate; flying laps are timed
/// gate 1 to gate 1. Driven by teleporting the payload through the gates in turn.
#[test]
fn laps_are_counted_in_order() {
    let task = Task::builtin("race1").unwrap();
    let track = task.track().unwrap().clone();
    let model = task.model();
    let mut ep = EpisodeState {
        max_steps: 10_000,
        ..EpisodeState::default()
    };
    let mut scratch = task.scratch();
    let hover =
        (model.static_hover_thrusts()[0] / model.max_collective_thrust() * 2.0 - 1.0) as f32;
    let mut through = |gate: usize, ep: &mut EpisodeState| {
        let g = &track.gates[gate];
        let mut s = State::hover(model, (g.centre - 0.3 * g.normal()).to_array())
            .as_slice()
            .to_vec();
        let v = 30.0 * g.normal();
        s[3..6].copy_from_slice(&v.to_array());
        task.step(&mut s, ep, &[0.0, 0.0, 0.0, hover], &mut scratch)
    };
    // Gate 2 first: not the target, nothing counted.
    through(2, &mut ep);
    assert_eq!((ep.race.gates_passed, ep.race.next_gate), (0, 0));
    for lap in 1..=2u32 {
        for k in 0..track.len() {
            through(k, &mut ep);
        }
        assert_eq!(ep.race.laps, lap);
        assert_eq!(ep.race.next_gate, 0);
    }
    assert_eq!(ep.race.gates_passed, 14);
    assert!(ep.race.first_lap_time > 0.0);
    assert_eq!(ep.race.flying_laps, 1);
    // 7 steps of 20 ms between gate-1 passages.
    assert!(
        (ep.race.last_flying_lap - 7.0 * 0.02).abs() < 1e-9,
        "{}",
        ep.race.last_flying_lap
    );
}

#[test]
fn race_observation_layout() {
    for (name, n) in [("race1", 1), ("race3", 3)] {
        let task = Task::builtin(name).unwrap();
        assert_eq!(task.obs_dim(), 15 + 15 * n);
        let mut s = vec![0.0; task.state_dim()];
        let mut ep = EpisodeState::default();
        task.reset(ResetMode::Eval, &mut Rng::new(0, 0), &mut s, &mut ep);
        let mut obs = vec![0.0f32; task.obs_dim()];
        task.observe(&s, &ep, &mut obs);
        let v = StateRef::new(&s, task.model().layout());
        let p = v.payload_position();
        let corners = task.track().unwrap().gates[0].corners();
        for k in 0..4 {
            let d = corners[k] - p;
            for j in 0..3 {
                assert!((f64::from(obs[3 * k + j]) - d[j]).abs() < 1e-5);
            }
        }
        let vel = v.payload_velocity();
        assert!((f64::from(obs[12]) - vel.x).abs() < 1e-6);
        for i in 0..n {
            let o = &obs[15 + 15 * i..30 + 15 * i];
            let q = v.link_direction(i);
            assert!((f64::from(o[12]) - q.x).abs() < 1e-6 && (f64::from(o[14]) - q.z).abs() < 1e-6);
            let r = v.quad_rotation(i);
            assert!((f64::from(o[1]) - r.col(1)[0]).abs() < 1e-6, "row-major R");
        }
        // Eval starts: near the start position, nearly at rest.
        let start = DVec3::from_array(task.track().unwrap().spec.start.position);
        assert!((p - start).abs().max_element() <= 0.1 + 1e-12);
        assert!(vel.length() <= 0.1 + 1e-12);
        assert_eq!(task.max_episode_steps_for(ResetMode::Eval), 1600);
    }
}

#[test]
fn malformed_tracks_are_refused_naming_the_field() {
    let base = slung_tasks::registry::builtin_track_toml("split_s").unwrap();
    let bad = |text: &str| Track::from_toml_str(text, "t").unwrap_err().to_string();
    let no_gates: String = base.split("[[gates]]").next().unwrap().to_string() + "gates = []\n";
    assert!(bad(&no_gates).contains("gates"), "{}", bad(&no_gates));
    let zero = format!(
        "{base}\n[[gates]]\nposition = [0.0, 0.0, 2.0]\nyaw_deg = 0.0\nopening = [0.0, 1.0]\n"
    );
    assert!(bad(&zero).contains("gates[7].opening"), "{}", bad(&zero));
    let nan = base.replacen(
        "position = [9.2, 6.6, 1.0]",
        "position = [nan, 6.6, 1.0]",
        1,
    );
    assert!(bad(&nan).contains("gates[1].position"), "{}", bad(&nan));
    let outside = base.replacen(
        "position = [9.2, 6.6, 1.0]",
        "position = [99.0, 6.6, 1.0]",
        1,
    );
    assert!(bad(&outside).contains("gates[1].position"));
    let both = base.replacen(
        "yaw_deg = -20.0",
        "yaw_deg = -20.0\norientation = [1.0, 0.0, 0.0, 0.0]",
        1,
    );
    assert!(bad(&both).contains("gates[1].orientation"));
    let unknown = base.replacen("yaw_deg = -20.0", "yaw = -20.0", 1);
    assert!(bad(&unknown).contains("yaw"));
}

/// The training safety margin shrinks the opening in training episodes only.
#[test]
fn training_gate_margin_applies_only_to_training_episodes() {
    let t = split_s();
    let g = &t.gates[0];
    let off = DVec3::new(0.0, 0.7, 0.0); // inside the 0.75 m half-opening, within a 0.15 m margin
    let (a, b) = (g.centre - DVec3::X + off, g.centre + DVec3::X + off);
    assert!(matches!(g.crossing(a, b), Crossing::Passed(_)));
    assert!(matches!(
        g.crossing_with_margin(a, b, 0.15),
        Crossing::Frame(_)
    ));
    let text = slung_tasks::builtin_toml("race1").unwrap().replace(
        "proximity_m = 0.4",
        "proximity_m = 0.4\ntrain_gate_margin_m = 0.15",
    );
    let task = Task::from_toml_str(&text, "t").unwrap();
    for (training, crash) in [(true, true), (false, false)] {
        let (_, _, out) = coast(&task, g.centre - 0.2 * DVec3::X + off, 10.0, training);
        assert_eq!(
            matches!(out.termination, Some(Termination::Crash(_))),
            crash,
            "training = {training}"
        );
    }
}

/// `progress_to = "opening"` measures progress to the nearest point of the opening: flying
/// straight at an off-centre point of the opening earns the full distance covered, where the
/// seed's centre target earns less; the default stays the centre.
#[test]
fn progress_to_opening_rewards_any_line_through_the_opening() {
    let base = slung_tasks::builtin_toml("race1").unwrap();
    let opening = base.replace(
        "proximity_m = 0.4",
        "proximity_m = 0.4\nprogress_to = \"opening\"",
    );
    let bad = base.replace(
        "proximity_m = 0.4",
        "proximity_m = 0.4\nprogress_to = \"corner\"",
    );
    let err = Task::from_toml_str(&bad, "t").unwrap_err().to_string();
    assert!(
        err.contains("progress_to") || err.contains("corner"),
        "{err}"
    );
    let mut gained = Vec::new();
    for text in [base.to_string(), opening] {
        let task = Task::from_toml_str(&text, "t").unwrap();
        let g = task.track().unwrap().gates[0];
        // 3 m in front of the gate plane, 0.6 m to the side of the centre, flying +x at 10 m/s.
        let p0 = g.centre - 3.0 * DVec3::X + 0.6 * DVec3::Y;
        let (s, _, out) = coast(&task, p0, 10.0, false);
        assert!(out.termination.is_none());
        let p1 = StateRef::new(&s, task.model().layout()).payload_position();
        let dx = p1.x - p0.x;
        let centre = (p0 - g.centre).length() - (p1 - g.centre).length();
        gained.push((out.reward, dx, centre));
    }
    let (r_centre, _, centre) = gained[0];
    let (r_opening, dx, _) = gained[1];
    assert!((r_centre - centre).abs() < 1e-9, "{gained:?}");
    assert!((r_opening - dx).abs() < 1e-9, "{gained:?}");
    assert!(r_opening > r_centre, "{gained:?}");
}

/// `progress_at_passage = "continuous"` credits the switch of target at a gate passage against
/// the fixed length from the passed gate's centre to the next target, so the step's progress is
/// `d_0(a) + ℓ − d_1(b)` for both targets; the default keeps the seed's `d_0(a) − d_0(x) + d_1(x) −
/// d_1(b)`. Crossing nearer the next gate therefore earns more with "continuous", the same with
/// the default (up to where the step ends).
#[test]
fn continuous_progress_credits_the_change_of_target_at_a_passage() {
    let base = slung_tasks::builtin_toml("race1").unwrap();
    let bad = base.replace(
        "proximity_m = 0.4",
        "proximity_m = 0.4\nprogress_at_passage = \"jump\"",
    );
    let err = Task::from_toml_str(&bad, "t").unwrap_err().to_string();
    assert!(
        err.contains("progress_at_passage") || err.contains("jump"),
        "{err}"
    );
    for target in ["centre", "opening"] {
        let mut rewards = Vec::new();
        for passage in ["restart", "continuous"] {
            let text = base.replace(
                "proximity_m = 0.4",
                &format!(
                    "proximity_m = 0.4\nprogress_to = \"{target}\"\nprogress_at_passage = \"{passage}\""
                ),
            );
            let task = Task::from_toml_str(&text, "t").unwrap();
            let track = task.track().unwrap();
            let (g0, g1) = (track.gates[0], track.gates[1]);
            let d = |g: &slung_tasks::race::Gate, p: DVec3| match target {
                "centre" => (p - g.centre).length(),
                _ => g.distance_to_opening(p, 0.0),
            };
            for side in [0.0, 0.5] {
                // 0.1 m before gate 0's plane (passing +x), `side` m off its centre, at 10 m/s.
                let p0 = g0.centre - 0.1 * DVec3::X + side * DVec3::Y;
                let (s, ep, out) = coast(&task, p0, 10.0, false);
                assert_eq!(ep.race.gates_passed, 1, "{target} {passage}");
                let p1 = StateRef::new(&s, task.model().layout()).payload_position();
                let cross = p0 + (g0.centre.x - p0.x) / (p1.x - p0.x) * (p1 - p0);
                let want = match passage {
                    "restart" => d(&g0, p0) - d(&g0, cross) + d(&g1, cross) - d(&g1, p1),
                    _ => d(&g0, p0) + d(&g1, g0.centre) - d(&g1, p1),
                };
                // The path is straight to ~1e-4 m over the step; the crossing point with it.
                assert!(
                    (out.reward - want).abs() < 1e-3,
                    "{target} {passage}: {} vs {want}",
                    out.reward
                );
                rewards.push(out.reward);
            }
        }
        // Same two flights: the continuous credit differs from the restart one by the change
        // of target, which depends on where the gate was crossed.
        assert!((rewards[2] - rewards[0]).abs() > 1e-3 || (rewards[3] - rewards[1]).abs() > 1e-3);
    }
}

/// `observe_gates = 2` appends the corners of the gate after the next one (wrapping at the last
/// gate) and leaves the seed's 15 + 15 n values as they are; out-of-range values are refused.
#[test]
fn observing_two_gates_appends_the_gate_after_next() {
    for (name, n) in [("race1", 1), ("race3", 3)] {
        let base = slung_tasks::builtin_toml(name).unwrap();
        let two = base.replace("proximity_m = 0.4", "proximity_m = 0.4\nobserve_gates = 2");
        let (one, two) = (
            Task::from_toml_str(base, "one").unwrap(),
            Task::from_toml_str(&two, "two").unwrap(),
        );
        assert_eq!(two.obs_dim(), 15 + 15 * n + 12);
        let track = two.track().unwrap();
        for next in [0u32, 6] {
            let mut s = vec![0.0; two.state_dim()];
            let mut ep = EpisodeState::default();
            two.reset(ResetMode::Eval, &mut Rng::new(3, 0), &mut s, &mut ep);
            ep.race.next_gate = next;
            let (mut o1, mut o2) = (vec![0.0f32; one.obs_dim()], vec![0.0f32; two.obs_dim()]);
            one.observe(&s, &ep, &mut o1);
            two.observe(&s, &ep, &mut o2);
            assert_eq!(&o2[..o1.len()], &o1[..]);
            let p = StateRef::new(&s, two.model().layout()).payload_position();
            let after = track.gates[(next as usize + 1) % track.len()].corners();
            for k in 0..4 {
                for j in 0..3 {
                    let got = f64::from(o2[o1.len() + 3 * k + j]);
                    assert!((got - (after[k] - p)[j]).abs() < 1e-5, "gate after {next}");
                }
            }
        }
    }
    let bad = slung_tasks::builtin_toml("race1")
        .unwrap()
        .replace("proximity_m = 0.4", "proximity_m = 0.4\nobserve_gates = 0");
    let err = Task::from_toml_str(&bad, "t").unwrap_err().to_string();
    assert!(err.contains("task.race.observe_gates"), "{err}");
}

/// `[observation] previous_action = true` appends the last applied action, clipped to [−1, 1],
/// after the unchanged race layout: zeros at the start, and the step's action after each step.
/// The switch also applies to hover, is written into the task's TOML only when on, and refuses
/// unknown keys by name.
#[test]
fn previous_action_term_appends_the_applied_action() {
    for name in ["race1", "race3", "hover3"] {
        let base = slung_tasks::builtin_toml(name).unwrap();
        let text = format!("{base}\n[observation]\nprevious_action = true\n");
        let (own, with) = (
            Task::from_toml_str(base, "own").unwrap(),
            Task::from_toml_str(&text, "with").unwrap(),
        );
        assert!(!own.to_toml().contains("previous_action"));
        assert!(with.to_toml().contains("previous_action = true"));
        let (od, ad) = (own.obs_dim(), with.act_dim());
        assert_eq!(with.obs_dim(), od + ad);
        assert_eq!(with.own_obs_dim(), od);
        let mut s = vec![0.0; with.state_dim()];
        let mut ep = EpisodeState::default();
        with.reset(ResetMode::Eval, &mut Rng::new(7, 0), &mut s, &mut ep);
        let (mut o1, mut o2) = (vec![1.0f32; od], vec![1.0f32; od + ad]);
        with.observe(&s, &ep, &mut o2);
        assert!(
            o2[od..].iter().all(|&v| v == 0.0),
            "{name}: zeros at the start"
        );
        let mut scratch = with.scratch();
        for k in 0..3 {
            let action: Vec<f32> = (0..ad)
                .map(|j| 1.7 * ((j + k) as f32 * 0.9).sin())
                .collect();
            with.step(&mut s, &mut ep, &action, &mut scratch);
            own.observe(&s, &ep, &mut o1);
            with.observe(&s, &ep, &mut o2);
            assert_eq!(&o2[..od], &o1[..], "{name}: own layout unchanged");
            for j in 0..ad {
                assert_eq!(o2[od + j], action[j].clamp(-1.0, 1.0), "{name}: entry {j}");
            }
        }
        with.reset(ResetMode::Eval, &mut Rng::new(7, 1), &mut s, &mut ep);
        with.observe(&s, &ep, &mut o2);
        assert!(
            o2[od..].iter().all(|&v| v == 0.0),
            "{name}: cleared by a reset"
        );
    }
    let bad = format!(
        "{}\n[observation]\nprevious_actions = true\n",
        slung_tasks::builtin_toml("race1").unwrap()
    );
    let err = Task::from_toml_str(&bad, "t").unwrap_err().to_string();
    assert!(err.contains("previous_actions"), "{err}");
}
