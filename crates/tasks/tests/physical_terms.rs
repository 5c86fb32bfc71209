//! The physical-flight terms of `[reward]` (link compression, tension beyond a bound, command
//! changes) and the race gate-safety term: each costs exactly what it measures, changes the
//! reward only (never the flight), is logged, is off in the seed-faithful built-ins, and bad
//! values are refused by name. The gate margin at a passage is the crossing point's distance
//! to the frame.

use glam::{DQuat, DVec3};
use slung_dynamics::{link_tensions, Input, Scratch, State, StateRef};
use slung_tasks::{EpisodeState, Task, BUILTIN_NAMES};

mod common;
use common::coast;

fn race1_with(reward: &str) -> Task {
    let text = format!("extends = 'race1'\n[reward]\n{reward}\n");
    Task::from_toml_str(&text, "t").unwrap()
}

#[test]
fn the_builtins_are_seed_faithful_and_their_toml_unchanged() {
    for name in BUILTIN_NAMES {
        let t = Task::builtin(name).unwrap();
        assert!(t.config().physical.is_off(), "{name}");
        for key in [
            "link_compression",
            "link_tension_excess",
            "link_tension_bound_n",
            "link_tension_floor_n",
            "action_rate_penalty",
            "gate_safety",
        ] {
            assert!(!t.to_toml().contains(key), "{name}: {key} written");
        }
    }
    // A task with the terms on writes them, and reads back the same.
    let t = race1_with("link_compression = 0.1\nlink_tension_bound_n = 80.0\ngate_safety = 2.0");
    let back = Task::from_toml_str(t.to_toml(), "again").unwrap();
    assert_eq!(back.config(), t.config());
}

/// Tension above the bound: a payload hanging still under a hover-thrust quad pulls its link
/// with about m0 g = 4.9 N; with the bound at 1 N the step costs `weight · (T − 1)`, measured
/// after each substep, and the flight is the same as without the term.
#[test]
fn excess_tension_costs_its_weight_per_newton_over_the_bound() {
    let plain = Task::builtin("race1").unwrap();
    let task = race1_with("link_tension_excess = 0.5\nlink_tension_bound_n = 1.0");
    assert_eq!(
        task.term_names(),
        &["progress", "link_tension_excess"],
        "logged after the kind's terms"
    );
    let p = DVec3::new(-5.0, 4.5, 2.0);
    let (s0, _, out0) = coast(&plain, p, 0.0, true);
    let (s1, ep1, out1) = coast(&task, p, 0.0, true);
    assert_eq!(s0, s1, "the term changes the reward only");
    let excess = ep1.terms[1];
    let m0g = 0.5 * 9.81;
    assert!((excess - (m0g - 1.0)).abs() < 0.2, "excess {excess} N");
    assert!((out0.reward - out1.reward - 0.5 * excess).abs() < 1e-12);
    // The end state's tension, as the dynamics crate computes it, is what the last substep saw.
    let mut input = vec![0.0; 4];
    task.action_to_input(&[0.0, 0.0, 0.0, -0.26], &mut input);
    let t = link_tensions(
        task.model(),
        &s1,
        &Input::rates(&input),
        &mut Scratch::new(task.model()),
    );
    assert!((t[0] - 1.0 - excess).abs() < 0.05, "{} vs {excess}", t[0]);
}

/// A pushing link: the quad upside down above its payload drives its thrust into the link,
/// which (rigid) pushes back; the compression penalty charges it, a taut hover costs nothing.
#[test]
fn compression_is_charged_only_when_a_link_pushes() {
    let task = race1_with("link_compression = 2.0");
    let model = task.model();
    let p = DVec3::new(-5.0, 4.5, 2.0);
    let (_, ep, _) = coast(&task, p, 0.0, true);
    assert_eq!(ep.terms[1], 0.0, "a hanging payload pulls its link");
    let mut hover = State::hover(model, p.to_array());
    hover
        .view_mut()
        .set_quad_attitude(0, DQuat::from_rotation_x(std::f64::consts::PI));
    let mut s = hover.as_slice().to_vec();
    let mut ep = EpisodeState {
        max_steps: 100,
        ..EpisodeState::default()
    };
    let mut input = vec![0.0; 4];
    let action = [0.0, 0.0, 0.0, 0.5];
    task.action_to_input(&action, &mut input);
    let t0 = link_tensions(model, &s, &Input::rates(&input), &mut Scratch::new(model))[0];
    assert!(t0 < -5.0, "the flipped quad pushes: T = {t0} N");
    let plain = Task::builtin("race1").unwrap();
    let mut s_plain = s.clone();
    let mut ep_plain = ep;
    let out = task.step(&mut s, &mut ep, &action, &mut task.scratch());
    let out_plain = plain.step(&mut s_plain, &mut ep_plain, &action, &mut plain.scratch());
    assert_eq!(s, s_plain);
    let c = ep.terms[1];
    assert!(c > 5.0, "compression {c} N");
    assert!((out_plain.reward - out.reward - 2.0 * c).abs() < 1e-12);
    // With a floor above the hanging payload's 4.9 N, a taut link is charged what it lacks.
    let floored = race1_with("link_compression = 2.0\nlink_tension_floor_n = 6.0");
    let (_, ep, _) = coast(&floored, p, 0.0, true);
    assert!(
        (ep.terms[1] - (6.0 - 0.5 * 9.81)).abs() < 0.2,
        "{}",
        ep.terms[1]
    );
}

