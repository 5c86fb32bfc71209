//! `slung plan ARGS…`: the fastest lap a race task's system can fly, by time-optimal planning
//! (CasADi + IPOPT in `python/train/slung_plan`; `docs/plan.md`). Installs the Python stack on
//! first use (venv under `~/.cache/slung/venv`), builds the `slung` module, and runs
//! `python -m slung_plan ARGS…`, e.g. `slung plan --task race1 --cables --json out.json`.
//! The exit status is the planner's: non-zero when IPOPT did not converge.

use anyhow::Result;

/// Arguments of `slung plan`: passed through to `python -m slung_plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Arguments for the planner, e.g. `--task race1 --cables --max-tension 100 --json out.json`
    /// (`python -m slung_plan --help`).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// Runs `slung plan`.
pub fn run(args: PlanArgs) -> Result<()> {
    crate::python_tool::run_script("plan.sh", &args.args, "planning")
}
