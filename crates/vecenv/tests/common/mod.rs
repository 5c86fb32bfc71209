//! Helpers shared by the vecenv test files.
#![allow(dead_code)] // each test file uses its own subset

use slung_tasks::{ResetMode, Task};
use slung_vecenv::{VecEnv, VecEnvConfig};

/// `n` training envs of built-in task `task` with auto-reset.
pub fn env(task: &str, n: usize, seed: u64, threads: usize) -> VecEnv {
    env_of(Task::builtin(task).unwrap(), n, seed, threads)
}

/// `n` training envs of `task` with auto-reset.
pub fn env_of(task: Task, n: usize, seed: u64, threads: usize) -> VecEnv {
    VecEnv::new(
        task,
        VecEnvConfig {
            num_envs: n,
            seed,
            threads,
            mode: ResetMode::Train,
            auto_reset: true,
        },
    )
    .unwrap()
}
