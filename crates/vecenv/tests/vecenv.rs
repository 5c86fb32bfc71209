//! Vectorized env contracts: determinism across thread counts and chunkings, auto-reset,
//! invalid actions, snapshots. Training-start strategies: tests/starts.rs.

use slung_tasks::{ResetMode, Rng, Task};
use slung_vecenv::{VecEnv, VecEnvConfig};

mod common;
use common::env;

fn random_actions(rng: &mut Rng, len: usize) -> Vec<f32> {
    (0..len).map(|_| rng.uniform(-1.0, 1.0) as f32).collect()
}

/// Same seed, 1 vs 2 threads: bit-identical observations, rewards, flags, states, logs,
/// over enough steps to include crashes and resets.
#[test]
fn results_are_bit_identical_across_thread_counts() {
    let mut a = env("hover3", 150, 42, 1);
    let mut b = env("hover3", 150, 42, 2);
    let mut rng = Rng::new(9, 9);
    let mut resets = 0;
    for _ in 0..300 {
        let act = random_actions(&mut rng, 150 * 12);
        a.step(&act).unwrap();
        b.step(&act).unwrap();
        assert_eq!(a.observations(), b.observations());
        assert_eq!(a.rewards(), b.rewards());
        assert_eq!(a.terminated(), b.terminated());
        assert_eq!(a.truncated(), b.truncated());
        resets += a.terminated().iter().filter(|&&t| t == 1).count();
    }
    assert_eq!(a.states(), b.states());
    assert_eq!(a.take_log(), b.take_log());
    assert!(
        resets > 10,
        "random actions should crash some envs ({resets})"
    );
}

/// Thread counts that give different chunkings (N = 150: chunks of 64, 50 and 22 envs; see
/// the crate docs) still give bit-identical observations, rewards, flags, states, episode
/// bookkeeping and logs, with auto-resets along the way.
#[test]
fn results_do_not_depend_on_the_chunking() {
    let mut envs: Vec<VecEnv> = [1, 3, 7].map(|t| env("hover3", 150, 7, t)).into();
    let mut rng = Rng::new(4, 4);
    let mut finished = 0;
    for _ in 0..200 {
        let act = random_actions(&mut rng, 150 * 12);
        for e in &mut envs {
            e.step(&act).unwrap();
        }
        let (a, rest) = envs.split_first().unwrap();
        for b in rest {
            assert_eq!(a.observations(), b.observations());
            assert_eq!(a.rewards(), b.rewards());
            assert_eq!(a.terminated(), b.terminated());
            assert_eq!(a.truncated(), b.truncated());
            assert_eq!(a.episode_lengths(), b.episode_lengths());
        }
        finished += (0..150).filter(|&i| a.finished(i).is_some()).count();
    }
    let logs: Vec<_> = envs.iter_mut().map(|e| e.take_log()).collect();
    for (b, log) in envs[1..].iter().zip(&logs[1..]) {
        assert_eq!(envs[0].states(), b.states());
        for i in 0..150 {
            assert_eq!(
                format!("{:?}", envs[0].episode(i)),
                format!("{:?}", b.episode(i))
            );
        }
        assert_eq!(&logs[0], log);
    }
    assert!(
        finished > 10,
        "random actions should end some episodes ({finished})"
    );
}

#[test]
fn different_seeds_draw_different_starts() {
    let a = env("hover1", 4, 1, 1);
    let b = env("hover1", 4, 2, 1);
    assert_ne!(a.observations(), b.observations());
    // Envs of one run differ from each other too.
    assert_ne!(a.state(0), a.state(1));
}

