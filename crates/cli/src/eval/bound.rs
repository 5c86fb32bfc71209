//! A race task's lap-time bound: the fastest laps its system can fly, from `slung plan` on the
//! full model (`docs/plan.md`), against which `slung eval` reads its lap medians as ratios.
//!
//! A bound file is JSON:
//!
//! ```json
//! {"task": "race1", "track": "split_s", "quads": 1, "model": "full",
//!  "first_lap_s": 6.147, "flying_lap_s": null, "source": "slung plan --task race1 …"}
//! ```
//!
//! `slung eval --bound FILE` names one (refused when its task, track or number of quads is not
//! the eval's); without it, a built-in task's bound is read from
//! `crates/tasks/configs/<task>.bound.json` of the checkout when it is there and fits.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use slung_tasks::Task;

/// A bound file's contents.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BoundFile {
    /// The task name the bound was planned for.
    task: String,
    /// The track's name.
    track: String,
    /// Number of quadrotors.
    quads: usize,
    /// The planner's model (`full`).
    model: String,
    /// The fastest first lap from rest [s].
    first_lap_s: Option<f64>,
    /// The fastest flying lap [s].
    flying_lap_s: Option<f64>,
    /// How the bound was made (a command and its result file).
    source: String,
}

/// The lap medians against the bound, as the eval's JSON has them (`bound`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct BoundRatios {
    /// The bound file read.
    file: String,
    /// The bound's model.
    model: String,
    /// The bound's first lap [s].
    first_lap_s: Option<f64>,
    /// The bound's flying lap [s].
    flying_lap_s: Option<f64>,
    /// First-lap median / the bound's first lap.
    first_lap_ratio: Option<f64>,
    /// Flying-lap median / the bound's flying lap.
    flying_lap_ratio: Option<f64>,
}

/// Reads the bound of `task`: `explicit` (an error when it does not fit), else the built-in's
/// file under `repo` when there and fitting (else none); with the path to name it by (a
/// built-in's relative to the checkout).
pub(super) fn find(
    explicit: Option<&Path>,
    task: &Task,
    repo: &Path,
) -> Result<Option<(PathBuf, BoundFile)>> {
    if let Some(p) = explicit {
        let b = read(p)?;
        if let Some(why) = mismatch(&b, task) {
            bail!("--bound {}: {why}", p.display());
        }
        return Ok(Some((p.to_path_buf(), b)));
    }
    if slung_tasks::builtin_toml(task.name()).is_none() {
        return Ok(None);
    }
    // Named in the output relative to the checkout: the same text on every machine.
    let rel = PathBuf::from(format!("crates/tasks/configs/{}.bound.json", task.name()));
    let p = repo.join(&rel);
    if !p.is_file() {
        return Ok(None);
    }
    let b = read(&p)?;
    Ok(mismatch(&b, task).is_none().then_some((rel, b)))
}

fn read(p: &Path) -> Result<BoundFile> {
    let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    let b: BoundFile = serde_json::from_str(&text)
        .with_context(|| format!("parsing the bound file {}", p.display()))?;
    for (name, v) in [
        ("first_lap_s", b.first_lap_s),
        ("flying_lap_s", b.flying_lap_s),
    ] {
        if v.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
            bail!(
                "bound file {}: {name} must be a positive number of seconds",
                p.display()
            );
        }
    }
    Ok(b)
}

/// Why `b` is not `task`'s bound, if it is not.
fn mismatch(b: &BoundFile, task: &Task) -> Option<String> {
    let track = task.track().map(|t| t.spec.name.as_str()).unwrap_or("");
    let n = task.model().n();
    if b.task != task.name() || b.track != track || b.quads != n {
        return Some(format!(
            "is the bound of task {} (track {}, {} quads), not of {} (track {track}, {n} quads)",
            b.task,
            b.track,
            b.quads,
            task.name()
        ));
    }
    None
}

/// The ratios of the medians `first` and `flying` [s] to the bound `b` read from `file`.
pub(super) fn ratios(
    file: &Path,
    b: &BoundFile,
    first: Option<f64>,
    flying: Option<f64>,
) -> BoundRatios {
    let r = |m: Option<f64>, t: Option<f64>| m.zip(t).map(|(m, t)| m / t);
    BoundRatios {
        file: file.display().to_string(),
        model: b.model.clone(),
        first_lap_s: b.first_lap_s,
        flying_lap_s: b.flying_lap_s,
        first_lap_ratio: r(first, b.first_lap_s),
        flying_lap_ratio: r(flying, b.flying_lap_s),
    }
}

impl BoundRatios {
    /// One line for the printed summary.
    pub(super) fn line(&self) -> String {
        let part = |what: &str, ratio: Option<f64>, t: Option<f64>| match (ratio, t) {
            (Some(r), Some(t)) => format!("{what} median {r:.3} × {t:.3} s"),
            (None, Some(t)) => format!("{what}: no median (bound {t:.3} s)"),
            _ => format!("{what}: no bound"),
        };
        format!(
            "  against the {} model's bound ({}): {}; {}",
            self.model,
            self.file,
            part("first lap", self.first_lap_ratio, self.first_lap_s),
            part("flying lap", self.flying_lap_ratio, self.flying_lap_s)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(dir: &Path, body: &str) -> PathBuf {
        let p = dir.join("b.json");
        std::fs::write(&p, body).unwrap();
        p
    }

    #[test]
    fn a_fitting_bound_gives_ratios_and_a_foreign_one_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let task = Task::builtin("race1").unwrap();
        let good = file(
            dir.path(),
            r#"{"task": "race1", "track": "split_s", "quads": 1, "model": "full",
                "first_lap_s": 6.0, "flying_lap_s": null, "source": "test"}"#,
        );
        let (p, b) = find(Some(&good), &task, dir.path()).unwrap().unwrap();
        let r = ratios(&p, &b, Some(6.6), Some(7.0));
        assert!((r.first_lap_ratio.unwrap() - 1.1).abs() < 1e-12);
        assert_eq!(r.flying_lap_ratio, None);
        assert!(r.line().contains("1.100 × 6.000 s") && r.line().contains("flying lap: no bound"));
        let race3 = Task::builtin("race3").unwrap();
        let e = find(Some(&good), &race3, dir.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not of race3"), "{e}");
        let bad = file(
            dir.path(),
            r#"{"task": "race1", "track": "split_s", "quads": 1, "model": "full",
                "first_lap_s": -1.0, "flying_lap_s": null, "source": "test"}"#,
        );
        let e = find(Some(&bad), &task, dir.path()).unwrap_err().to_string();
        assert!(e.contains("first_lap_s must be a positive"), "{e}");
        // No file beside the built-in under this root: no bound.
        assert!(find(None, &task, dir.path()).unwrap().is_none());
    }
}
