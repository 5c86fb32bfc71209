//! The `slung` command line: `sim`, `eval`, `bench`, `train`, `plan`, `policy-run`.

/// `println!` that never panics: a closed stdout (`slung eval … | head -1`) ends the printing,
/// not the run, so what `--json` and `--report` write is still written and the exit status is
/// the run's.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

mod bench;
mod eval;
mod plan;
mod policy_run;
mod progress;
mod python_tool;
mod sim;
mod train;

use clap::{Parser, Subcommand};

/// slung: learning-based collaborative aerial transport.
#[derive(Debug, Parser)]
#[command(name = "slung", version, about)]
struct Cli {
    /// No progress bars or progress lines on stderr (eval, bench; stdout is unchanged); train:
    /// passed on to `python -m slung_train.train --quiet`, which prints only its summary JSON.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scripted open-loop rollout of a scenario and print the final state as JSON.
    Sim(sim::SimArgs),
    /// Evaluate an exported ONNX policy over N episodes and print a summary.
    Eval(eval::EvalArgs),
    /// Benchmarks: `dynamics` (ns per evaluation / RK4 step) and `env` (vectorized env).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Train a policy with rsl-rl PPO, or run a whole recipe with `--recipe NAME` (drives
    /// python/train; installs its venv on first use).
    Train(train::TrainArgs),
    /// The fastest lap of a race task's system: time-optimal planning on the full model
    /// (drives python/train/slung_plan; installs its venv on first use).
    Plan(plan::PlanArgs),
    /// Run a policy on observations from a .npy file and write its actions as .npy.
    PolicyRun(policy_run::PolicyRunArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sim(a) => sim::run(a),
        Command::Eval(mut a) => {
            a.quiet = cli.quiet;
            eval::run(a)
        }
        Command::Bench(b) => bench::run(b, cli.quiet),
        Command::Train(a) => train::run(a, cli.quiet),
        Command::Plan(a) => plan::run(a),
        Command::PolicyRun(a) => policy_run::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The repository root (the checkout's scripts, built-in task files and bounds):
/// `$SLUNG_ROOT`, else the source tree this binary was built from.
pub(crate) fn repo_root() -> std::path::PathBuf {
    std::env::var_os("SLUNG_ROOT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")))
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename), so a
/// failed run never leaves a half-written file.
pub(crate) fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> anyhow::Result<()> {
    use anyhow::Context;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("out"),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming into {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pass-through arguments and the global `--quiet` of `slung ARGS…` for `train`.
    fn train_line(line: &[&str]) -> (Vec<String>, bool) {
        let cli = Cli::try_parse_from(line).unwrap();
        let Command::Train(a) = cli.command else {
            panic!("not train: {line:?}")
        };
        (train::python_args(&a.args, cli.quiet).unwrap(), cli.quiet)
    }

    #[test]
    fn train_quiet_reaches_python_wherever_it_is_written() {
        for line in [
            &["slung", "train", "--quiet", "--task", "hover1"][..],
            &["slung", "--quiet", "train", "--task", "hover1"],
            &["slung", "-q", "train", "--task", "hover1"],
            &["slung", "train", "--task", "hover1", "--quiet"],
        ] {
            let (args, _) = train_line(line);
            assert_eq!(
                args.iter().filter(|a| *a == "--quiet").count(),
                1,
                "{line:?} → {args:?}"
            );
            assert!(args.windows(2).any(|w| w == ["--task", "hover1"]));
        }
        let (args, quiet) = train_line(&["slung", "train", "--task", "hover1"]);
        assert!(!quiet && args == ["--task", "hover1"]);
    }
}