/// Command changes: the first step of an episode is free; after it each step costs
/// `weight · mean over quads ‖a − a⁻‖²` (clipped actions), whatever the kind of task.
#[test]
fn command_changes_cost_the_mean_squared_change() {
    for (base, n) in [("race3", 3), ("hover3", 3), ("race1", 1)] {
        let text = format!("extends = '{base}'\n[reward]\naction_rate_penalty = 0.25\n");
        let task = Task::from_toml_str(&text, "t").unwrap();
        let plain = Task::builtin(base).unwrap();
        assert_eq!(task.term_names().last(), Some(&"action_change_sq"));
        let k = task.term_names().len() - 1;
        let mut state = State::hover(task.model(), [0.0, 0.0, 5.0])
            .as_slice()
            .to_vec();
        let mut plain_state = state.clone();
        let (mut ep, mut ep_plain) = (EpisodeState::default(), EpisodeState::default());
        let (mut sc, mut sc_plain) = (task.scratch(), plain.scratch());
        let mut a = vec![0.0f32; 4 * n];
        let mut diffs = Vec::new();
        for step in 0..3 {
            // Step 0: a = 0; step 1: quad 0's roll command to 1 (5 clipped to 1); step 2: back.
            a[0] = if step == 1 { 5.0 } else { 0.0 };
            let out = task.step(&mut state, &mut ep, &a, &mut sc);
            let out_plain = plain.step(&mut plain_state, &mut ep_plain, &a, &mut sc_plain);
            diffs.push(out_plain.reward - out.reward);
        }
        assert_eq!(state, plain_state);
        let per_step = 1.0 / n as f64; // one quad changed by 1 of n
        assert_eq!(diffs[0], 0.0, "{base}: the first step is free");
        for d in &diffs[1..] {
            assert!((d - 0.25 * per_step).abs() < 1e-12, "{base}: {d}");
        }
        assert!((ep.terms[k] - 2.0 * per_step).abs() < 1e-12);
    }
}

/// Gate safety: the payload on gate 1's plane 0.1 m from its side edge (margin 0.2 m, half of
/// it used) costs `weight · 0.25`; at the centre nothing.
#[test]
fn gate_safety_costs_the_used_margin_near_the_plane() {
    let plain = Task::builtin("race1").unwrap();
    let task = race1_with("gate_safety = 4.0\ngate_safety_margin_m = 0.2");
    assert_eq!(task.term_names(), &["progress", "gate_safety"]);
    let g = task.track().unwrap().gates[0];
    for (offset, want) in [(0.0, 0.0), (0.65, 0.25)] {
        // Start 1 cm before the plane, at rest: the step ends where it began, to within
        // millimetres, so the violation is that of the start point.
        let p = g.centre - 0.01 * g.normal() + offset * g.rotation.col(1);
        let (s0, _, out0) = coast(&plain, p, 0.0, true);
        let (s1, ep1, out1) = coast(&task, p, 0.0, true);
        assert_eq!(s0, s1);
        let end = StateRef::new(&s1, task.model().layout()).payload_position();
        let v = slung_tasks::race::safety::violation(&g, end, 0.2, 1.0);
        assert!((v - want).abs() < 0.01, "offset {offset}: {v}");
        assert!((ep1.terms[1] - v).abs() < 1e-15);
        assert!((out0.reward - out1.reward - 4.0 * v).abs() < 1e-12);
    }
}

#[test]
fn a_passage_records_the_payloads_margin_to_the_frame() {
    let task = Task::builtin("race1").unwrap();
    let g = task.track().unwrap().gates[0];
    for (y, z, margin) in [(0.0, 0.0, 0.75), (0.5, -0.2, 0.25), (-0.1, 0.6, 0.15)] {
        let off = g.rotation.col(1) * y + g.rotation.col(2) * z;
        let (_, ep, _) = coast(&task, g.centre - 0.05 * g.normal() + off, 20.0, false);
        assert_eq!(ep.race.gates_passed, 1);
        // The payload flies straight along x for the few millimetres to the plane.
        assert!(
            (ep.race.last_passage_margin_m - margin).abs() < 2e-3,
            "({y}, {z}): {}",
            ep.race.last_passage_margin_m
        );
    }
    assert!(EpisodeState::default().race.last_passage_margin_m.is_nan());
}

#[test]
fn bad_values_are_refused_by_name() {
    for (line, field) in [
        ("link_compression = -1.0", "reward.link_compression"),
        ("link_tension_bound_n = 0.0", "reward.link_tension_bound_n"),
        (
            "link_tension_floor_n = 100.0",
            "reward.link_tension_floor_n",
        ),
        ("action_rate_penalty = nan", "reward.action_rate_penalty"),
        ("gate_safety = -0.1", "reward.gate_safety"),
        ("gate_safety_margin_m = 0.0", "reward.gate_safety_margin_m"),
    ] {
        let text = format!("extends = 'race1'\n[reward]\n{line}\n");
        let e = Task::from_toml_str(&text, "t").unwrap_err().to_string();
        assert!(e.contains(field), "{line}: {e}");
    }
    // A race-only term in a hover task is refused as meaning nothing there.
    let e = Task::from_toml_str("extends = 'hover1'\n[reward]\ngate_safety = 1.0\n", "t")
        .unwrap_err()
        .to_string();
    assert!(e.contains("reward.gate_safety"), "{e}");
}
