//! Race demonstration starts: the hover configuration tilted onto a reference line, validation,
//! and the fraction of training resets drawn from them.

use glam::DVec3;
use slung_dynamics::StateRef;
use slung_tasks::{EpisodeState, ResetMode, Rng, Task};

/// A demo start puts the payload on the line (position, velocity) with the whole hover
/// configuration tilted onto the line's thrust direction: for one quad its thrust axis is that
/// direction; for three, their mean thrust axis is (the cone is symmetric). Everything
/// translates rigidly: links unit and not rotating, every quad moving with the payload.
#[test]
fn demo_start_tilts_the_hover_configuration_onto_the_line() {
    use slung_tasks::race::{demo_start, DemoStart};
    for name in ["race1", "race3"] {
        let task = Task::builtin(name).unwrap();
        let model = task.model();
        let track = task.track().unwrap();
        let rc = task.race_config().unwrap();
        let dir = DVec3::new(0.6, -0.3, 1.0).normalize();
        let demo = DemoStart::new(
            [2.0, -1.0, 3.0],
            [9.0, 2.0, -1.5],
            (2.0 * dir).to_array(),
            3,
            track.len(),
            "demo",
        )
        .unwrap();
        assert!((demo.thrust_dir - dir).length() < 1e-12, "normalized");
        let mut s = vec![0.0; task.state_dim()];
        demo_start(&rc.start, track, model, &demo, &mut s);
        let v = StateRef::new(&s, model.layout());
        assert!((v.payload_position() - DVec3::new(2.0, -1.0, 3.0)).length() < 1e-12);
        assert!((v.payload_velocity() - DVec3::new(9.0, 2.0, -1.5)).length() < 1e-12);
        let mut mean_axis = DVec3::ZERO;
        for i in 0..model.n() {
            assert!((v.link_direction(i).length() - 1.0).abs() < 1e-12);
            assert_eq!(v.link_angular_velocity(i), DVec3::ZERO);
            assert_eq!(v.quad_angular_velocity(i), DVec3::ZERO);
            assert!((v.quad_velocity(model, i) - v.payload_velocity()).length() < 1e-12);
            // Links point from the quads down onto the payload: against the thrust.
            assert!(
                v.link_direction(i).dot(dir) < 0.0,
                "{name}: quad {i} above the payload"
            );
            mean_axis += v.quad_rotation(i).z_axis;
        }
        let angle = mean_axis.normalize().angle_between(dir);
        assert!(
            angle < 1e-9,
            "{name}: mean thrust axis {angle} rad off the line's"
        );
    }
}

/// Bad demo starts are refused naming what is wrong.
#[test]
fn malformed_demo_starts_are_refused() {
    use slung_tasks::race::DemoStart;
    let err = |r: Result<DemoStart, slung_tasks::TaskError>| r.unwrap_err().to_string();
    let e = err(DemoStart::new(
        [f64::NAN, 0., 0.],
        [0.; 3],
        [0., 0., 1.],
        0,
        7,
        "demo[4]",
    ));
    assert!(e.contains("demo[4]") && e.contains("finite"), "{e}");
    let e = err(DemoStart::new([0.; 3], [0.; 3], [0.; 3], 0, 7, "demo[5]"));
    assert!(e.contains("demo[5]") && e.contains("non-zero"), "{e}");
    let e = err(DemoStart::new(
        [0.; 3],
        [0.; 3],
        [0., 0., 1.],
        7,
        7,
        "demo[6]",
    ));
    assert!(e.contains("demo[6]") && e.contains("next gate 7"), "{e}");
}

