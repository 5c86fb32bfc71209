//! Writing a whole report into its directory (layout in `docs/report.md`):
//!
//! ```text
//! DIR/summary.json        the object `--json` writes, byte for byte
//! DIR/index.html          summary table, links, the drawn episodes' figures
//! DIR/replay.html         3D replay of every episode (self-contained)
//! DIR/lap_times.{png,svg,json}   race: lap-time histogram over all episodes, and its data
//! DIR/gate_margins.{png,svg,json}   race: the payload's margin to the frame at every passage, per gate
//! DIR/{best,median}/      the best and the median episode:
//!     path3d, speed, thrust, body_rates, tensions[, goal_distance] .{png,svg}
//!     trajectory.csv      one row per control step (columns: csv.rs)
//!     figures.json        the series the figures plot (EpisodeSeries)
//! ```

use std::path::Path;

use anyhow::{Context, Result};

use super::csv::trajectory_csv;
use super::figures::{
    save, BodyRates, EpisodeSeries, GateMargins, GoalDistance, LapHistogram, LapTimes,
    MarginFigure, Path3d, Speed, Tensions, Thrust,
};
use super::index::{index_html, Section};
use super::output_dir::prepare;
use super::pick::pick;
use super::record::Recording;
use super::replay::replay_html;

/// What a report is made of, besides the recording.
pub struct ReportInput<'a> {
    /// The summary JSON exactly as `--json` writes it.
    pub summary_json: &'a str,
    /// Every episode's samples.
    pub recording: &'a Recording,
    /// The figure episodes are picked by, per episode (lower is better; race: first lap [s],
    /// hover: final position error [m]).
    pub figure: Vec<Option<f64>>,
    /// Rank of episodes without the figure (higher is better: gates passed, time flown).
    pub fallback: Vec<f64>,
    /// What `figure` is, with its unit, e.g. `first lap [s]`.
    pub figure_name: &'static str,
    /// A short description of each episode for the replay's episode list.
    pub labels: Vec<String>,
    /// Race: every lap of every episode, for the histogram.
    pub laps: Option<LapTimes>,
    /// Race: every passage's margin to the frame, per gate.
    pub gate_margins: Option<GateMargins>,
}

/// Writes the report of `input` into `dir` (see the module doc); only these files are written.
pub fn write_report(dir: &Path, input: &ReportInput<'_>) -> Result<()> {
    prepare(dir)?;
    let rec = input.recording;
    let sc = &rec.scene;
    crate::write_atomic(&dir.join("summary.json"), input.summary_json.as_bytes())?;
    let summary: serde_json::Value =
        serde_json::from_str(input.summary_json).context("re-reading the summary JSON")?;
    let picked = pick(&input.figure, &input.fallback);
    let describe = |e: usize| match input.figure[e] {
        Some(v) => format!("episode {e}, {} {v:.3}", input.figure_name),
        None => format!("episode {e}, no {}", input.figure_name),
    };
    let mut sections = Vec::new();
    for (sub, e) in [("best", picked.best), ("median", picked.median)] {
        let trace = &rec.episodes[e];
        let series = EpisodeSeries::of(sc, trace);
        let out = dir.join(sub);
        let what = format!("{} {sub} ({})", sc.task, describe(e));
        crate::write_atomic(
            &out.join("trajectory.csv"),
            trajectory_csv(sc, trace).as_bytes(),
        )?;
        crate::write_atomic(
            &out.join("figures.json"),
            serde_json::to_string(&series)?.as_bytes(),
        )?;
        let t = |name: &str| format!("{what}: {name}");
        save(
            &Path3d {
                scene: sc,
                trace,
                title: &t("payload path"),
            },
            &out.join("path3d"),
        )?;
        save(&Speed(&series, &t("payload speed")), &out.join("speed"))?;
        save(
            &Thrust(&series, &t("collective thrust")),
            &out.join("thrust"),
        )?;
        save(
            &BodyRates(&series, &t("body rates")),
            &out.join("body_rates"),
        )?;
        save(
            &Tensions(&series, &t("link tensions")),
            &out.join("tensions"),
        )?;
        let mut figures = vec![
            (
                "path3d",
                "3D payload path; quads (arms, red heading) and links every 0.5 s",
            ),
            (
                "speed",
                "payload speed over time (race: gate passages marked with the gate number)",
            ),
            (
                "thrust",
                "applied collective thrust per quad against its limit",
            ),
            (
                "body_rates",
                "commanded vs actual body rates per quad and axis",
            ),
            (
                "tensions",
                "link tensions: positive pulls, negative pushes (shaded)",
            ),
        ];
        if let Some(d) = &series.goal_distance_m {
            save(
                &GoalDistance(&series, d, &t("distance to goal")),
                &out.join("goal_distance"),
            )?;
            figures.push(("goal_distance", "payload distance to the goal over time"));
        }
        sections.push(Section {
            dir: sub,
            heading: format!("{sub}: {}", describe(e)),
            figures,
        });
    }
    if let Some(laps) = &input.laps {
        let title = format!(
            "{}: lap times over all {} episodes",
            sc.task,
            rec.episodes.len()
        );
        save(&LapHistogram(laps, &title), &dir.join("lap_times"))?;
        crate::write_atomic(
            &dir.join("lap_times.json"),
            serde_json::to_string(laps)?.as_bytes(),
        )?;
    }
    if let Some(m) = &input.gate_margins {
        let title = format!(
            "{}: payload margin to the frame at each gate passage ({} episodes)",
            sc.task,
            rec.episodes.len()
        );
        save(&MarginFigure(m, &title), &dir.join("gate_margins"))?;
        crate::write_atomic(
            &dir.join("gate_margins.json"),
            serde_json::to_string(m)?.as_bytes(),
        )?;
    }
    let mut order = vec![
        (picked.best, format!("best: {}", input.labels[picked.best])),
        (
            picked.median,
            format!("median: {}", input.labels[picked.median]),
        ),
    ];
    for e in 0..rec.episodes.len() {
        if e != picked.best && e != picked.median {
            order.push((e, input.labels[e].clone()));
        }
    }
    crate::write_atomic(
        &dir.join("replay.html"),
        replay_html(rec, &order).as_bytes(),
    )?;
    let title = match &sc.track {
        Some(t) => format!("{} on {t}", sc.task),
        None => sc.task.clone(),
    };
    crate::write_atomic(
        &dir.join("index.html"),
        index_html(
            &title,
            &summary,
            &sections,
            input.laps.is_some(),
            input.gate_margins.is_some(),
        )
        .as_bytes(),
    )?;
    Ok(())
}
