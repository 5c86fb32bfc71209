//! Hover evaluation: final position error and speed over the last second, crashes.

use anyhow::Result;
use serde::Serialize;
use slung_policy_runtime::Policy;
use slung_tasks::{ResetMode, Task};

use super::physics::PhysicsSummary;
use super::report::ReportInput;
use super::stats::{min_mean_max, Spread};
use super::{
    drive, ended, eval_env, fmt_opt, write_report, write_summary, EndInfo, EvalArgs, Mean, RunInfo,
};

/// A hover figure over the episodes that have it (those that ran to the time limit).
#[derive(Debug, Serialize)]
struct MeanMax {
    mean: Option<f64>,
    max: Option<f64>,
    #[serde(flatten)]
    spread: Spread,
}

#[derive(Debug, Serialize, Clone)]
struct EpisodeOut {
    episode: usize,
    crashed: bool,
    termination: Option<String>,
    crash_position: Option<[f64; 3]>,
    impact_speed_mps: Option<f64>,
    duration_s: f64,
    final_position_error_m: Option<f64>,
    /// Mean payload offset from the goal over the last second [m, world].
    final_offset_m: Option<[f64; 3]>,
    final_speed_mps: Option<f64>,
    /// Mean quad body-rate norm over the last second, averaged over quads [rad/s].
    final_body_rate_radps: Option<f64>,
    episode_return: f64,
}

#[derive(Debug, Serialize)]
struct EvalOut {
    task: String,
    episodes: usize,
    crashes: usize,
    final_position_error_m: MeanMax,
    final_speed_mps: MeanMax,
    episode_return: Mean,
    #[serde(flatten)]
    physics: PhysicsSummary,
    #[serde(flatten)]
    run: RunInfo,
    per_episode: Vec<EpisodeOut>,
}

fn mean_max(v: &[f64]) -> MeanMax {
    let s = min_mean_max(v);
    MeanMax {
        mean: s.map(|s| s.mean),
        max: s.map(|s| s.max),
        spread: Spread::of(v),
    }
}

