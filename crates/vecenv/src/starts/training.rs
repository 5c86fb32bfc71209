//! [`TrainingStarts`]: the three start strategies behind one small interface.

use slung_tasks::race::{DemoStart, DemoState};
use slung_tasks::{ResetContext, Task};

use super::curriculum::Curriculum;
use super::demo::DemoStarts;
use super::segments::SegmentPool;
use crate::buffers::Buffers;
use crate::EnvError;

/// The training-start strategies of one env set and the step counter that drives the
/// curriculum. The step loop calls [`TrainingStarts::context`] before a step (its resets read
/// it, read-only, from every thread) and [`TrainingStarts::record`] after it, sequentially in
/// env order: so what a reset draws never depends on the thread count.
#[derive(Debug, Clone)]
pub(crate) struct TrainingStarts {
    segments: Option<SegmentPool>,
    curriculum: Option<Curriculum>,
    demo: Option<DemoStarts>,
    steps_taken: u64,
}

impl TrainingStarts {
    /// The strategies `task` switches on (race tasks: `[task.race.distributed_init]`,
    /// `[task.race.curriculum]`; none for hover), no demo starts, no steps taken.
    pub fn new(task: &Task) -> Self {
        Self {
            segments: SegmentPool::new(task),
            curriculum: Curriculum::new(task),
            demo: None,
            steps_taken: 0,
        }
    }

    /// What this step's resets start from: the curriculum level, the saved states of the
    /// segment of the latest crash, the demo starts.
    pub fn context(&self) -> ResetContext<'_> {
        ResetContext {
            curriculum_level: self.curriculum_level(),
            saved: self.segments.as_ref().and_then(SegmentPool::saved),
            demo: self.demo.as_ref().map(DemoStarts::context),
        }
    }

    /// Takes note of a finished step of every env (`buffers` as the step left them): counts
    /// the step and updates the segment pool in env order.
    pub fn record(&mut self, buffers: &Buffers) {
        self.steps_taken += 1;
        if let Some(pool) = self.segments.as_mut() {
            pool.record(buffers);
        }
    }

    /// Curriculum level in [0, 1] for the next resets (0 without a curriculum).
    pub fn curriculum_level(&self) -> f64 {
        self.curriculum
            .as_ref()
            .map_or(0.0, |c| c.level(self.steps_taken))
    }

    /// Control steps taken by each env since construction (or since last set).
    pub fn steps_taken(&self) -> u64 {
        self.steps_taken
    }

    /// Sets the step counter (e.g. when resuming training).
    pub fn set_steps_taken(&mut self, steps: u64) {
        self.steps_taken = steps;
    }

    /// Sets (or, with an empty list and fraction 0, clears) the demo starts; see
    /// [`DemoStarts::new`] for what is refused. Unchanged on error.
    pub fn set_demo(
        &mut self,
        task: &Task,
        starts: Vec<DemoStart>,
        states: Vec<DemoState>,
        fraction: f64,
    ) -> Result<(), EnvError> {
        self.demo = DemoStarts::new(task, &starts, states, fraction)?;
        Ok(())
    }

    /// The demo starts' count and fraction, if set.
    pub fn demo(&self) -> Option<(usize, f64)> {
        self.demo.as_ref().map(|d| (d.len(), d.fraction()))
    }
}
