//! `slung eval --policy FILE [--episodes N] [--seed S] [--json OUT]`.

use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use serde::Serialize;
use slung_policy_runtime::Policy;
use slung_tasks::{ResetMode, Task, Termination};
use slung_vecenv::{VecEnv, VecEnvConfig};

/// Arguments of `slung eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// ONNX policy exported by `slung train` (its metadata names the task).
    #[arg(long)]
    policy: PathBuf,
    /// Number of episodes (run side by side).
    #[arg(long, default_value_t = 20)]
    episodes: usize,
    /// Seed of the eval start states.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the summary as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Task override (built-in name or TOML) for a policy without `slung.task` metadata.
    #[arg(long)]
    task: Option<String>,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

#[derive(Debug, Serialize)]
struct MeanMax {
    mean: Option<f64>,
    max: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Mean {
    mean: f64,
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
    policy: String,
    seed: u64,
    episode_seconds: f64,
    per_episode: Vec<EpisodeOut>,
}

/// How an episode ended, for reports.
struct EndInfo {
    crashed: bool,
    what: Option<String>,
    pos: Option<[f64; 3]>,
    speed: Option<f64>,
}

impl EndInfo {
    fn of(t: Option<Termination>) -> Self {
        let (crashed, what, pos, speed) = match t {
            Some(Termination::Crash(c)) => (
                true,
                Some(c.kind.name().to_string()),
                Some(c.position.to_array()),
                Some(c.impact_speed),
            ),
            Some(Termination::Diverged) => (false, Some("diverged".into()), None, None),
            Some(Termination::InvalidAction) => (false, Some("invalid_action".into()), None, None),
            None => (false, None, None, None),
        };
        Self {
            crashed,
            what,
            pos,
            speed,
        }
    }
}

/// Steps every eval env with the policy up to the time limit; after each step calls
/// `visit(step, env id, env)` for each env that was still running before that step.
fn drive(
    env: &mut VecEnv,
    policy: &Policy,
    max_steps: usize,
    mut visit: impl FnMut(usize, usize, &VecEnv),
) -> Result<()> {
    let n = env.num_envs();
    let mut actions = vec![0.0f32; n * env.act_dim()];
    let mut was_active = vec![true; n];
    for step in 0..max_steps {
        policy.run(env.observations(), &mut actions)?;
        for (e, a) in was_active.iter_mut().enumerate() {
            *a = env.is_active(e);
        }
        env.step(&actions)?;
        for e in (0..n).filter(|&e| was_active[e]) {
            visit(step, e, env);
        }
    }
    Ok(())
}

/// Eval envs: one per episode, eval start distribution, frozen when finished.
fn eval_env(task: Task, args: &EvalArgs) -> Result<VecEnv> {
    Ok(VecEnv::new(
        task,
        VecEnvConfig {
            num_envs: args.episodes,
            seed: args.seed,
            threads: args.threads,
            mode: ResetMode::Eval,
            auto_reset: false,
        },
    )?)
}

/// (min, mean, max) of a non-empty slice.
fn stats(v: &[f64]) -> Option<(f64, f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((min, v.iter().sum::<f64>() / v.len() as f64, max))
}

fn mean_max(v: &[f64]) -> MeanMax {
    let s = stats(v);
    MeanMax {
        mean: s.map(|s| s.1),
        max: s.map(|s| s.2),
    }
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

/// Runs `slung eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        anyhow::bail!("--episodes must be ≥ 1");
    }
    let policy = Policy::load(&args.policy)
        .with_context(|| format!("loading policy {}", args.policy.display()))?;
    let task = match &args.task {
        Some(t) => slung_tasks::resolve_task(t, &[])?,
        None => {
            let text = policy.metadata().get("slung.task").ok_or_else(|| {
                anyhow!(
                    "{} has no `slung.task` metadata; pass --task NAME_OR_TOML",
                    args.policy.display()
                )
            })?;
            Task::from_toml_str(text, &format!("{} metadata", args.policy.display()))?
        }
    };
    policy
        .expect_sizes(task.obs_dim(), task.act_dim())
        .with_context(|| {
            format!(
                "policy {} does not fit task {}",
                args.policy.display(),
                task.name()
            )
        })?;
    if task.track().is_some() {
        return race_eval(&args, &policy, task);
    }
    let goal = task.hover_goal().expect("a task is either hover or race");
    let name = task.name().to_string();
    let n_quads = task.model().n();
    let dt = task.control_dt();
    let max_steps = task.max_episode_steps_for(ResetMode::Eval) as usize;
    let window = ((1.0 / dt).round() as usize).clamp(1, max_steps);
    let n = args.episodes;
    let mut env = eval_env(task, &args)?;
    let model = env.task().model().clone();
    let mut dist_sum = vec![0.0; n];
    let mut offset_sum = vec![glam::DVec3::ZERO; n];
    let mut rate_sum = vec![0.0; n];
    let mut speed_sum = vec![0.0; n];
    let mut window_steps = vec![0usize; n];
    let mut episodes: Vec<Option<EpisodeOut>> = vec![None; n];
    drive(&mut env, &policy, max_steps, |step, e, env| {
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
    let per_episode: Vec<EpisodeOut> = episodes
        .into_iter()
        .map(|e| e.expect("every eval episode ends at the time limit"))
        .collect();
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
        episode_return: Mean {
            mean: per_episode.iter().map(|e| e.episode_return).sum::<f64>() / n as f64,
        },
        policy: args.policy.display().to_string(),
        seed: args.seed,
        episode_seconds: max_steps as f64 * dt,
        per_episode,
    };
    println!(
        "policy {}  task {} (n = {})  {} episodes of {:.1} s  seed {}",
        out.policy, out.task, n_quads, n, out.episode_seconds, out.seed
    );
    println!(
        "{:>7} {:>10} {:>10} {:>16} {:>18} {:>10}",
        "episode", "end", "length s", "final error m", "final speed m/s", "return"
    );
    for e in &out.per_episode {
        println!(
            "{:>7} {:>10} {:>10.2} {:>16} {:>18} {:>10.1}",
            e.episode,
            e.termination.as_deref().unwrap_or("time"),
            e.duration_s,
            fmt_opt(e.final_position_error_m, 3),
            fmt_opt(e.final_speed_mps, 3),
            e.episode_return
        );
    }
    println!(
        "summary: crashes {}/{}  final position error mean {} max {} m  final speed mean {} max {} m/s  return mean {:.1}",
        out.crashes,
        out.episodes,
        fmt_opt(out.final_position_error_m.mean, 3),
        fmt_opt(out.final_position_error_m.max, 3),
        fmt_opt(out.final_speed_mps.mean, 3),
        fmt_opt(out.final_speed_mps.max, 3),
        out.episode_return.mean
    );
    println!(
        "(final values are averaged over the last {:.1} s of each episode that did not end early)",
        window as f64 * dt
    );
    if let Some(p) = &args.json {
        crate::write_atomic(p, serde_json::to_string_pretty(&out)?.as_bytes())?;
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct BestMean {
    best: Option<f64>,
    mean: Option<f64>,
}

fn best_mean(v: &[f64]) -> BestMean {
    let s = stats(v);
    BestMean {
        best: s.map(|s| s.0),
        mean: s.map(|s| s.1),
    }
}

#[derive(Debug, Serialize, Clone)]
struct RaceEpisodeOut {
    episode: usize,
    laps: u32,
    first_lap_s: Option<f64>,
    lap_times_s: Vec<f64>,
    gates_passed: u32,
    crashed: bool,
    termination: Option<String>,
    crash_position: Option<[f64; 3]>,
    impact_speed_mps: Option<f64>,
    duration_s: f64,
    max_speed_mps: f64,
    quad_proximity_events: u32,
    quad_gate_contacts: u32,
    episode_return: f64,
}

#[derive(Debug, Serialize)]
struct RaceEvalOut {
    task: String,
    track: String,
    episodes: usize,
    crashes: usize,
    laps: u32,
    lap_time_s: BestMean,
    first_lap_s: BestMean,
    gates_passed: u32,
    episodes_with_3_laps_no_crash: usize,
    max_speed_mps: f64,
    episode_return: Mean,
    policy: String,
    seed: u64,
    episode_seconds: f64,
    per_episode: Vec<RaceEpisodeOut>,
}

/// Race evaluation: laps, lap times, gates, crashes, from the track's start pose.
fn race_eval(args: &EvalArgs, policy: &Policy, task: Task) -> Result<()> {
    let name = task.name().to_string();
    let track_name = task
        .track()
        .map(|t| t.spec.name.clone())
        .unwrap_or_default();
    let n_quads = task.model().n();
    let dt = task.control_dt();
    let max_steps = task.max_episode_steps_for(ResetMode::Eval) as usize;
    let n = args.episodes;
    let mut env = eval_env(task, args)?;
    let mut lap_times: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut seen_flying = vec![0u32; n];
    let mut episodes: Vec<Option<RaceEpisodeOut>> = vec![None; n];
    drive(&mut env, policy, max_steps, |_, e, env| {
        let ep = *env.episode(e);
        if ep.race.flying_laps > seen_flying[e] {
            lap_times[e].push(ep.race.last_flying_lap);
            seen_flying[e] = ep.race.flying_laps;
        }
        if let Some(f) = env.finished(e).copied() {
            let EndInfo {
                crashed,
                what,
                pos,
                speed,
            } = EndInfo::of(f.termination);
            episodes[e] = Some(RaceEpisodeOut {
                episode: e,
                laps: ep.race.laps,
                first_lap_s: ep
                    .race
                    .first_lap_time
                    .is_finite()
                    .then_some(ep.race.first_lap_time),
                lap_times_s: lap_times[e].clone(),
                gates_passed: ep.race.gates_passed,
                crashed,
                termination: what,
                crash_position: pos,
                impact_speed_mps: speed,
                duration_s: f64::from(f.steps) * dt,
                max_speed_mps: ep.max_speed,
                quad_proximity_events: ep.race.proximity_events,
                quad_gate_contacts: ep.race.quad_gate_contacts,
                episode_return: f.ret,
            });
        }
    })?;
    let per: Vec<RaceEpisodeOut> = episodes
        .into_iter()
        .map(|e| e.expect("every eval episode ends at the time limit"))
        .collect();
    let flying: Vec<f64> = per
        .iter()
        .flat_map(|e| e.lap_times_s.iter().copied())
        .collect();
    let first: Vec<f64> = per.iter().filter_map(|e| e.first_lap_s).collect();
    let out = RaceEvalOut {
        task: name,
        track: track_name,
        episodes: n,
        crashes: per.iter().filter(|e| e.crashed).count(),
        laps: per.iter().map(|e| e.laps).sum(),
        lap_time_s: best_mean(&flying),
        first_lap_s: best_mean(&first),
        gates_passed: per.iter().map(|e| e.gates_passed).sum(),
        episodes_with_3_laps_no_crash: per.iter().filter(|e| e.laps >= 3 && !e.crashed).count(),
        max_speed_mps: per.iter().map(|e| e.max_speed_mps).fold(0.0, f64::max),
        episode_return: Mean {
            mean: per.iter().map(|e| e.episode_return).sum::<f64>() / n as f64,
        },
        policy: args.policy.display().to_string(),
        seed: args.seed,
        episode_seconds: max_steps as f64 * dt,
        per_episode: per,
    };
    println!(
        "policy {}  task {} (track {}, n = {})  {} episodes of {:.1} s  seed {}",
        out.policy, out.task, out.track, n_quads, n, out.episode_seconds, out.seed
    );
    println!(
        "{:>7} {:>5} {:>6} {:>11} {:>22} {:>9} {:>9} {:>6} {:>6}  laps (s)",
        "episode", "laps", "gates", "first lap s", "end", "max m/s", "length s", "prox", "q-gate"
    );
    for e in &out.per_episode {
        let end = match (&e.termination, e.crash_position, e.impact_speed_mps) {
            (Some(w), Some(p), Some(v)) => {
                format!("{w} ({:.1},{:.1},{:.1}) {v:.1}m/s", p[0], p[1], p[2])
            }
            (Some(w), _, _) => w.clone(),
            _ => "time".into(),
        };
        let laps: Vec<String> = e.lap_times_s.iter().map(|t| format!("{t:.2}")).collect();
        println!(
            "{:>7} {:>5} {:>6} {:>11} {:>22} {:>9.1} {:>9.2} {:>6} {:>6}  {}",
            e.episode,
            e.laps,
            e.gates_passed,
            fmt_opt(e.first_lap_s, 2),
            end,
            e.max_speed_mps,
            e.duration_s,
            e.quad_proximity_events,
            e.quad_gate_contacts,
            laps.join(" ")
        );
    }
    println!(
        "summary: crashes {}/{}  laps {}  ≥3 laps without crash {}/{}  first lap from rest best {} mean {} s  flying lap best {} mean {} s  max speed {:.1} m/s",
        out.crashes,
        out.episodes,
        out.laps,
        out.episodes_with_3_laps_no_crash,
        out.episodes,
        fmt_opt(out.first_lap_s.best, 2),
        fmt_opt(out.first_lap_s.mean, 2),
        fmt_opt(out.lap_time_s.best, 2),
        fmt_opt(out.lap_time_s.mean, 2),
        out.max_speed_mps
    );
    if let Some(p) = &args.json {
        crate::write_atomic(p, serde_json::to_string_pretty(&out)?.as_bytes())?;
    }
    Ok(())
}
