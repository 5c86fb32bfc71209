//! Running one of slung's Python tools from the `slung` binary: a script under `scripts/` of
//! the checkout (`train.sh`, `plan.sh`) that installs the Python stack into the venv on first
//! use (`~/.cache/slung/venv`), builds the `slung` module and runs `python -m …` with the
//! arguments passed through.

use std::path::PathBuf;
use std::process::Command;

use anyhow::{bail, Context, Result};

/// The repository root: `$SLUNG_ROOT`, else the source tree this binary was built from.
pub fn repo_root() -> PathBuf {
    std::env::var_os("SLUNG_ROOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")))
}

/// Runs `scripts/{script}` of the checkout with `args`, in the checkout; `what` names the
/// tool in the error when it fails (its own exit status is kept in the message).
pub fn run_script(script: &str, args: &[String], what: &str) -> Result<()> {
    let root = repo_root();
    let path = root.join("scripts").join(script);
    if !path.exists() {
        bail!(
            "{} not found; set SLUNG_ROOT to the slung checkout",
            path.display()
        );
    }
    let status = Command::new("bash")
        .arg(&path)
        .args(args)
        .current_dir(&root)
        .status()
        .with_context(|| format!("running {}", path.display()))?;
    if !status.success() {
        bail!("{what} failed ({status})");
    }
    Ok(())
}