/// Hover evaluation of `task` (a hover task) with `policy`.
pub(super) fn run(args: &EvalArgs, policy: &Policy, task: Task) -> Result<()> {
    let goal = task.hover_goal().expect("a task is either hover or race");
    let name = task.name().to_string();
    let n_quads = task.model().n();
    let dt = task.control_dt();
    let max_steps = task.max_episode_steps_for(ResetMode::Eval) as usize;
    let window = ((1.0 / dt).round() as usize).clamp(1, max_steps);
    let n = args.episodes;
    let mut env = eval_env(task, args)?;
    let model = env.task().model().clone();
    let mut dist_sum = vec![0.0; n];
    let mut offset_sum = vec![glam::DVec3::ZERO; n];
    let mut rate_sum = vec![0.0; n];
    let mut speed_sum = vec![0.0; n];
    let mut window_steps = vec![0usize; n];
    let mut episodes: Vec<Option<EpisodeOut>> = vec![None; n];
    let driven = drive(&mut env, policy, max_steps, args, |step, e, env| {
        let fin = env.finished(e).copied();
        let terminated = fin.is_some_and(|f| f.termination.is_some());
        if !terminated && step + window >= max_steps {
            let s = slung_dynamics::StateRef::new(env.state(e), model.layout());
            dist_sum[e] += (s.payload_position() - goal).length();
            offset_sum[e] += s.payload_position() - goal;
            rate_sum[e] += (0..n_quads)
                .map(|i| s.quad_angular_velocity(i).length())
                .sum::<f64>()
                / n_quads as f64;
            speed_sum[e] += s.payload_velocity().length();
            window_steps[e] += 1;
        }
        if let Some(f) = fin {
            let EndInfo {
                crashed,
                what,
                pos,
                speed,
            } = EndInfo::of(f.termination);
            let full = window_steps[e] == window;
            episodes[e] = Some(EpisodeOut {
                episode: e,
                crashed,
                termination: what,
                crash_position: pos,
                impact_speed_mps: speed,
                duration_s: f64::from(f.steps) * dt,
                final_position_error_m: full.then(|| dist_sum[e] / window as f64),
                final_offset_m: full.then(|| (offset_sum[e] / window as f64).to_array()),
                final_body_rate_radps: full.then(|| rate_sum[e] / window as f64),
                final_speed_mps: full.then(|| speed_sum[e] / window as f64),
                episode_return: f.ret,
            });
        }
    })?;
    let per_episode = ended(episodes);
    let crashes = per_episode.iter().filter(|e| e.crashed).count();
    let errs: Vec<f64> = per_episode
        .iter()
        .filter_map(|e| e.final_position_error_m)
        .collect();
    let speeds: Vec<f64> = per_episode
        .iter()
        .filter_map(|e| e.final_speed_mps)
        .collect();
    let out = EvalOut {
        task: name.clone(),
        episodes: n,
        crashes,
        final_position_error_m: mean_max(&errs),
        final_speed_mps: mean_max(&speeds),
        episode_return: Mean::over(per_episode.iter().map(|e| e.episode_return), n),
        physics: driven.physics,
        run: RunInfo::new(args, max_steps, dt),
        per_episode,
    };
    outln!(
        "policy {}  task {} (n = {})  {} episodes of {:.1} s  seed {}",
        out.run.policy,
        out.task,
        n_quads,
        n,
        out.run.episode_seconds,
        out.run.seed
    );
    outln!(
        "{:>7} {:>10} {:>10} {:>16} {:>18} {:>10}",
        "episode",
        "end",
        "length s",
        "final error m",
        "final speed m/s",
        "return"
    );
    for e in &out.per_episode {
        outln!(
            "{:>7} {:>10} {:>10.2} {:>16} {:>18} {:>10.1}",
            e.episode,
            e.termination.as_deref().unwrap_or("time"),
            e.duration_s,
            fmt_opt(e.final_position_error_m, 3),
            fmt_opt(e.final_speed_mps, 3),
            e.episode_return
        );
    }
    outln!(
        "summary: crashes {}/{}  final position error median {} (p10 {}, p90 {}) mean {} max {} m  final speed median {} mean {} max {} m/s  return mean {:.1}",
        out.crashes,
        out.episodes,
        fmt_opt(out.final_position_error_m.spread.median, 3),
        fmt_opt(out.final_position_error_m.spread.p10, 3),
        fmt_opt(out.final_position_error_m.spread.p90, 3),
        fmt_opt(out.final_position_error_m.mean, 3),
        fmt_opt(out.final_position_error_m.max, 3),
        fmt_opt(out.final_speed_mps.spread.median, 3),
        fmt_opt(out.final_speed_mps.mean, 3),
        fmt_opt(out.final_speed_mps.max, 3),
        out.episode_return.mean
    );
    outln!(
        "(final values are averaged over the last {:.1} s of each episode that did not end early)",
        window as f64 * dt
    );
    outln!("{}", out.physics.line());
    let json = write_summary(args, &out)?;
    let input = driven.recording.as_ref().map(|recording| ReportInput {
        summary_json: &json,
        recording,
        figure: out
            .per_episode
            .iter()
            .map(|e| e.final_position_error_m)
            .collect(),
        fallback: out.per_episode.iter().map(|e| e.duration_s).collect(),
        figure_name: "final error [m]",
        labels: out.per_episode.iter().map(label).collect(),
        laps: None,
        gate_margins: None,
    });
    write_report(args, input)
}

/// A short description of an episode, for the replay's episode list.
fn label(e: &EpisodeOut) -> String {
    match (&e.termination, e.final_position_error_m) {
        (Some(w), _) => format!("episode {}: {w} at {:.2} s", e.episode, e.duration_s),
        (None, Some(d)) => format!("episode {}: final error {d:.3} m", e.episode),
        (None, None) => format!("episode {}", e.episode),
    }
}
