//! `slung eval --policy FILE [--episodes N] [--seed S] [--json OUT] [--report DIR]`: runs N
//! episodes of an exported policy in Rust (tract) on the eval start distribution and
//! summarizes them.
//!
//! `mod.rs` loads the policy and its task and drives the envs; [`hover`] and [`race`] turn the
//! episodes into each kind's table and JSON summary (the JSON shapes are a contract);
//! [`report`] records the flights and writes the figures, CSVs and the 3D replay.

mod bound;
mod hover;
mod physics;
mod race;
pub(crate) mod report;
mod stats;

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use serde::Serialize;
use slung_policy_runtime::Policy;
use slung_tasks::{ResetMode, Task, Termination};
use slung_vecenv::{VecEnv, VecEnvConfig};

use crate::progress::Progress;

/// Arguments of `slung eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// ONNX policy exported by `slung train` (its metadata names the task).
    #[arg(long)]
    policy: PathBuf,
    /// Number of episodes (run side by side).
    #[arg(long, default_value_t = 20)]
    episodes: usize,
    /// Seed of the eval start states. Seeds 1000–1999 are the validation seeds: the only ones
    /// that checkpoint selection, ES scoring or any tuning may fly; report on other seeds.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the summary as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a report into this directory: summary.json (the --json object), index.html,
    /// replay.html (3D, self-contained), figures (PNG + SVG) and trajectory.csv of the best and
    /// the median episode in best/ and median/, race lap_times.*. DIR is created when missing;
    /// when it exists, only the report's own files are written (replaced) and everything else
    /// in it is left untouched. The eval flies the same with or without a report.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// Task override (built-in name or TOML) for a policy without `slung.task` metadata.
    #[arg(long)]
    task: Option<String>,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Override a field of the task for this eval, `KEY.PATH=VALUE` (TOML value), repeatable:
    /// e.g. `--set sim.substeps=8` flies the policy with the physics integrated 4× finer.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Race: a lap-time bound file (`slung plan`'s fastest laps, `docs/plan.md`) to read the
    /// lap medians against as ratios; default: the built-in task's
    /// `crates/tasks/configs/<task>.bound.json` when there.
    #[arg(long, value_name = "FILE")]
    bound: Option<PathBuf>,
    /// No progress on stderr (set by the global `--quiet`).
    #[arg(skip)]
    pub quiet: bool,
}

/// A mean over episodes.
#[derive(Debug, Serialize)]
struct Mean {
    mean: f64,
}

impl Mean {
    /// The mean of `v` over `n` episodes.
    fn over(v: impl Iterator<Item = f64>, n: usize) -> Self {
        Self {
            mean: v.sum::<f64>() / n as f64,
        }
    }
}

/// What every summary says of the run itself (in the JSON after the figures).
#[derive(Debug, Serialize)]
struct RunInfo {
    policy: String,
    /// The `--set` overrides applied to the policy's task, as given.
    overrides: Vec<String>,
    seed: u64,
    episode_seconds: f64,
}

impl RunInfo {
    fn new(args: &EvalArgs, max_steps: usize, dt: f64) -> Self {
        Self {
            policy: args.policy.display().to_string(),
            overrides: args.set.clone(),
            seed: args.seed,
            episode_seconds: max_steps as f64 * dt,
        }
    }
}

/// Writes a summary as pretty JSON to `--json`, when given (atomically); returns that text
/// (what `--report` writes as `summary.json`).
fn write_summary(args: &EvalArgs, out: &impl Serialize) -> Result<String> {
    let text = serde_json::to_string_pretty(out)?;
    if let Some(p) = &args.json {
        crate::write_atomic(p, text.as_bytes())?;
    }
    Ok(text)
}

