//! Demonstration starts: training resets on states of a reference line (a reverse
//! curriculum), set from outside the env.

use slung_tasks::race::{DemoStart, DemoState};
use slung_tasks::Task;

use crate::EnvError;

/// Validated demo starts and the fraction of training resets drawn from them. A training
/// reset draws a demo start (uniformly) with probability `fraction` and proceeds as without
/// demos otherwise; eval resets ignore them.
#[derive(Debug, Clone)]
pub(crate) struct DemoStarts {
    starts: Vec<DemoStart>,
    states: Vec<DemoState>,
    fraction: f64,
}

impl DemoStarts {
    /// Validates `starts` for `task`: refused unless the task is a race task, `fraction` is in
    /// [0, 1], each start is finite with a non-zero thrust direction and a gate of the track
    /// as next gate (checked whether or not it was built with `DemoStart::new`; its thrust
    /// direction is normalized), and the list is non-empty when `fraction > 0`. An empty list
    /// (with fraction 0) gives `None`: no demo starts. Whole-state starts `states` are
    /// checked again (`DemoState::new`: the model's layout, finite, on the manifolds, the
    /// gate of the track).
    pub fn new(
        task: &Task,
        starts: &[DemoStart],
        states: Vec<DemoState>,
        fraction: f64,
    ) -> Result<Option<Self>, EnvError> {
        let Some(track) = task.track() else {
            return Err(EnvError::Config {
                field: "demo_starts",
                reason: format!("task `{}` is not a race task", task.name()),
            });
        };
        if !(0.0..=1.0).contains(&fraction) {
            return Err(EnvError::Config {
                field: "demo_fraction",
                reason: format!("must be in [0, 1], got {fraction}"),
            });
        }
        let starts = starts
            .iter()
            .enumerate()
            .map(|(k, d)| {
                DemoStart::new(
                    d.position.to_array(),
                    d.velocity.to_array(),
                    d.thrust_dir.to_array(),
                    d.next_gate,
                    track.len(),
                    &format!("start {k}"),
                )
                .map_err(|e| EnvError::Config {
                    field: "demo_starts",
                    reason: e.to_string(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let states = states
            .into_iter()
            .enumerate()
            .map(|(k, d)| {
                DemoState::new(
                    task.model(),
                    d.state,
                    d.next_gate,
                    track.len(),
                    &format!("state {k}"),
                )
                .map_err(|e| EnvError::Config {
                    field: "demo_states",
                    reason: e.to_string(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        if starts.is_empty() && states.is_empty() {
            if fraction > 0.0 {
                return Err(EnvError::Config {
                    field: "demo_starts",
                    reason: "no starts given for a fraction > 0".into(),
                });
            }
            return Ok(None);
        }
        Ok(Some(Self {
            starts,
            states,
            fraction,
        }))
    }

    /// The starts and fraction as a `ResetContext` carries them.
    pub fn context(&self) -> slung_tasks::DemoStarts<'_> {
        slung_tasks::DemoStarts {
            starts: &self.starts,
            states: &self.states,
            fraction: self.fraction,
        }
    }

    /// Number of starts, line and whole-state (≥ 1).
    pub fn len(&self) -> usize {
        self.starts.len() + self.states.len()
    }

    /// Fraction of training resets drawn from them, in [0, 1].
    pub fn fraction(&self) -> f64 {
        self.fraction
    }
}
