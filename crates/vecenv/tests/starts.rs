//! Training-start strategies through the public API: distributed initialization (restarts in
//! the latest crash's segment, from saved states), the curriculum (level schedule, wider
//! starts), demonstration starts (validation, fraction, eval ignores them), and their
//! determinism across thread counts.

use slung_tasks::race::DemoStart;
use slung_tasks::{builtin_toml, ResetMode, Rng, Task, Termination};
use slung_vecenv::{VecEnv, VecEnvConfig};

mod common;
use common::{env, env_of};

/// race1 with its TOML text edited by `(from, to)` replacements (each must match).
fn race1_with(edits: &[(&str, &str)]) -> Task {
    let mut text = builtin_toml("race1").unwrap().to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "race1.toml has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    Task::from_toml_str(&text, "race1 edited").unwrap()
}

const NO_DISTRIBUTED_INIT: (&str, &str) = (
    "[task.race.distributed_init]\nenabled = true",
    "[task.race.distributed_init]\nenabled = false",
);

/// Near-hover actions with noise: some envs live long enough to save states, some crash.
fn noisy_hover(rng: &mut Rng, n: usize, ad: usize) -> Vec<f32> {
    (0..n * ad)
        .map(|k| {
            if k % 4 == 3 {
                0.2 * rng.uniform(-1.0, 1.0) as f32 - 0.1
            } else {
                0.4 * rng.uniform(-1.0, 1.0) as f32
            }
        })
        .collect()
}

fn demo(gate: u32) -> DemoStart {
    DemoStart {
        position: glam::DVec3::new(0.0, 0.0, 3.0),
        velocity: glam::DVec3::new(4.0, 0.0, 0.0),
        thrust_dir: glam::DVec3::Z,
        next_gate: gate,
    }
}
/// Race training with distributed initialization and the curriculum on: still bit-identical
/// across thread counts (the segment pool is updated in env order after each step).
#[test]
fn race_training_strategies_are_deterministic_across_thread_counts() {
    let mut a = env("race3", 64, 5, 1);
    let mut b = env("race3", 64, 5, 2);
    let mut rng = Rng::new(3, 3);
    for _ in 0..200 {
        // Mostly hover thrust with noise: some envs live long enough to save states, some crash.
        let act: Vec<f32> = (0..64 * 12)
            .map(|k| {
                if k % 4 == 3 {
                    -0.2 + 0.3 * rng.uniform(-1.0, 1.0) as f32
                } else {
                    0.3 * rng.uniform(-1.0, 1.0) as f32
                }
            })
            .collect();
        a.step(&act).unwrap();
        b.step(&act).unwrap();
        assert_eq!(a.observations(), b.observations());
        assert_eq!(a.rewards(), b.rewards());
    }
    assert_eq!(a.states(), b.states());
}