/// Writes the report of a finished eval into `--report`, when given.
fn write_report(args: &EvalArgs, input: Option<report::ReportInput<'_>>) -> Result<()> {
    if let (Some(dir), Some(input)) = (&args.report, input) {
        report::write_report(dir, &input)
            .with_context(|| format!("writing the report into {}", dir.display()))?;
        if !args.quiet {
            eprintln!("report: {}", Path::new(dir).join("index.html").display());
        }
    }
    Ok(())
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

/// What [`drive`] returns besides the visits: the recording (with `--report`) and the
/// flights' physics.
struct Driven {
    recording: Option<report::Recording>,
    physics: physics::PhysicsSummary,
}

/// Steps every eval env with the policy up to the time limit; after each step calls
/// `visit(step, env id, env)` for each env that was still running before that step. A physics
/// probe sees every step's states and actions, and with `--report` a recorder does (both only
/// read them: the flights are the same).
fn drive(
    env: &mut VecEnv,
    policy: &Policy,
    max_steps: usize,
    args: &EvalArgs,
    mut visit: impl FnMut(usize, usize, &VecEnv),
) -> Result<Driven> {
    let n = env.num_envs();
    let mut physics = physics::PhysicsProbe::new(env.task(), n);
    let mut recorder = args
        .report
        .as_ref()
        .map(|_| report::Recorder::new(env.task(), n));
    let mut progress = Progress::new("eval", max_steps as u64, "steps", args.quiet);
    let mut actions = vec![0.0f32; n * env.act_dim()];
    let mut was_active = vec![true; n];
    for step in 0..max_steps {
        policy.run(env.observations(), &mut actions)?;
        for (e, a) in was_active.iter_mut().enumerate() {
            *a = env.is_active(e);
        }
        if let Some(r) = recorder.as_mut() {
            r.before_step(env, &actions);
        }
        physics.before_step(env, &actions);
        env.step(&actions)?;
        physics.after_step(env, &was_active);
        for e in (0..n).filter(|&e| was_active[e]) {
            visit(step, e, env);
        }
        if let Some(r) = recorder.as_mut() {
            r.after_step(env, &was_active);
        }
        progress.set(step as u64 + 1, || {
            let ended = (0..n).filter(|&e| !env.is_active(e)).count();
            format!("{ended}/{n} episodes ended")
        });
    }
    progress.finish();
    let recording = match recorder {
        Some(r) => {
            // The final samples carry the policy's action at the final state (never flown).
            policy.run(env.observations(), &mut actions)?;
            Some(r.finish(env, &actions))
        }
        None => None,
    };
    Ok(Driven {
        recording,
        physics: physics.summary(),
    })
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

/// Eval envs of built-in task `name` for unit tests: `n` envs, seed 3, one thread.
#[cfg(test)]
fn test_env(name: &str, n: usize) -> VecEnv {
    VecEnv::new(
        Task::builtin(name).unwrap(),
        VecEnvConfig {
            num_envs: n,
            seed: 3,
            threads: 1,
            mode: ResetMode::Eval,
            auto_reset: false,
        },
    )
    .unwrap()
}

/// The per-episode outputs, once every episode has ended (eval envs run to the time limit).
fn ended<T>(episodes: Vec<Option<T>>) -> Vec<T> {
    episodes
        .into_iter()
        .map(|e| e.expect("every eval episode ends at the time limit"))
        .collect()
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
    let overrides = args
        .set
        .iter()
        .map(|s| slung_tasks::Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let task = match &args.task {
        Some(t) => slung_tasks::resolve_task(t, &overrides)?,
        None => {
            let text = policy.metadata().get("slung.task").ok_or_else(|| {
                anyhow!(
                    "{} has no `slung.task` metadata; pass --task NAME_OR_TOML",
                    args.policy.display()
                )
            })?;
            let label = format!("{} metadata", args.policy.display());
            slung_tasks::registry::resolve_task_text(text, &label, &overrides)?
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
        race::run(&args, &policy, task)
    } else {
        hover::run(&args, &policy, task)
    }
}