/// After the time limit: truncated = 1, terminated = 0, the observation is the fresh
/// episode's, episode length restarts, and the log counts a time-out.
#[test]
fn auto_reset_at_time_limit() {
    let mut e = env("hover1", 3, 0, 1);
    let max = e.task().max_episode_steps();
    e.set_episode_lengths(&[max - 2, 0, 5]).unwrap();
    let hover = (e.task().model().static_hover_thrusts()[0]
        / e.task().model().max_collective_thrust()
        * 2.0
        - 1.0) as f32;
    let act: Vec<f32> = [0.0, 0.0, 0.0, hover].repeat(3);
    e.step(&act).unwrap();
    assert_eq!(e.truncated(), &[0, 0, 0]);
    let before = e.state(0).to_vec();
    e.step(&act).unwrap();
    assert_eq!(e.truncated()[0], 1);
    assert_eq!(e.terminated()[0], 0);
    assert_eq!(e.episode_lengths()[0], 0);
    assert_eq!(e.episode_lengths()[1], 2);
    assert_ne!(e.state(0), &before[..]);
    let f = e.finished(0).unwrap();
    assert!(f.truncated && f.steps == max);
    let log = e.take_log();
    let get = |k: &str| log.iter().find(|(n, _)| n == k).unwrap().1;
    assert_eq!(get("episode/timeouts"), 1.0);
    assert_eq!(get("episode/count"), 1.0);
    assert!(e.set_episode_lengths(&[1, 2]).is_err());
}

/// NaN/inf actions terminate only the affected envs and are counted; shapes are checked.
#[test]
fn invalid_actions_terminate_only_their_env() {
    let mut e = env("hover3", 4, 0, 2);
    let mut act = vec![0.0f32; 4 * 12];
    act[12 + 3] = f32::NAN;
    act[36] = f32::INFINITY;
    e.step(&act).unwrap();
    assert_eq!(e.terminated(), &[0, 1, 0, 1]);
    assert!(e.observations().iter().all(|v| v.is_finite()));
    let log = e.take_log();
    assert_eq!(
        log.iter()
            .find(|(n, _)| n == "env/invalid_actions")
            .unwrap()
            .1,
        2.0
    );
    let err = e.step(&act[1..]).unwrap_err().to_string();
    assert!(err.contains("expected 48"), "{err}");
}

/// Without auto-reset a finished env is frozen until `reset`.
#[test]
fn eval_mode_freezes_finished_envs() {
    let mut e = VecEnv::new(
        Task::builtin("hover1").unwrap(),
        VecEnvConfig {
            num_envs: 2,
            seed: 0,
            threads: 1,
            mode: ResetMode::Eval,
            auto_reset: false,
        },
    )
    .unwrap();
    let mut act = vec![0.0f32; 8];
    act[0] = f32::NAN;
    e.step(&act).unwrap();
    assert!(!e.is_active(0) && e.is_active(1));
    let frozen = e.state(0).to_vec();
    act[0] = 0.0;
    e.step(&act).unwrap();
    assert_eq!(e.state(0), &frozen[..]);
    assert_eq!(e.rewards()[0], 0.0);
    e.reset();
    assert!(e.is_active(0));
}

/// A snapshot restored into other envs (of this VecEnv and of another with a different seed
/// and thread count) continues exactly as the original: same observations, rewards, flags,
/// states and race bookkeeping, step for step, through gate passages and episode ends.
#[test]
fn restored_snapshots_continue_bit_identically() {
    let eval = |n, seed, threads| {
        VecEnv::new(
            Task::builtin("race3").unwrap(),
            VecEnvConfig {
                num_envs: n,
                seed,
                threads,
                mode: ResetMode::Eval,
                auto_reset: false,
            },
        )
        .unwrap()
    };
    let mut a = eval(4, 3, 1);
    let mut b = eval(3, 11, 2);
    let mut rng = Rng::new(5, 5);
    let ad = a.act_dim();
    for _ in 0..20 {
        a.step(&random_actions(&mut rng, 4 * ad)).unwrap();
    }
    let snap = a.snapshot(1).unwrap();
    assert_eq!(snap.episode.steps, 20);
    a.restore(3, &snap).unwrap();
    for i in 0..3 {
        b.restore(i, &snap).unwrap();
    }
    let od = a.obs_dim();
    assert_eq!(
        &a.observations()[od..2 * od],
        &b.observations()[2 * od..3 * od]
    );
    let mut active_steps = 0;
    for _ in 0..200 {
        let row = random_actions(&mut rng, ad);
        let act_a: Vec<f32> = (0..4).flat_map(|_| row.clone()).collect();
        let act_b: Vec<f32> = (0..3).flat_map(|_| row.clone()).collect();
        a.step(&act_a).unwrap();
        b.step(&act_b).unwrap();
        for (ea, eb) in [(1, 0), (3, 1), (3, 2)] {
            assert_eq!(a.state(ea), b.state(eb));
            // NaN marks times not yet reached, so compare the bookkeeping as printed.
            assert_eq!(
                format!("{:?}", a.episode(ea)),
                format!("{:?}", b.episode(eb))
            );
            assert_eq!(a.rewards()[ea], b.rewards()[eb]);
            assert_eq!(a.terminated()[ea], b.terminated()[eb]);
            assert_eq!(
                &a.observations()[ea * od..(ea + 1) * od],
                &b.observations()[eb * od..(eb + 1) * od]
            );
        }
        active_steps += usize::from(a.is_active(1));
    }
    assert!(active_steps > 0);
    // A finished env comes back to life when restored.
    assert!(
        !a.is_active(1),
        "random actions should end the episode within 220 steps"
    );
    a.restore(1, &snap).unwrap();
    assert!(a.is_active(1));
    assert_eq!(a.episode(1).steps, 20);
}

