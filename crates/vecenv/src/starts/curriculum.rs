//! The race randomization curriculum: start disturbances that grow with training.

use slung_tasks::Task;

/// Level schedule of `[task.race.curriculum]`: `initial + (1 − initial) · min(steps / ramp, 1)`
/// for `steps` control steps taken by each env. The task scales its start disturbances
/// (`position_m`, `velocity_mps`, `angle_deg`) by the level at each training reset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Curriculum {
    /// Level at step 0, in [0, 1].
    initial: f64,
    /// Control steps per env over which the level reaches 1.
    ramp_steps: u64,
}

impl Curriculum {
    /// The curriculum of a race task with it switched on; `None` otherwise.
    pub fn new(task: &Task) -> Option<Self> {
        let c = task.race_config()?.curriculum;
        c.enabled.then_some(Self {
            initial: c.initial,
            ramp_steps: c.ramp_steps,
        })
    }

    /// The level after `steps` control steps.
    pub fn level(&self, steps: u64) -> f64 {
        let f = (steps as f64 / self.ramp_steps as f64).min(1.0);
        self.initial + (1.0 - self.initial) * f
    }
}
