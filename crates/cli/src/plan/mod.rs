//! `slung plan ARGS…`: the fastest lap a race task's system can fly, by time-optimal planning
//! (CasADi + IPOPT in `python/train/slung_plan`; `docs/plan.md`). Installs the Python stack on
//! first use (venv under `~/.cache/slung/venv`), builds the `slung` module, and runs
//! `python -m slung_plan ARGS…`, e.g. `slung plan --task race1 --cables --json out.json`.
//! The exit status is the planner's: non-zero when IPOPT did not converge.
//!
//! Two options are the binary's own and never reach the planner: `--report DIR` writes the
//! planned lap's report (the figures, `trajectory.csv` and `replay.html` of `slung eval
//! --report`; [`report`]) after a converged full-model solve, and `--from PLAN.json` (with
//! `--report`) writes it from an earlier `--json` result without solving again.

mod lap;
mod report;

use std::path::PathBuf;

use anyhow::{bail, Result};

/// Arguments of `slung plan`: passed through to `python -m slung_plan`, but for `--report DIR`
/// and `--from PLAN.json`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Arguments for the planner, e.g. `--task race1 --cables --max-tension 100 --json out.json`
    /// (`python -m slung_plan --help`); and the binary's `--report DIR` (the planned lap's
    /// figures and 3D replay) and `--from PLAN.json` (report an earlier `--json` result).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// The arguments split into the binary's own and the planner's.
#[derive(Debug, Clone, PartialEq)]
struct Split {
    report: Option<PathBuf>,
    from: Option<PathBuf>,
    json: Option<PathBuf>,
    planner: Vec<String>,
}

/// Takes `--report DIR` and `--from FILE` (also as `--report=DIR`) out of `args`, and notes the
/// planner's `--json OUT`.
fn split(args: &[String]) -> Result<Split> {
    let mut s = Split {
        report: None,
        from: None,
        json: None,
        planner: Vec::new(),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let (key, inline) = match a.split_once('=') {
            Some((k, v)) if k.starts_with("--") => (k, Some(v.to_string())),
            _ => (a.as_str(), None),
        };
        let mut value = |name: &str| -> Result<PathBuf> {
            match inline.clone().or_else(|| it.next().cloned()) {
                Some(v) if !v.is_empty() => Ok(PathBuf::from(v)),
                _ => bail!("{name} needs a value"),
            }
        };
        match key {
            "--report" => s.report = Some(value("--report")?),
            "--from" => s.from = Some(value("--from")?),
            "--json" => {
                let v = value("--json")?;
                s.planner
                    .extend(["--json".to_string(), v.display().to_string()]);
                s.json = Some(v);
            }
            _ => s.planner.push(a.clone()),
        }
    }
    Ok(s)
}

/// Runs `slung plan`.
pub fn run(args: PlanArgs) -> Result<()> {
    let mut s = split(&args.args)?;
    if let Some(from) = &s.from {
        let Some(dir) = &s.report else {
            bail!("--from {}: only with --report DIR", from.display());
        };
        if !s.planner.is_empty() || s.json.is_some() {
            bail!(
                "--from {} reports an earlier plan: no planner options with it (got {})",
                from.display(),
                s.planner.join(" ")
            );
        }
        return report::write(from, dir);
    }
    let Some(dir) = s.report.clone() else {
        return crate::python_tool::run_script("plan.sh", &s.planner, "planning");
    };
    let json = match &s.json {
        Some(j) => j.clone(),
        None => {
            let j = dir.join("plan.json");
            std::fs::create_dir_all(&dir)
                .map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
            s.planner
                .extend(["--json".to_string(), j.display().to_string()]);
            j
        }
    };
    crate::python_tool::run_script("plan.sh", &s.planner, "planning")?;
    report::write(&json, &dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn report_and_from_are_taken_out_and_json_kept_for_the_planner() {
        let s = split(&strings(&[
            "--task",
            "race1",
            "--report",
            "out",
            "--json=p.json",
            "--cables",
        ]))
        .unwrap();
        assert_eq!(s.report, Some(PathBuf::from("out")));
        assert_eq!(s.json, Some(PathBuf::from("p.json")));
        assert_eq!(s.from, None);
        assert_eq!(
            s.planner,
            strings(&["--task", "race1", "--json", "p.json", "--cables"])
        );
        let s = split(&strings(&["--from=a.json", "--report", "d"])).unwrap();
        assert_eq!(s.from, Some(PathBuf::from("a.json")));
        assert!(s.planner.is_empty());
    }

    #[test]
    fn a_missing_value_is_named() {
        let e = split(&strings(&["--task", "race1", "--report"])).unwrap_err();
        assert!(e.to_string().contains("--report needs a value"), "{e}");
    }

    #[test]
    fn from_needs_report_and_no_planner_options() {
        let e = run(PlanArgs {
            args: strings(&["--from", "x.json"]),
        })
        .unwrap_err();
        assert!(e.to_string().contains("only with --report"), "{e}");
        let e = run(PlanArgs {
            args: strings(&["--from", "x.json", "--report", "d", "--cables"]),
        })
        .unwrap_err();
        assert!(e.to_string().contains("no planner options"), "{e}");
    }
}
