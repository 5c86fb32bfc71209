//! `slung train ARGS…`: installs the Python training stack on first use (venv under
//! `~/.cache/slung/venv`), builds the `slung` Python module, and runs
//! `python -m slung_train.train ARGS…` (see `python/README.md` for the arguments).
//! `slung train --recipe NAME [--out DIR] [--export FILE]` runs a whole training recipe
//! instead (`policies/recipes/README.md`): every stage, the selection on validation seeds and
//! the export, resumable by running the same command again.

use std::path::PathBuf;
use std::process::Command;

use anyhow::{bail, Context, Result};

/// Arguments of `slung train`: passed through to `python -m slung_train.train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Arguments for the training script, e.g. `--task hover3 --iterations 300 --export policies/x.onnx`,
    /// or `--recipe hover1 --export policies/hover1.onnx` for a whole recipe.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<String>,
}

/// The repository root: `$SLUNG_ROOT`, else the source tree this binary was built from.
fn repo_root() -> PathBuf {
    std::env::var_os("SLUNG_ROOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")))
}

/// Runs `slung train`.
pub fn run(args: TrainArgs) -> Result<()> {
    let root = repo_root();
    let script = root.join("scripts/train.sh");
    if !script.exists() {
        bail!(
            "{} not found; set SLUNG_ROOT to the slung checkout",
            script.display()
        );
    }
    let status = Command::new("bash")
        .arg(&script)
        .args(&args.args)
        .current_dir(&root)
        .status()
        .with_context(|| format!("running {}", script.display()))?;
    if !status.success() {
        bail!("training failed ({status})");
    }
    Ok(())
}
