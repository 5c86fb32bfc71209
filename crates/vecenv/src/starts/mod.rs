//! Training starts: where a training-mode auto-reset puts an env. The step loop only asks
//! [`TrainingStarts`] for the [`slung_tasks::ResetContext`] of this step's resets and reports
//! each step back to it; the strategies behind it are
//! - [`segments`]: distributed initialization, restarts from states saved along the track;
//! - [`curriculum`]: start disturbances growing with the control steps taken;
//! - [`demo`]: demonstration starts on a reference line, set from outside.

pub(crate) mod curriculum;
pub(crate) mod demo;
pub(crate) mod segments;
mod training;

pub(crate) use training::TrainingStarts;
