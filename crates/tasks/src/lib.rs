//! Tasks of slung: observations, rewards, terminations and start distributions.
//!
//! A [`Task`] is validated from a TOML [`TaskConfig`] once and then shared read-only; its
//! [`Task::reset`], [`Task::observe`] and [`Task::step`] are pure functions of a flat dynamics
//! state (see `slung_dynamics::StateLayout`) and a small [`EpisodeState`]. Tasks are built from
//! the shared terms in [`terms`].
//!
//! ```
//! use slung_tasks::{EpisodeState, ResetMode, Rng, Task};
//! let task = Task::builtin("hover1").unwrap();
//! let mut state = vec![0.0; task.state_dim()];
//! let mut ep = EpisodeState::default();
//! task.reset(ResetMode::Eval, &mut Rng::new(0, 0), &mut state, &mut ep);
//! let mut scratch = task.scratch();
//! // Thrust action 0 → half of the maximum collective thrust, no body rates.
//! let out = task.step(&mut state, &mut ep, &[0.0, 0.0, 0.0, 0.0], &mut scratch);
//! assert!(out.termination.is_none() && out.reward > 0.0);
//! let mut obs = vec![0.0f32; task.obs_dim()];
//! task.observe(&state, &ep, &mut obs);
//! assert_eq!(obs.len(), 18);
//! ```
#![forbid(unsafe_code)]

pub mod config;
mod error;
pub mod hover;
pub mod race;
mod rng;
mod task;
pub mod terms;
pub mod track;

pub use config::TaskConfig;
pub use error::TaskError;
pub use rng::Rng;
pub use task::{
    builtin_toml, EpisodeState, ResetContext, ResetMode, StepOutcome, Task, TaskScratch,
    Termination, BUILTIN_NAMES, PREVIOUS_ACTION_MAX,
};
