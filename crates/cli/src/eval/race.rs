//! Race evaluation: laps, lap times, gates and crashes, from the track's start pose.

use anyhow::Result;
use serde::Serialize;
use slung_policy_runtime::Policy;
use slung_tasks::{ResetMode, Task};

use super::bound::{self, BoundRatios};
use super::physics::PhysicsSummary;
use super::report::{GateMargins, LapTimes, ReportInput};
use super::stats::{min_mean_max, Spread};
use super::{
    drive, ended, eval_env, fmt_opt, write_report, write_summary, EndInfo, EvalArgs, Mean, RunInfo,
};

/// A lap-time figure [s] over the laps that have it (first laps: the episodes that completed
/// one; flying laps: every flying lap of every episode).
#[derive(Debug, Serialize)]
struct BestMean {
    best: Option<f64>,
    mean: Option<f64>,
    #[serde(flatten)]
    spread: Spread,
}

fn best_mean(v: &[f64]) -> BestMean {
    let s = min_mean_max(v);
    BestMean {
        best: s.map(|s| s.min),
        mean: s.map(|s| s.mean),
        spread: Spread::of(v),
    }
}

/// Episodes that ended early, by cause: payload crashes (`ground`, `wall`, `gate`, summing to
/// `crashes`), and the other early ends (`diverged`, `invalid_action`).
#[derive(Debug, Serialize, Default)]
struct ByCause {
    ground: usize,
    wall: usize,
    gate: usize,
    diverged: usize,
    invalid_action: usize,
}

impl ByCause {
    fn of(per: &[RaceEpisodeOut]) -> Self {
        let mut c = Self::default();
        for e in per {
            match e.termination.as_deref() {
                Some("ground") => c.ground += 1,
                Some("wall") => c.wall += 1,
                Some("gate") => c.gate += 1,
                Some("diverged") => c.diverged += 1,
                Some("invalid_action") => c.invalid_action += 1,
                _ => {}
            }
        }
        c
    }
}

#[derive(Debug, Serialize, Clone)]
struct RaceEpisodeOut {
    episode: usize,
    laps: u32,
    first_lap_s: Option<f64>,
    lap_times_s: Vec<f64>,
    gates_passed: u32,
    crashed: bool,
    termination: Option<String>,
    crash_position: Option<[f64; 3]>,
    impact_speed_mps: Option<f64>,
    duration_s: f64,
    max_speed_mps: f64,
    quad_proximity_events: u32,
    quad_gate_contacts: u32,
    /// The payload's smallest margin to a gate frame over its passages [m] (none without one).
    gate_margin_min_m: Option<f64>,
    episode_return: f64,
}

/// The payload's margin to the frame at gate passages [m] (`Gate::edge_margin` of the
/// crossing point: its distance to the opening's nearest edge), over the passages counted.
#[derive(Debug, Serialize)]
struct MarginStats {
    p10: Option<f64>,
    median: Option<f64>,
    min: Option<f64>,
    /// Passages.
    count: usize,
}

impl MarginStats {
    fn of(v: &[f64]) -> Self {
        let s = Spread::of(v);
        Self {
            p10: s.p10,
            median: s.median,
            min: min_mean_max(v).map(|e| e.min),
            count: s.count,
        }
    }
}

/// [`MarginStats`] of one gate's passages.
#[derive(Debug, Serialize)]
struct GateMarginStats {
    /// Gate index (0-based, track order).
    gate: usize,
    #[serde(flatten)]
    stats: MarginStats,
}

#[derive(Debug, Serialize)]
struct RaceEvalOut {
    task: String,
    track: String,
    episodes: usize,
    crashes: usize,
    laps: u32,
    lap_time_s: BestMean,
    first_lap_s: BestMean,
    gates_passed: u32,
    episodes_with_3_laps_no_crash: usize,
    /// `episodes_with_3_laps_no_crash / episodes`.
    clean_fraction: f64,
    /// Early ends by cause.
    crashes_by_cause: ByCause,
    max_speed_mps: f64,
    episode_return: Mean,
    #[serde(flatten)]
    physics: PhysicsSummary,
    /// Margin to the frame over every gate passage of every episode [m].
    gate_margin_m: MarginStats,
    /// The same per gate.
    gate_margin_by_gate_m: Vec<GateMarginStats>,
    /// The lap medians against the task's lap-time bound, when there is one.
    bound: Option<BoundRatios>,
    #[serde(flatten)]
    run: RunInfo,
    per_episode: Vec<RaceEpisodeOut>,
}

