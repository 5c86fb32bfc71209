//! What an episode is: its per-env bookkeeping ([`EpisodeState`]), how it starts
//! ([`ResetMode`], [`ResetContext`]) and how one step of it ends ([`StepOutcome`],
//! [`Termination`]).

use std::ops::Index;

use crate::race::{DemoStart, DemoState, RaceEpisode};
use crate::terms::Crash;

/// Which start distribution `reset` draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetMode {
    /// The training distribution (hover: `[reset.train]`; race: curriculum and distributed init).
    Train,
    /// The evaluation distribution (hover: `[reset.eval]`; race: the start pose).
    Eval,
}

/// Why an episode ended early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Termination {
    /// The payload hit the ground, a wall or a gate.
    Crash(Crash),
    /// The state became non-finite or ran away.
    Diverged,
    /// The action contained NaN or infinity.
    InvalidAction,
}

/// Result of one control step of one env.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Reward of this step.
    pub reward: f64,
    /// Set when the episode ended by a terminal event.
    pub termination: Option<Termination>,
    /// True when the episode hit its time limit (and did not terminate).
    pub truncated: bool,
}

/// Capacity of [`EpisodeState::previous_action`]: actions of up to 8 quads.
pub const PREVIOUS_ACTION_MAX: usize = 32;

/// Sums over an episode of each unweighted shaped reward term, in the order of
/// [`crate::Task::term_names`] (hover: [`crate::hover::TERM_NAMES`]; race: `progress` [m] and,
/// with a reference line, `reference_excess` [m]). Entries past the task's terms stay 0.
///
/// ```
/// let mut sums = slung_tasks::TermSums::default();
/// sums.add(1, 0.5);
/// sums.add(1, 0.25);
/// assert_eq!((sums[0], sums[1]), (0.0, 0.75));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TermSums {
    sums: [f64; TermSums::MAX],
}

impl TermSums {
    /// Most terms a task may log.
    pub const MAX: usize = 12;

    /// Adds `value` to term `k` (`k <` [`TermSums::MAX`]).
    #[inline]
    pub fn add(&mut self, k: usize, value: f64) {
        self.sums[k] += value;
    }

    /// All [`TermSums::MAX`] sums; the first `term_names().len()` are the task's.
    pub fn as_array(&self) -> &[f64; TermSums::MAX] {
        &self.sums
    }
}

impl Index<usize> for TermSums {
    type Output = f64;
    fn index(&self, k: usize) -> &f64 {
        &self.sums[k]
    }
}

/// Per-env episode bookkeeping (small, `Copy`). Times are in seconds since the episode start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeState {
    /// Control steps taken in this episode.
    pub steps: u32,
    /// Time limit of this episode in control steps (set at reset from the mode).
    pub max_steps: u32,
    /// Sum of rewards so far.
    pub ret: f64,
    /// Sum of each unweighted shaped reward term so far.
    pub terms: TermSums,
    /// Simulated time [s].
    pub time: f64,
    /// Largest payload speed seen [m/s].
    pub max_speed: f64,
    /// True for episodes started by a training reset (training-only margins apply).
    pub training: bool,
    /// The action of the latest control step as applied (clipped to [−1, 1]; first 4 n
    /// used), zeros at the episode's start; observed with `[observation] previous_action`.
    pub previous_action: [f32; PREVIOUS_ACTION_MAX],
    /// Race bookkeeping: next gate, laps, lap times, contacts (untouched by hover tasks).
    pub race: RaceEpisode,
}

impl Default for EpisodeState {
    fn default() -> Self {
        Self {
            steps: 0,
            max_steps: u32::MAX,
            ret: 0.0,
            terms: TermSums::default(),
            time: 0.0,
            max_speed: 0.0,
            training: false,
            previous_action: [0.0; PREVIOUS_ACTION_MAX],
            race: RaceEpisode::default(),
        }
    }
}

/// Saved states of one race segment to restart in (distributed initialization).
#[derive(Debug, Clone, Copy)]
pub struct SavedStates<'a> {
    /// Flat states, each `state_dim` long, back to back.
    pub states: &'a [f64],
    /// The segment they belong to: the gate to pass next (0-based).
    pub segment: u32,
}

/// Demonstration starts and how often a training reset uses one. A demo reset draws uniformly
/// among `starts` and `states` together (with `states` empty exactly the draw of `starts`
/// alone).
#[derive(Debug, Clone, Copy)]
pub struct DemoStarts<'a> {
    /// The starts on a line (see [`DemoStart`]).
    pub starts: &'a [DemoStart],
    /// The whole-state starts (see [`DemoState`]).
    pub states: &'a [DemoState],
    /// Fraction of training resets drawn from them, in [0, 1].
    pub fraction: f64,
}

/// Cross-env inputs to a training reset, provided by the vectorized env.
#[derive(Debug, Clone, Copy, Default)]
pub struct ResetContext<'a> {
    /// Curriculum level in [0, 1] (race, training; ignored when the curriculum is off).
    pub curriculum_level: f64,
    /// Saved states of the segment to restart in (race, distributed initialization).
    pub saved: Option<SavedStates<'a>>,
    /// Demonstration starts (race). A training reset draws a demo start first with their
    /// fraction's probability; otherwise it proceeds as without demos (distributed init or the
    /// nominal start). At fraction 0 it draws exactly what it draws without demos.
    pub demo: Option<DemoStarts<'a>>,
}