/// The curriculum level rises linearly with steps taken and saturates at 1; distributed
/// initialization restarts some envs away from the start pose once states are saved.
#[test]
fn curriculum_rises_and_distributed_init_restarts_mid_track() {
    let task = Task::builtin("race1").unwrap();
    let ramp = task.race_config().unwrap().curriculum.ramp_steps;
    let mut e = VecEnv::new(
        task,
        VecEnvConfig {
            num_envs: 50,
            seed: 1,
            threads: 1,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(e.curriculum_level(), 0.0);
    e.set_steps_taken(ramp / 2);
    assert!((e.curriculum_level() - 0.5).abs() < 1e-12);
    e.set_steps_taken(10 * ramp);
    assert_eq!(e.curriculum_level(), 1.0);
    e.set_steps_taken(0);
    // Fly the payload toward gate 1 with a crude open-loop action so states get saved, then
    // let envs crash; count resets that did not start at the start pose.
    let mut rng = Rng::new(0, 0);
    let mut mid_track = 0;
    for _ in 0..600 {
        let act: Vec<f32> = (0..50 * 4)
            .map(|k| {
                if k % 4 == 3 {
                    0.2 * rng.uniform(-1.0, 1.0) as f32 - 0.1
                } else {
                    0.4 * rng.uniform(-1.0, 1.0) as f32
                }
            })
            .collect();
        e.step(&act).unwrap();
        for i in 0..50 {
            if e.episode_lengths()[i] == 0 && !e.episode(i).race.from_start {
                mid_track += 1;
            }
        }
    }
    assert!(mid_track > 0, "some resets must come from saved states");
}

/// Demo starts: refused with a clear error when malformed; with fraction 1 every training
/// auto-reset starts mid-lap at a demo's gate, and eval envs ignore them.
#[test]
fn demo_starts_are_validated_and_used_by_training_resets() {
    use slung_tasks::race::DemoStart;
    let demo = |gate| DemoStart {
        position: glam::DVec3::new(0.0, 0.0, 3.0),
        velocity: glam::DVec3::new(4.0, 0.0, 0.0),
        thrust_dir: glam::DVec3::Z,
        next_gate: gate,
    };
    let mut hover = env("hover1", 4, 0, 1);
    let e = hover.set_demo_starts(vec![demo(0)], 0.5).unwrap_err();
    assert!(e.to_string().contains("not a race task"), "{e}");
    let mut race = env("race1", 16, 0, 1);
    let e = race.set_demo_starts(vec![demo(0)], 1.5).unwrap_err();
    assert!(e.to_string().contains("demo_fraction"), "{e}");
    let e = race
        .set_demo_starts(vec![demo(0), demo(9)], 0.5)
        .unwrap_err();
    assert!(
        e.to_string().contains("start 1") && e.to_string().contains("next gate 9"),
        "{e}"
    );
    let mut nan = demo(0);
    nan.velocity.y = f64::NAN;
    let e = race.set_demo_starts(vec![demo(1), nan], 0.5).unwrap_err();
    assert!(
        e.to_string().contains("start 1") && e.to_string().contains("finite"),
        "{e}"
    );
    let e = race.set_demo_starts(vec![], 0.5).unwrap_err();
    assert!(e.to_string().contains("no starts"), "{e}");
    race.set_demo_starts(vec![], 0.0).unwrap();
    assert_eq!(race.demo_starts(), None);
    race.set_demo_starts(vec![demo(5)], 1.0).unwrap();
    assert_eq!(race.demo_starts(), Some((1, 1.0)));
    // Zero thrust: every env falls and crashes; each restart is on the demo.
    let act = vec![-1.0f32; 16 * 4];
    let mut restarts = 0;
    for _ in 0..200 {
        race.step(&act).unwrap();
        for i in 0..16 {
            if race.finished(i).is_some() {
                restarts += 1;
                let ep = race.episode(i);
                assert!(!ep.race.from_start && ep.race.next_gate == 5);
            }
        }
    }
    assert!(restarts >= 16, "{restarts} restarts");
    let mut eval = VecEnv::new(
        Task::builtin("race1").unwrap(),
        VecEnvConfig {
            num_envs: 4,
            mode: ResetMode::Eval,
            ..Default::default()
        },
    )
    .unwrap();
    eval.set_demo_starts(vec![demo(5)], 1.0).unwrap();
    let mut eval_restarts = 0;
    for _ in 0..200 {
        eval.step(&act[..16]).unwrap();
        for i in 0..4 {
            if eval.finished(i).is_some() && eval.is_active(i) {
                eval_restarts += 1;
                assert!(eval.episode(i).race.from_start && eval.episode(i).race.next_gate == 0);
            }
        }
    }
    assert!(eval_restarts >= 4, "{eval_restarts} eval restarts");
}

/// Whole-state demo starts: refused by name when malformed; they replace line starts; with
/// fraction 1 every training auto-reset starts from the state (moved by at most the start
/// disturbance, the curriculum's included) toward its gate; the same across thread counts.
#[test]
fn whole_state_demo_starts_are_validated_and_used_by_training_resets() {
    use slung_tasks::race::DemoState;
    let mut race = env("race1", 16, 0, 1);
    let mut planned = race.state(0).to_vec();
    planned[0] += 2.0; // the payload (and the formation) 2 m along x, moving at 5 m/s
    planned[3] = 5.0;
    let demo = |state: &[f64], next_gate| DemoState {
        state: state.to_vec(),
        next_gate,
    };
    let e = race
        .set_demo_states(vec![demo(&planned, 1), demo(&planned[..10], 1)], 0.5)
        .unwrap_err();
    assert!(e.to_string().contains("state 1"), "{e}");
    let mut bent = planned.clone();
    bent[6] = 2.0; // payload attitude not a unit quaternion
    let e = race.set_demo_states(vec![demo(&bent, 1)], 0.5).unwrap_err();
    assert!(e.to_string().contains("payload attitude"), "{e}");
    let e = race
        .set_demo_states(vec![demo(&planned, 9)], 0.5)
        .unwrap_err();
    assert!(e.to_string().contains("next gate 9"), "{e}");
    race.set_demo_starts(vec![demo_line(5)], 1.0).unwrap();
    race.set_demo_states(vec![demo(&planned, 3)], 1.0).unwrap();
    assert_eq!(
        race.demo_starts(),
        Some((1, 1.0)),
        "the states replace the line"
    );
    let mut two = env("race1", 16, 0, 2);
    two.set_demo_states(vec![demo(&planned, 3)], 1.0).unwrap();
    let act = vec![-1.0f32; 16 * 4];
    let mut restarts = 0;
    for _ in 0..200 {
        race.step(&act).unwrap();
        two.step(&act).unwrap();
        for i in 0..16 {
            assert_eq!(race.state(i), two.state(i), "thread counts differ");
            if race.finished(i).is_some() {
                restarts += 1;
                let ep = race.episode(i);
                assert!(!ep.race.from_start && ep.race.next_gate == 3);
                // race1's start disturbance: 0.1 m, plus the curriculum's 1 m at its level.
                let reach = 0.1 + 1.0 * race.curriculum_level() + 1e-9;
                let s = race.state(i);
                assert!((s[0] - planned[0]).abs() <= reach && s[3] > 3.0, "{s:?}");
            }
        }
    }
    assert!(restarts >= 16, "{restarts} restarts");
}

fn demo_line(gate: u32) -> DemoStart {
    demo(gate)
}

/// Distributed initialization: a training restart away from the start pose happens only once
/// an episode has crashed in a segment holding saved states; it restarts in the segment of the
/// latest crash (the last in env order of the previous steps), from a state saved there (every
/// `save_every` steps of an env's episode), moved by at most the start disturbance per axis.
#[test]
fn distributed_init_restarts_in_the_latest_crash_segment_from_saved_states() {
    let mut e = env("race1", 50, 1, 2);
    let rc = e.task().race_config().unwrap().clone();
    let every = rc.distributed_init.save_every;
    let gates = e.task().track().unwrap().len();
    let (n, ad) = (e.num_envs(), e.act_dim());
    // Spread the envs over the segments (their next gate), so that crashes and saved states
    // fall in several segments.
    for i in 0..n {
        let mut snap = e.snapshot(i).unwrap();
        snap.episode.race.next_gate = (i % gates) as u32;
        e.restore(i, &snap).unwrap();
    }
    let mut restart_segments = std::collections::BTreeSet::new();
    // Payload positions of the states the pool saved, per segment (a superset: the pool's
    // ring buffers forget the oldest), and the latest crash's segment.
    let mut saved: Vec<Vec<[f64; 3]>> = vec![Vec::new(); gates];
    let mut crash_segment: Option<u32> = None;
    let (mut mid_track, mut from_start) = (0, 0);
    let mut rng = Rng::new(0, 0);
    for _ in 0..600 {
        let r = rc.start.position_m + e.curriculum_level() * rc.curriculum.position_m + 1e-9;
        let seg_before = crash_segment;
        let saved_before: Vec<usize> = saved.iter().map(Vec::len).collect();
        e.step(&noisy_hover(&mut rng, n, ad)).unwrap();
        for i in 0..n {
            let Some(f) = e.finished(i) else {
                let ep = e.episode(i);
                if ep.steps > 0 && ep.steps % every == 0 {
                    let s = e.state(i);
                    saved[ep.race.next_gate as usize].push([s[0], s[1], s[2]]);
                }
                continue;
            };
            let crashed = matches!(f.termination, Some(Termination::Crash(_)));
            let ep = e.episode(i);
            if ep.race.from_start {
                from_start += 1;
            } else {
                mid_track += 1;
                let seg = seg_before.expect("a mid-track restart before any crash");
                assert_eq!(ep.race.next_gate, seg);
                restart_segments.insert(seg);
                let p = &e.state(i)[..3];
                let near = saved[seg as usize][..saved_before[seg as usize]]
                    .iter()
                    .any(|q| (0..3).all(|k| (p[k] - q[k]).abs() <= r));
                assert!(near, "restart at {p:?} is no saved state of segment {seg}");
            }
            if crashed {
                crash_segment = Some(f.episode.race.next_gate);
            }
        }
    }
    assert!(mid_track > 0, "some resets must come from saved states");
    assert!(
        from_start > 0,
        "start_fraction keeps some resets at the start pose"
    );
    assert!(
        restart_segments.len() > 1,
        "restarts in one segment only: {restart_segments:?}"
    );
}

/// The curriculum: level `initial + (1 − initial) · min(steps / ramp, 1)`, one step per
/// `step()`, reported in the log (race tasks only); 0 when switched off and for hover. Its
/// level widens the training starts: each payload coordinate within `position_m + level ·
/// curriculum.position_m` of the track's start, and at level 1 well beyond `position_m`.
#[test]
fn curriculum_level_follows_its_schedule_and_widens_the_starts() {
    let task = race1_with(&[NO_DISTRIBUTED_INIT, ("initial = 0.0", "initial = 0.4")]);
    let rc = task.race_config().unwrap().clone();
    let ramp = rc.curriculum.ramp_steps;
    let start = task.track().unwrap().spec.start.position;
    let mut e = env_of(task, 32, 2, 1);
    assert_eq!(e.curriculum_level(), 0.4);
    let act = vec![-1.0f32; 32 * 4];
    for k in 1..=3u64 {
        e.step(&act).unwrap();
        assert_eq!(e.steps_taken(), k);
        assert_eq!(e.curriculum_level(), 0.4 + 0.6 * (k as f64 / ramp as f64));
    }
    e.set_steps_taken(ramp / 4);
    assert!((e.curriculum_level() - 0.55).abs() < 1e-12);
    let log = e.take_log();
    let logged = log.iter().find(|(k, _)| k == "train/curriculum_level");
    assert_eq!(logged.map(|(_, v)| *v), Some(e.curriculum_level()));
    // Zero thrust: every env falls and restarts; all restarts are at the start pose.
    let spread = |e: &mut VecEnv, steps: u64| {
        e.set_steps_taken(steps);
        let level = e.curriculum_level();
        let mut widest: f64 = 0.0;
        let mut restarts = 0;
        for _ in 0..150 {
            e.set_steps_taken(steps);
            e.step(&act).unwrap();
            for i in 0..32 {
                if e.finished(i).is_some() {
                    restarts += 1;
                    assert!(e.episode(i).race.from_start);
                    let p = &e.state(i)[..3];
                    let d = (0..3).map(|k| (p[k] - start[k]).abs()).fold(0.0, f64::max);
                    let r = rc.start.position_m + level * rc.curriculum.position_m;
                    assert!(d <= r + 1e-9, "level {level}: start {d} m off > {r} m");
                    widest = widest.max(d);
                }
            }
        }
        assert!(restarts >= 32, "{restarts} restarts");
        widest
    };
    let widest = spread(&mut e, 10 * ramp);
    assert_eq!(e.curriculum_level(), 1.0);
    assert!(
        widest > 3.0 * rc.start.position_m,
        "level 1: widest {widest} m"
    );
    // Switched off: level 0 whatever the steps; hover tasks have none and do not log one.
    let mut off = env_of(
        race1_with(&[("enabled = true\ninitial", "enabled = false\ninitial")]),
        2,
        0,
        1,
    );
    off.set_steps_taken(10 * ramp);
    assert_eq!(off.curriculum_level(), 0.0);
    let mut hover = env("hover1", 2, 0, 1);
    hover.set_steps_taken(10 * ramp);
    assert_eq!(hover.curriculum_level(), 0.0);
    assert!(hover
        .take_log()
        .iter()
        .all(|(k, _)| k != "train/curriculum_level"));
}

/// Demo starts at fraction 0 change nothing (bit-identical to none, here with distributed
/// initialization on); at fraction 0.5 about half of the training restarts are on the demo,
/// the others at the start pose.
#[test]
fn demo_start_fraction_is_the_share_of_training_restarts() {
    let act = vec![-1.0f32; 64 * 4];
    let mut plain = env("race1", 64, 3, 1);
    let mut zero = env("race1", 64, 3, 2);
    zero.set_demo_starts(vec![demo(5)], 0.0).unwrap();
    assert_eq!(zero.demo_starts(), Some((1, 0.0)));
    for _ in 0..150 {
        plain.step(&act).unwrap();
        zero.step(&act).unwrap();
        assert_eq!(plain.observations(), zero.observations());
    }
    assert_eq!(plain.states(), zero.states());
    // Without distributed initialization, so that a restart off the start pose is a demo's.
    let mut half = env_of(race1_with(&[NO_DISTRIBUTED_INIT]), 64, 3, 1);
    half.set_demo_starts(vec![demo(5)], 0.5).unwrap();
    let (mut on_demo, mut restarts) = (0, 0);
    for _ in 0..300 {
        half.step(&act).unwrap();
        for i in 0..64 {
            if half.finished(i).is_some() {
                restarts += 1;
                let ep = half.episode(i);
                if ep.race.from_start {
                    assert_eq!(ep.race.next_gate, 0);
                } else {
                    assert_eq!(ep.race.next_gate, 5);
                    on_demo += 1;
                }
            }
        }
    }
    let share = on_demo as f64 / restarts as f64;
    assert!(restarts > 100, "{restarts} restarts");
    assert!(
        (share - 0.5).abs() < 0.15,
        "{on_demo} of {restarts} restarts on the demo"
    );
}
