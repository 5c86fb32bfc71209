//! Running one of slung's Python tools from the `slung` binary: a script under `scripts/` of
//! the checkout (`train.sh`, `plan.sh`) that installs the Python stack into the venv on first
//! use (`~/.cache/slung/venv`), builds the `slung` module and runs `python -m …` with the
//! arguments passed through.

use std::process::Command;

use anyhow::{bail, Context, Result};

/// Runs `scripts/{script}` of the checkout with `args`, in the checkout; `what` names the
/// tool in the error when it fails (its own exit status is kept in the message).
pub fn run_script(script: &str, args: &[String], what: &str) -> Result<()> {
    let root = crate::repo_root();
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