/// With `[observation] previous_action`, a snapshot carries the last applied action: restored
/// into a fresh env, the observation shows it, and the two envs continue identically.
#[test]
fn snapshots_carry_the_previous_action() {
    let text = format!(
        "{}\n[observation]\nprevious_action = true\n",
        slung_tasks::builtin_toml("race3").unwrap()
    );
    let eval = |seed| {
        VecEnv::new(
            Task::from_toml_str(&text, "race3 + previous action").unwrap(),
            VecEnvConfig {
                num_envs: 2,
                seed,
                threads: 1,
                mode: ResetMode::Eval,
                auto_reset: false,
            },
        )
        .unwrap()
    };
    let (mut a, mut b) = (eval(1), eval(2));
    let (od, ad) = (a.obs_dim(), a.act_dim());
    let mut rng = Rng::new(9, 9);
    let mut last = vec![];
    for _ in 0..5 {
        last = random_actions(&mut rng, 2 * ad);
        a.step(&last).unwrap();
    }
    let clipped: Vec<f32> = last[ad..].iter().map(|v| v.clamp(-1.0, 1.0)).collect();
    assert_eq!(&a.observations()[2 * od - ad..2 * od], &clipped[..]);
    b.restore(0, &a.snapshot(1).unwrap()).unwrap();
    assert_eq!(&b.observations()[..od], &a.observations()[od..2 * od]);
    for _ in 0..10 {
        let row = random_actions(&mut rng, ad);
        a.step(&[row.clone(), row.clone()].concat()).unwrap();
        b.step(&[row.clone(), row].concat()).unwrap();
        assert_eq!(&b.observations()[..od], &a.observations()[od..2 * od]);
    }
}

#[test]
fn snapshots_that_do_not_fit_are_refused() {
    let mut a = env("race3", 2, 0, 1);
    let mut h = env("hover1", 2, 0, 1);
    let err = a.snapshot(2).unwrap_err().to_string();
    assert!(
        err.contains("index 2") && err.contains("num_envs = 2"),
        "{err}"
    );
    let snap = a.snapshot(0).unwrap();
    let before = h.state(0).to_vec();
    let err = h.restore(0, &snap).unwrap_err().to_string();
    assert!(err.contains("race3") && err.contains("hover1"), "{err}");
    assert_eq!(h.state(0), &before[..]);
    let mut bad = snap.clone();
    bad.state[4] = f64::NAN;
    let err = a.restore(1, &bad).unwrap_err().to_string();
    assert!(err.contains("value 4") && err.contains("NaN"), "{err}");
    let mut bad = snap.clone();
    bad.episode.race.next_gate = 7;
    let err = a.restore(1, &bad).unwrap_err().to_string();
    assert!(err.contains("next gate 7"), "{err}");
    assert!(a.restore(0, &snap).is_ok());
    let err = a.restore(5, &snap).unwrap_err().to_string();
    assert!(err.contains("index 5"), "{err}");
}