/// Race evaluation of `task` (a race task) with `policy`.
pub(super) fn run(args: &EvalArgs, policy: &Policy, task: Task) -> Result<()> {
    let name = task.name().to_string();
    let track_name = task
        .track()
        .map(|t| t.spec.name.clone())
        .unwrap_or_default();
    let n_quads = task.model().n();
    let n_gates = task.track().map_or(0, |t| t.len());
    let lap_bound = bound::find(args.bound.as_deref(), &task, &crate::repo_root())?;
    let dt = task.control_dt();
    let max_steps = task.max_episode_steps_for(ResetMode::Eval) as usize;
    let n = args.episodes;
    let mut env = eval_env(task, args)?;
    let mut lap_times: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut seen_flying = vec![0u32; n];
    let mut episodes: Vec<Option<RaceEpisodeOut>> = vec![None; n];
    let mut seen_gates = vec![0u32; n];
    let mut margins: Vec<Vec<f64>> = vec![Vec::new(); n_gates];
    let mut episode_min_margin = vec![f64::INFINITY; n];
    let driven = drive(&mut env, policy, max_steps, args, |_, e, env| {
        let ep = *env.episode(e);
        if ep.race.gates_passed > seen_gates[e] {
            // One passage a step at most: a gate is metres from the next.
            let gate = (ep.race.gates_passed - 1) as usize % n_gates;
            let m = ep.race.last_passage_margin_m;
            margins[gate].push(m);
            episode_min_margin[e] = episode_min_margin[e].min(m);
            seen_gates[e] = ep.race.gates_passed;
        }
        if ep.race.flying_laps > seen_flying[e] {
            lap_times[e].push(ep.race.last_flying_lap);
            seen_flying[e] = ep.race.flying_laps;
        }
        if let Some(f) = env.finished(e).copied() {
            let EndInfo {
                crashed,
                what,
                pos,
                speed,
            } = EndInfo::of(f.termination);
            episodes[e] = Some(RaceEpisodeOut {
                episode: e,
                laps: ep.race.laps,
                first_lap_s: ep
                    .race
                    .first_lap_time
                    .is_finite()
                    .then_some(ep.race.first_lap_time),
                lap_times_s: lap_times[e].clone(),
                gates_passed: ep.race.gates_passed,
                crashed,
                termination: what,
                crash_position: pos,
                impact_speed_mps: speed,
                duration_s: f64::from(f.steps) * dt,
                max_speed_mps: ep.max_speed,
                quad_proximity_events: ep.race.proximity_events,
                quad_gate_contacts: ep.race.quad_gate_contacts,
                gate_margin_min_m: episode_min_margin[e]
                    .is_finite()
                    .then_some(episode_min_margin[e]),
                episode_return: f.ret,
            });
        }
    })?;
    let per = ended(episodes);
    let flying: Vec<f64> = per
        .iter()
        .flat_map(|e| e.lap_times_s.iter().copied())
        .collect();
    let first: Vec<f64> = per.iter().filter_map(|e| e.first_lap_s).collect();
    let clean = per.iter().filter(|e| e.laps >= 3 && !e.crashed).count();
    let all_margins: Vec<f64> = margins.iter().flatten().copied().collect();
    let first_spread = Spread::of(&first);
    let flying_spread = Spread::of(&flying);
    let out = RaceEvalOut {
        task: name,
        track: track_name,
        episodes: n,
        crashes: per.iter().filter(|e| e.crashed).count(),
        laps: per.iter().map(|e| e.laps).sum(),
        lap_time_s: best_mean(&flying),
        first_lap_s: best_mean(&first),
        gates_passed: per.iter().map(|e| e.gates_passed).sum(),
        episodes_with_3_laps_no_crash: clean,
        clean_fraction: clean as f64 / n as f64,
        crashes_by_cause: ByCause::of(&per),
        max_speed_mps: per.iter().map(|e| e.max_speed_mps).fold(0.0, f64::max),
        episode_return: Mean::over(per.iter().map(|e| e.episode_return), n),
        physics: driven.physics,
        gate_margin_m: MarginStats::of(&all_margins),
        bound: lap_bound
            .as_ref()
            .map(|(p, b)| bound::ratios(p, b, first_spread.median, flying_spread.median)),
        gate_margin_by_gate_m: margins
            .iter()
            .enumerate()
            .map(|(gate, v)| GateMarginStats {
                gate,
                stats: MarginStats::of(v),
            })
            .collect(),
        run: RunInfo::new(args, max_steps, dt),
        per_episode: per,
    };
    outln!(
        "policy {}  task {} (track {}, n = {})  {} episodes of {:.1} s  seed {}",
        out.run.policy,
        out.task,
        out.track,
        n_quads,
        n,
        out.run.episode_seconds,
        out.run.seed
    );
    outln!(
        "{:>7} {:>5} {:>6} {:>11} {:>22} {:>9} {:>9} {:>6} {:>6}  laps (s)",
        "episode",
        "laps",
        "gates",
        "first lap s",
        "end",
        "max m/s",
        "length s",
        "prox",
        "q-gate"
    );
    for e in &out.per_episode {
        let end = match (&e.termination, e.crash_position, e.impact_speed_mps) {
            (Some(w), Some(p), Some(v)) => {
                format!("{w} ({:.1},{:.1},{:.1}) {v:.1}m/s", p[0], p[1], p[2])
            }
            (Some(w), _, _) => w.clone(),
            _ => "time".into(),
        };
        let laps: Vec<String> = e.lap_times_s.iter().map(|t| format!("{t:.2}")).collect();
        outln!(
            "{:>7} {:>5} {:>6} {:>11} {:>22} {:>9.1} {:>9.2} {:>6} {:>6}  {}",
            e.episode,
            e.laps,
            e.gates_passed,
            fmt_opt(e.first_lap_s, 2),
            end,
            e.max_speed_mps,
            e.duration_s,
            e.quad_proximity_events,
            e.quad_gate_contacts,
            laps.join(" ")
        );
    }
    outln!(
        "summary: crashes {}/{} (ground {}, wall {}, gate {})  laps {}  clean (≥3 laps, no crash) {}/{} = {:.3}",
        out.crashes,
        out.episodes,
        out.crashes_by_cause.ground,
        out.crashes_by_cause.wall,
        out.crashes_by_cause.gate,
        out.laps,
        out.episodes_with_3_laps_no_crash,
        out.episodes,
        out.clean_fraction,
    );
    for (what, s) in [
        ("first lap from rest", &out.first_lap_s),
        ("flying lap", &out.lap_time_s),
    ] {
        outln!(
            "  {what:<19} median {} s  p10 {}  p90 {}  best {}  mean {}  ({} laps)",
            fmt_opt(s.spread.median, 3),
            fmt_opt(s.spread.p10, 3),
            fmt_opt(s.spread.p90, 3),
            fmt_opt(s.best, 3),
            fmt_opt(s.mean, 3),
            s.spread.count
        );
    }
    outln!("  max speed {:.1} m/s", out.max_speed_mps);
    outln!("{}", out.physics.line());
    outln!(
        "  gate margin (payload to frame at passages) p10 {} m  median {}  min {}  ({} passages)",
        fmt_opt(out.gate_margin_m.p10, 3),
        fmt_opt(out.gate_margin_m.median, 3),
        fmt_opt(out.gate_margin_m.min, 3),
        out.gate_margin_m.count
    );
    if let Some(b) = &out.bound {
        outln!("{}", b.line());
    }
    let json = write_summary(args, &out)?;
    let input = driven.recording.as_ref().map(|recording| ReportInput {
        summary_json: &json,
        recording,
        figure: out.per_episode.iter().map(|e| e.first_lap_s).collect(),
        fallback: out
            .per_episode
            .iter()
            .map(|e| f64::from(e.gates_passed))
            .collect(),
        figure_name: "first lap [s]",
        labels: out.per_episode.iter().map(label).collect(),
        laps: Some(LapTimes {
            first_lap_s: first,
            flying_lap_s: flying,
        }),
        gate_margins: Some(GateMargins {
            per_gate_m: margins,
        }),
    });
    write_report(args, input)
}

/// A short description of an episode, for the replay's episode list.
fn label(e: &RaceEpisodeOut) -> String {
    let first = match e.first_lap_s {
        Some(t) => format!("first lap {t:.2} s, "),
        None => String::new(),
    };
    let end = match &e.termination {
        Some(w) => format!(", {w} at {:.1} s", e.duration_s),
        None => String::new(),
    };
    format!(
        "episode {}: {first}{} laps, {} gates{end}",
        e.episode, e.laps, e.gates_passed
    )
}
