//! The hover task (seed §2.2.1): bring the payload to a goal and hold it there.
//!
//! Observation: [`observe`]; reward: [`reward`]; start states: [`start`]; parameters:
//! [`config`] (`[task.hover]`, the hover weights of `[reward]`, `[reset.train]`/`[reset.eval]`).

pub mod config;
pub mod observe;
pub mod reward;
pub mod start;

pub use config::{HoverConfig, HoverReward, HoverTaskConfig, ResetConfig, StartConfig};
pub use observe::{obs_dim, observe};
pub use reward::{reward_terms, TERM_NAMES};
pub use start::sample_start;
