//! The episode log: what a finished episode reports ([`Finished`]) and the statistics
//! gathered over them between two [`crate::VecEnv::take_log`] calls.

use slung_tasks::terms::CrashKind;
use slung_tasks::{EpisodeState, Task, TermSums, Termination};

/// Summary of a finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finished {
    /// Sum of rewards.
    pub ret: f64,
    /// Control steps.
    pub steps: u32,
    /// Why it ended early, if it did.
    pub termination: Option<Termination>,
    /// True when it hit the time limit.
    pub truncated: bool,
    /// Unweighted shaped reward terms, summed over the episode (names: `Task::term_names`).
    pub term_sums: TermSums,
    /// The episode's final bookkeeping (race: gates, laps, lap times, …).
    pub episode: EpisodeState,
}

impl Finished {
    /// The summary of the episode that `ep` ended with this step's outcome.
    pub(crate) fn new(
        ep: &EpisodeState,
        termination: Option<Termination>,
        truncated: bool,
    ) -> Self {
        Self {
            ret: ep.ret,
            steps: ep.steps,
            termination,
            truncated,
            term_sums: ep.terms,
            episode: *ep,
        }
    }
}

/// Sums over the episodes finished (and env steps taken) since the last [`EpisodeLog::take`].
#[derive(Debug, Default, Clone)]
pub(crate) struct EpisodeLog {
    episodes: u64,
    ret: f64,
    steps: f64,
    /// Crashes by kind: ground, wall, gate.
    crashes: [u64; 3],
    diverged: u64,
    invalid: u64,
    timeouts: u64,
    /// Per term, the sum over episodes of the term's mean per step.
    terms: [f64; TermSums::MAX],
    env_steps: u64,
    gates: f64,
    laps: f64,
}

impl EpisodeLog {
    /// Records one step of `finished.len()` envs: the env steps and, in env order, every
    /// episode that ended in it.
    pub fn record_step(&mut self, finished: &[Option<Finished>]) {
        self.env_steps += finished.len() as u64;
        for f in finished.iter().flatten() {
            self.episodes += 1;
            self.ret += f.ret;
            self.steps += f64::from(f.steps);
            if f.truncated {
                self.timeouts += 1;
            }
            match f.termination {
                Some(Termination::Crash(c)) => {
                    self.crashes[match c.kind {
                        CrashKind::Ground => 0,
                        CrashKind::Wall => 1,
                        CrashKind::Gate => 2,
                    }] += 1
                }
                Some(Termination::Diverged) => self.diverged += 1,
                Some(Termination::InvalidAction) => self.invalid += 1,
                None => {}
            }
            for k in 0..TermSums::MAX {
                self.terms[k] += f.term_sums[k] / f64::from(f.steps.max(1));
            }
            self.gates += f64::from(f.episode.race.gates_passed);
            self.laps += f64::from(f.episode.race.laps);
        }
    }

    /// The statistics as `(name, value)` pairs (names and meaning: [`crate::VecEnv::take_log`]),
    /// then cleared. `curriculum_level` is reported for race tasks.
    pub fn take(&mut self, task: &Task, curriculum_level: f64) -> Vec<(String, f64)> {
        let l = std::mem::take(self);
        let ne = l.episodes.max(1) as f64;
        let mut out = vec![("episode/count".to_string(), l.episodes as f64)];
        if l.episodes > 0 {
            out.push(("episode/return".into(), l.ret / ne));
            out.push(("episode/length_s".into(), l.steps / ne * task.control_dt()));
            for (k, name) in task.term_names().iter().enumerate() {
                out.push((format!("reward/{name}"), l.terms[k] / ne));
            }
            if task.track().is_some() {
                out.push(("episode/gates_passed".into(), l.gates / ne));
                out.push(("episode/laps".into(), l.laps / ne));
            }
        }
        if task.track().is_some() {
            out.push(("train/curriculum_level".into(), curriculum_level));
        }
        out.push(("episode/crash_ground".into(), l.crashes[0] as f64));
        out.push(("episode/crash_wall".into(), l.crashes[1] as f64));
        out.push(("episode/crash_gate".into(), l.crashes[2] as f64));
        out.push(("episode/diverged".into(), l.diverged as f64));
        out.push(("episode/timeouts".into(), l.timeouts as f64));
        out.push(("env/invalid_actions".into(), l.invalid as f64));
        out.push(("env/steps".into(), l.env_steps as f64));
        out
    }
}
