//! Gate passage, lap timing and gate progress: what a race step does on each substep's
//! payload path segment, built from the gates' crossing test and the shared crash term.
//!
//! Progress per substep is `d(a) − d(b)` for the payload's path `a → b` and the distance `d` to
//! the next gate (its centre, or with `progress_to = "opening"` the nearest point of its
//! opening). Across a passage at `x` the two halves are measured to the old and the new gate;
//! with `progress_at_passage = "continuous"` the change of target is credited too (see
//! [`ProgressAtPassage`]).

use glam::DVec3;
use slung_dynamics::StateRef;

use crate::race::{Crossing, ProgressAtPassage, ProgressTarget, RaceConfig, RaceTask, Track};
use crate::terms::{Crash, CrashKind};
use crate::EpisodeState;

/// What happened to the payload's path segment with respect to the gates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GateEvent {
    /// Nothing.
    None,
    /// The target gate was passed at this fraction of the segment.
    Passed(f64),
    /// A gate frame was hit at this point [m, world].
    Frame(DVec3),
}

/// Checks the segment `a → b` against the target gate (passing) and every gate (frames).
pub fn gate_event(track: &Track, target: usize, a: DVec3, b: DVec3) -> GateEvent {
    gate_event_with_margin(track, target, a, b, 0.0)
}

/// As [`gate_event`] with openings shrunk by `margin` [m] (training safety margin).
pub fn gate_event_with_margin(
    track: &Track,
    target: usize,
    a: DVec3,
    b: DVec3,
    margin: f64,
) -> GateEvent {
    for (k, g) in track.gates.iter().enumerate() {
        match g.crossing_with_margin(a, b, margin) {
            Crossing::Frame(p) => return GateEvent::Frame(p),
            Crossing::Passed(t) if k == target => return GateEvent::Passed(t),
            _ => {}
        }
    }
    GateEvent::None
}

/// Race bookkeeping of one episode: the segment flown, gates and laps, lap times, contacts.
/// Times are in seconds since the episode start; NaN where not yet reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaceEpisode {
    /// Index of the next gate to pass (the current segment).
    pub next_gate: u32,
    /// Gates passed in this episode.
    pub gates_passed: u32,
    /// Laps completed (last gate passed).
    pub laps: u32,
    /// Time of the latest passage of the first gate [s].
    pub last_gate0_time: f64,
    /// Time at which the first lap from the start pose was completed [s].
    pub first_lap_time: f64,
    /// Latest flying lap time, first gate to first gate [s].
    pub last_flying_lap: f64,
    /// Number of flying laps completed.
    pub flying_laps: u32,
    /// True when the episode began at the start pose (laps then count from rest).
    pub from_start: bool,
    /// Control steps with two quads closer than `proximity_m`.
    pub proximity_events: u32,
    /// Quad crossings of a gate frame border.
    pub quad_gate_contacts: u32,
    /// The payload's margin to the frame at its latest gate passage [m]: its distance to the
    /// nearest edge of the real opening at the crossing point ([`crate::race::Gate::edge_margin`];
    /// the training margin does not count). NaN before the first passage.
    pub last_passage_margin_m: f64,
}

impl Default for RaceEpisode {
    fn default() -> Self {
        Self {
            next_gate: 0,
            gates_passed: 0,
            laps: 0,
            last_gate0_time: f64::NAN,
            first_lap_time: f64::NAN,
            last_flying_lap: f64::NAN,
            flying_laps: 0,
            from_start: true,
            proximity_events: 0,
            quad_gate_contacts: 0,
            last_passage_margin_m: f64::NAN,
        }
    }
}

/// What the substeps of one control step accumulate toward its reward.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepProgress {
    /// Gate progress [m] (unweighted).
    pub progress: f64,
    /// Gate and lap bonuses earned (weighted).
    pub bonus: f64,
}

/// Distance [m] from `p` to gate `k`'s progress target (`margin` shrinks the opening).
fn target_distance(cfg: &RaceConfig, track: &Track, k: usize, p: DVec3, margin: f64) -> f64 {
    let gate = &track.gates[k];
    match cfg.progress_to {
        ProgressTarget::Centre => (p - gate.centre).length(),
        ProgressTarget::Opening => gate.distance_to_opening(p, margin),
    }
}

/// One substep of a race step: the payload moved `a → b` [m, world], ending in state `s`, at
/// `time`. Passes gates (counting gates, laps and lap times in `ep.race`), accumulates progress
/// and bonuses in `acc`, and returns the crash when the payload hit a gate frame (the opening
/// shrunk by `train_gate_margin_m` in training episodes).
pub fn substep(
    race: &RaceTask,
    ep: &mut EpisodeState,
    acc: &mut StepProgress,
    a: DVec3,
    b: DVec3,
    s: &StateRef<'_>,
    time: SubstepTime,
) -> Option<Crash> {
    let (cfg, reward, track) = (&race.config, &race.reward, &race.track);
    let training = ep.training;
    let ep = &mut ep.race;
    let target = ep.next_gate as usize;
    let margin = if training {
        cfg.train_gate_margin_m
    } else {
        0.0
    };
    let dist = |k: usize, p: DVec3| target_distance(cfg, track, k, p, margin);
    match gate_event_with_margin(track, target, a, b, margin) {
        GateEvent::Frame(p) => {
            return Some(Crash {
                kind: CrashKind::Gate,
                position: p,
                impact_speed: s.payload_velocity().length(),
            });
        }
        GateEvent::Passed(frac) => {
            let cross = a + frac * (b - a);
            acc.progress += dist(target, a) - dist(target, cross);
            let t = time.at(frac);
            let gate = &track.gates[target];
            ep.last_passage_margin_m = gate.edge_margin(gate.local(cross));
            ep.gates_passed += 1;
            acc.bonus += reward.gate_bonus;
            if target == 0 {
                if ep.last_gate0_time.is_finite() {
                    ep.last_flying_lap = t - ep.last_gate0_time;
                    ep.flying_laps += 1;
                }
                ep.last_gate0_time = t;
            }
            if target + 1 == track.len() {
                ep.laps += 1;
                acc.bonus += reward.lap_bonus;
                if ep.laps == 1 && ep.from_start {
                    ep.first_lap_time = t;
                }
            }
            ep.next_gate = ((target + 1) % track.len()) as u32;
            let next = ep.next_gate as usize;
            acc.progress += match cfg.progress_at_passage {
                ProgressAtPassage::Restart => dist(next, cross) - dist(next, b),
                ProgressAtPassage::Continuous => {
                    dist(target, cross) + dist(next, track.gates[target].centre) - dist(next, b)
                }
            };
        }
        GateEvent::None => acc.progress += dist(target, a) - dist(target, b),
    }
    None
}

/// When a substep happens: substep `index` of length `h` [s] of the control step that began
/// at `t0` [s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubstepTime {
    /// Start of the control step [s].
    pub t0: f64,
    /// Index of the substep in the control step.
    pub index: u32,
    /// Substep length [s].
    pub h: f64,
}

impl SubstepTime {
    /// The time [s] at fraction `frac` of the substep: `t0 + (index + frac) h`.
    #[inline]
    pub fn at(&self, frac: f64) -> f64 {
        self.t0 + (f64::from(self.index) + frac) * self.h
    }
}
