//! Tasks of slung: observations, rewards, terminations and start distributions.
//!
//! A [`Task`] is validated from a TOML [`TaskConfig`] once and then shared read-only; its
//! [`Task::reset`], [`Task::observe`] and [`Task::step`] are pure functions of a flat dynamics
//! state (see `slung_dynamics::StateLayout`) and a small [`EpisodeState`]. Tasks are built from
//! the shared terms in [`terms`].
//!
//! Where things are:
//! - [`registry`]: the built-in tasks and tracks and the one resolver ([`resolve_task`],
//!   [`resolve_track`]); [`overlay`]: `extends` and `key.path=value` overrides;
//! - [`config`]: the tables every task has (`[sim]`, the crash terms of `[reward]`,
//!   `[observation]`) and [`TaskConfig`]; [`arena`]: the arena box;
//! - [`hover`] and [`race`]: each kind's own config, observation, reward and start states
//!   (race also: tracks, gate passage and lap timing, reference lines);
//! - [`episode`]: the per-env episode state and what a step returns; [`task`]: the dispatch;
//!   [`terms`]: the shared observation blocks, reward kernels and crash checks; [`Rng`].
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

pub mod arena;
mod builtins;
pub mod config;
pub mod episode;
mod error;
pub mod hover;
pub mod overlay;
pub mod race;
pub mod registry;
mod rng;
pub mod task;
pub mod terms;

pub use config::TaskConfig;
pub use episode::{
    DemoStarts, EpisodeState, ResetContext, ResetMode, SavedStates, StepOutcome, TermSums,
    Termination, PREVIOUS_ACTION_MAX,
};
pub use error::TaskError;
pub use overlay::Override;
pub use race::RaceEpisode;
pub use registry::{builtin_toml, resolve_task, resolve_task_config, resolve_track, BUILTIN_NAMES};
pub use rng::Rng;
pub use task::{Task, TaskScratch};