/// A training reset with demos draws them with the given fraction and starts mid-lap at the
/// demo's gate; with fraction 0 it draws exactly what a reset without demos draws, and eval
/// resets ignore demos.
#[test]
fn training_resets_draw_demo_starts_with_their_fraction() {
    use slung_tasks::race::DemoStart;
    use slung_tasks::{DemoStarts, ResetContext};
    let task = Task::builtin("race3").unwrap();
    let gates = task.track().unwrap().len();
    let demos = [DemoStart::new(
        [1.0, 2.0, 4.0],
        [5.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        4,
        gates,
        "d",
    )
    .unwrap()];
    let sd = task.state_dim();
    let draw = |mode, ctx: &ResetContext<'_>, seed| {
        let (mut s, mut ep) = (vec![0.0; sd], EpisodeState::default());
        task.reset_with(mode, &mut Rng::new(seed, 0), &mut s, &mut ep, ctx);
        (s, ep)
    };
    let none = ResetContext::default();
    let zero = ResetContext {
        demo: Some(DemoStarts {
            starts: &demos,
            states: &[],
            fraction: 0.0,
        }),
        ..Default::default()
    };
    let all = ResetContext {
        demo: Some(DemoStarts {
            starts: &demos,
            states: &[],
            fraction: 1.0,
        }),
        ..Default::default()
    };
    let half = ResetContext {
        demo: Some(DemoStarts {
            starts: &demos,
            states: &[],
            fraction: 0.5,
        }),
        ..Default::default()
    };
    let mut on_demo = 0;
    for seed in 0..200 {
        let plain = draw(ResetMode::Train, &none, seed).0;
        assert_eq!(
            plain,
            draw(ResetMode::Train, &zero, seed).0,
            "fraction 0 changes nothing"
        );
        let (s, ep) = draw(ResetMode::Train, &all, seed);
        let p = StateRef::new(&s, task.model().layout()).payload_position();
        assert!(
            (p - DVec3::new(1.0, 2.0, 4.0)).length() < 0.2,
            "disturbed around the demo"
        );
        assert_eq!(ep.race.next_gate, 4);
        assert!(!ep.race.from_start);
        let (s, ep) = draw(ResetMode::Eval, &all, seed);
        assert!(
            ep.race.from_start && ep.race.next_gate == 0,
            "eval ignores demos"
        );
        assert!((StateRef::new(&s, task.model().layout()).payload_position() - p).length() > 1.0);
        if !draw(ResetMode::Train, &half, seed).1.race.from_start {
            on_demo += 1;
        }
    }
    assert!(
        (70..=130).contains(&on_demo),
        "{on_demo} of 200 on demos at fraction 0.5"
    );
}

/// Whole-state demo starts (`DemoState`, e.g. the nodes of a planned lap): a training reset on
/// one copies the state (then the start disturbance) and flies toward its gate; drawn among the
/// line starts uniformly; bad states are refused by name.
#[test]
fn whole_state_demo_starts_copy_the_state() {
    use slung_tasks::race::{DemoStart, DemoState};
    use slung_tasks::{DemoStarts, ResetContext};
    let task = Task::builtin("race3").unwrap();
    let model = task.model();
    let gates = task.track().unwrap().len();
    let mut planned = vec![0.0; task.state_dim()];
    let mut ep = EpisodeState::default();
    task.reset_with(
        ResetMode::Eval,
        &mut Rng::new(1, 0),
        &mut planned,
        &mut ep,
        &ResetContext::default(),
    );
    planned[0] += 3.0; // the payload (and so the whole formation) 3 m along x, moving
    planned[3] = 7.0;
    let states = [DemoState::new(model, planned.clone(), 5, gates, "s").unwrap()];
    let line = [DemoStart::new([9.0, 9.0, 4.0], [0.0; 3], [0.0, 0.0, 1.0], 2, gates, "d").unwrap()];
    let sd = task.state_dim();
    let draw = |starts: &[DemoStart], seed| {
        let ctx = ResetContext {
            demo: Some(DemoStarts {
                starts,
                states: &states,
                fraction: 1.0,
            }),
            ..Default::default()
        };
        let (mut s, mut ep) = (vec![0.0; sd], EpisodeState::default());
        task.reset_with(
            ResetMode::Train,
            &mut Rng::new(seed, 0),
            &mut s,
            &mut ep,
            &ctx,
        );
        (s, ep)
    };
    let (mut on_state, mut on_line) = (0, 0);
    for seed in 0..100 {
        let (s, ep) = draw(&[], seed);
        let p = StateRef::new(&s, model.layout()).payload_position();
        let want = StateRef::new(&planned, model.layout()).payload_position();
        assert!(
            (p - want).length() < 0.2,
            "disturbed around the planned state"
        );
        assert!(StateRef::new(&s, model.layout()).payload_velocity().x > 6.0);
        assert_eq!(ep.race.next_gate, 5);
        assert!(!ep.race.from_start);
        match draw(&line, seed).1.race.next_gate {
            5 => on_state += 1,
            2 => on_line += 1,
            g => panic!("next gate {g}"),
        }
    }
    assert!(on_state > 25 && on_line > 25, "{on_state} / {on_line}");
    let short = DemoState::new(model, vec![0.0; 5], 0, gates, "demo[3]").unwrap_err();
    assert!(short.to_string().contains("demo[3]"), "{short}");
    let mut bent = planned.clone();
    bent[13] += 0.1; // link 0's direction off the unit sphere
    let e = DemoState::new(model, bent, 0, gates, "demo[4]").unwrap_err();
    assert!(e.to_string().contains("link 0"), "{e}");
    let e = DemoState::new(model, planned, 7, gates, "demo[5]").unwrap_err();
    assert!(e.to_string().contains("next gate 7"), "{e}");
}
