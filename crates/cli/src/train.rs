//! `slung train ARGS…`: installs the Python training stack on first use (venv under
//! `~/.cache/slung/venv`), builds the `slung` Python module, and runs
//! `python -m slung_train.train ARGS…` (see `python/README.md` for the arguments).
//! `slung train --recipe NAME [--out DIR] [--export FILE]` runs a whole training recipe
//! instead (`policies/recipes/README.md`): every stage, the selection on validation seeds and
//! the export, resumable by running the same command again. `slung --quiet train ARGS…` (or
//! `slung train --quiet ARGS…`) passes `--quiet` on: the training prints only its summary JSON.

use anyhow::{bail, Result};

/// Arguments of `slung train`: passed through to `python -m slung_train.train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Arguments for the training script, e.g. `--task hover3 --iterations 300 --export policies/x.onnx`,
    /// or `--recipe hover1 --export policies/hover1.onnx` for a whole recipe.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// The arguments `python -m slung_train.train` gets: `args`, with `--quiet` first when `quiet`
/// (the global flag, which clap takes before the pass-through arguments) and not already
/// there. A recipe (`--recipe` first) refuses it: its stages have no such option.
pub fn python_args(args: &[String], quiet: bool) -> Result<Vec<String>> {
    if !quiet || args.iter().any(|a| a == "--quiet") {
        return Ok(args.to_vec());
    }
    if args.first().is_some_and(|a| a == "--recipe") {
        bail!("--quiet does not apply to `slung train --recipe` (its stages print their own log)");
    }
    Ok(std::iter::once("--quiet".to_string())
        .chain(args.iter().cloned())
        .collect())
}

/// Runs `slung train`; `quiet` is the global `--quiet`.
pub fn run(args: TrainArgs, quiet: bool) -> Result<()> {
    let args = python_args(&args.args, quiet)?;
    crate::python_tool::run_script("train.sh", &args, "training")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn quiet_is_passed_on_once_and_refused_for_recipes() {
        let a = strings(&["--task", "hover1", "--iterations", "2"]);
        assert_eq!(python_args(&a, false).unwrap(), a);
        let q = python_args(&a, true).unwrap();
        assert_eq!(q[0], "--quiet");
        assert_eq!(&q[1..], &a[..]);
        let given = strings(&["--task", "hover1", "--quiet"]);
        assert_eq!(python_args(&given, true).unwrap(), given);
        let recipe = strings(&["--recipe", "hover1"]);
        assert_eq!(python_args(&recipe, false).unwrap(), recipe);
        let err = python_args(&recipe, true).unwrap_err().to_string();
        assert!(err.contains("--quiet") && err.contains("--recipe"), "{err}");
    }
}
