//! [`VecEnvConfig`]: how many envs, which seed, how many threads, which starts.

use slung_tasks::ResetMode;

/// How to build a [`crate::VecEnv`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VecEnvConfig {
    /// Number of envs N (≥ 1). Default 100 (the seed's).
    pub num_envs: usize,
    /// Run seed; env `i` draws from `Rng::new(seed, i)`.
    pub seed: u64,
    /// Worker threads of the env's own rayon pool; 0 = `std::thread::available_parallelism()`
    /// (the cores this process may use). Results do not depend on it.
    pub threads: usize,
    /// Start distribution.
    pub mode: ResetMode,
    /// Reset finished envs inside `step` (training). When false, a finished env is frozen
    /// (not stepped, reward 0, its flags kept) until [`crate::VecEnv::reset`] (evaluation).
    pub auto_reset: bool,
}

impl Default for VecEnvConfig {
    fn default() -> Self {
        Self {
            num_envs: 100,
            seed: 0,
            threads: 0,
            mode: ResetMode::Train,
            auto_reset: true,
        }
    }
}
