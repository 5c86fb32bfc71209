//! `slung bench dynamics` and `slung bench env`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use serde::Serialize;
use slung_dynamics::{derivative, presets, Input, Integrator, Scratch};
use slung_tasks::{ResetMode, Rng};
use slung_vecenv::{VecEnv, VecEnvConfig};

use crate::progress::Progress;

/// Benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum BenchCommand {
    /// ns per dynamics evaluation and per RK4 step, f64, one core, n = 1, 3, 6, 12.
    Dynamics(DynArgs),
    /// Steps the vectorized env with random actions (observations, rewards, resets included).
    Env(EnvArgs),
}

/// Arguments of `slung bench dynamics`.
#[derive(Debug, clap::Args)]
pub struct DynArgs {
    /// Seconds of measurement per figure.
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Arguments of `slung bench env`.
#[derive(Debug, clap::Args)]
pub struct EnvArgs {
    /// Task: built-in name or TOML path.
    #[arg(long, default_value = "hover3")]
    task: String,
    /// Number of envs.
    #[arg(long, default_value_t = 1000)]
    envs: usize,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Seconds of measurement.
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    /// Write the result as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct DynRow {
    n: usize,
    ns_per_eval: f64,
    evals_per_s: f64,
    ns_per_rk4_step: f64,
}

fn time_per_call(seconds: f64, mut f: impl FnMut()) -> f64 {
    // Calibrate a batch that takes ~10 ms, then repeat batches for `seconds`.
    let mut batch = 1u64;
    loop {
        let t = Instant::now();
        for _ in 0..batch {
            f();
        }
        if t.elapsed() > Duration::from_millis(10) {
            break;
        }
        batch *= 2;
    }
    let mut best = f64::INFINITY;
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < end {
        let t = Instant::now();
        for _ in 0..batch {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() / batch as f64);
    }
    best * 1e9
}

fn dynamics(args: DynArgs, quiet: bool) -> Result<()> {
    let mut rows = Vec::new();
    outln!(
        "{:>4} {:>14} {:>14} {:>16}",
        "n",
        "ns/eval",
        "evals/s",
        "ns/RK4 step"
    );
    let sizes = [1usize, 3, 6, 12];
    let mut progress = Progress::new("bench dynamics", 2 * sizes.len() as u64, "figures", quiet);
    for (k, n) in sizes.into_iter().enumerate() {
        progress.set(2 * k as u64, || format!("n = {n}: derivative"));
        let (model, state, values) = presets::benchmark_case(n);
        let input = Input::rates(&values);
        let mut scratch = Scratch::new(&model);
        let mut out = vec![0.0; state.as_slice().len()];
        let eval = time_per_call(args.seconds, || {
            derivative(
                &model,
                black_box(state.as_slice()),
                &input,
                &mut out,
                &mut scratch,
            );
            black_box(&out);
        });
        progress.set(2 * k as u64 + 1, || format!("n = {n}: RK4 step"));
        let mut s = state.clone();
        let rk4 = time_per_call(args.seconds, || {
            Integrator::Rk4.step(
                &model,
                black_box(s.as_mut_slice()),
                &input,
                1e-4,
                &mut scratch,
            );
        });
        progress.set(2 * k as u64 + 2, || format!("n = {n} done"));
        progress.println(&format!(
            "{n:>4} {eval:>14.1} {:>14.0} {rk4:>16.1}",
            1e9 / eval
        ));
        rows.push(DynRow {
            n,
            ns_per_eval: eval,
            evals_per_s: 1e9 / eval,
            ns_per_rk4_step: rk4,
        });
    }
    progress.finish();
    outln!(
        "(f64, one thread, rates input incl. controller and mixer; best batch of repeated runs)"
    );
    if let Some(p) = args.json {
        crate::write_atomic(&p, serde_json::to_string_pretty(&rows)?.as_bytes())?;
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct EnvOut {
    task: String,
    envs: usize,
    threads: usize,
    env_steps_per_s: f64,
    sim_seconds_per_s: f64,
    control_dt: f64,
    substeps: u32,
    wall_s: f64,
}

fn env(args: EnvArgs, quiet: bool) -> Result<()> {
    if args.envs == 0 || args.threads == 0 {
        bail!("--envs and --threads must be ≥ 1");
    }
    let task = slung_tasks::resolve_task(&args.task, &[])?;
    let name = task.name().to_string();
    let dt = task.control_dt();
    let substeps = task.config().sim.substeps;
    let mut env = VecEnv::new(
        task,
        VecEnvConfig {
            num_envs: args.envs,
            seed: 0,
            threads: args.threads,
            mode: ResetMode::Train,
            auto_reset: true,
        },
    )?;
    let mut rng = Rng::new(1234, 0);
    let mut actions = vec![0.0f32; args.envs * env.act_dim()];
    // Warm-up.
    for _ in 0..5 {
        for a in &mut actions {
            *a = rng.uniform(-1.0, 1.0) as f32;
        }
        env.step(&actions)?;
    }
    let mut steps = 0u64;
    let mut env_time = Duration::ZERO;
    // Progress in tenths of a second of the measurement.
    let tenths = (args.seconds * 10.0).ceil().max(1.0) as u64;
    let mut progress = Progress::new("bench env", tenths, "tenths of a second", quiet);
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < args.seconds {
        let done = ((start.elapsed().as_secs_f64() * 10.0) as u64).min(tenths);
        progress.set(done, || format!("{steps} steps"));
        for a in &mut actions {
            *a = rng.uniform(-1.0, 1.0) as f32;
        }
        let t = Instant::now();
        env.step(&actions)?;
        env_time += t.elapsed();
        steps += 1;
    }
    progress.set(tenths, || format!("{steps} steps"));
    progress.finish();
    let secs = env_time.as_secs_f64();
    let env_steps_per_s = steps as f64 * args.envs as f64 / secs;
    let out = EnvOut {
        task: name,
        envs: args.envs,
        threads: args.threads,
        env_steps_per_s,
        sim_seconds_per_s: env_steps_per_s * dt,
        control_dt: dt,
        substeps,
        wall_s: secs,
    };
    outln!(
        "{}: {} envs, {} threads: {:.0} env steps/s, {:.0} simulated s/s (control dt {} s, {} RK4 substeps)",
        out.task, out.envs, out.threads, out.env_steps_per_s, out.sim_seconds_per_s, dt, substeps
    );
    if let Some(p) = args.json {
        crate::write_atomic(&p, serde_json::to_string_pretty(&out)?.as_bytes())?;
    }
    Ok(())
}

/// Runs a benchmark.
/// Runs a benchmark; progress on stderr unless `quiet`.
pub fn run(cmd: BenchCommand, quiet: bool) -> Result<()> {
    match cmd {
        BenchCommand::Dynamics(a) => dynamics(a, quiet),
        BenchCommand::Env(a) => env(a, quiet),
    }
}
