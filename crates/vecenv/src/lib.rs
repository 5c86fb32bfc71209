//! Vectorized slung envs: N envs of one [`Task`](slung_tasks::Task) stepped in parallel with
//! rayon, auto-reset inside [`VecEnv::step`], results bit-identical for a seed whatever the
//! thread count.
//!
//! Buffers are struct-of-arrays, each contiguous over envs and never reallocated, so they can
//! be handed out zero-copy (the Python bindings alias them as numpy arrays):
//!
//! ```text
//! states       N × (13 + 13n) f64   flat dynamics states (slung_dynamics::StateLayout per env)
//! observations N × obs_dim     f32
//! rewards      N               f32
//! terminated   N               u8   1 = crash, divergence or invalid action (no bootstrap)
//! truncated    N               u8   1 = time limit (bootstrap from the value)
//! episode_len  N               u32  control steps in the current episode
//! ```
//! Each env's RNG is seeded by `(seed, env id)`. A step splits the envs into chunks of
//! `min(64, ⌈N / threads⌉)` envs, each stepped by one rayon task with its own scratch; an
//! env's step reads only its own buffers, its actions, the shared read-only task and the
//! step's reset context, so no result depends on the chunking or on scheduling. What crosses
//! envs (the start strategies' saved states, the episode log) is updated after the parallel
//! part, sequentially in env order.
//!
//! Training-mode auto-resets start where the task's start strategies say (race tasks:
//! distributed initialization from saved states, the randomization curriculum, and the
//! demonstration starts of [`VecEnv::set_demo_starts`]); [`VecEnv::take_log`] reports the
//! episodes that finished.
//!
//! [`VecEnv::snapshot`] copies one env's whole simulation (state and episode bookkeeping) and
//! [`VecEnv::restore`] puts it into any env of the same task, which then steps on bit for bit as
//! the original: what a sampling planner or a replay needs.
//!
//! Modules: `env` (the type, construction, accessors), `step` (reset and the parallel step
//! loop), `buffers` (the per-env arrays and their chunks), `starts` (training-start
//! strategies), `log` (episode statistics), `snapshot`, `config`, `error`.
//!
//! ```
//! use slung_tasks::Task;
//! use slung_vecenv::{VecEnv, VecEnvConfig};
//! let task = Task::builtin("hover1").unwrap();
//! let mut env = VecEnv::new(task, VecEnvConfig { num_envs: 8, seed: 1, threads: 1, ..Default::default() }).unwrap();
//! env.reset();
//! let actions = vec![0.0f32; 8 * env.act_dim()];
//! env.step(&actions).unwrap();
//! assert_eq!(env.observations().len(), 8 * 18);
//! assert!(env.rewards().iter().all(|r| r.is_finite()));
//! assert!(env.step(&actions[..5]).is_err());
//! ```
#![forbid(unsafe_code)]

mod buffers;
mod config;
mod env;
mod error;
mod log;
mod snapshot;
mod starts;
mod step;

pub use config::VecEnvConfig;
pub use env::VecEnv;
pub use error::EnvError;
pub use log::Finished;
pub use snapshot::EnvSnapshot;
