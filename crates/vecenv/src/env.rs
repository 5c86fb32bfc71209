//! [`VecEnv`]: N envs of one task, their buffers, thread pool and start strategies, and the
//! read and write access to them. Stepping: `step.rs`; snapshots: `snapshot.rs`.

use slung_tasks::race::{DemoStart, DemoState};
use slung_tasks::{EpisodeState, Task, TaskScratch};

use crate::buffers::Buffers;
use crate::log::{EpisodeLog, Finished};
use crate::starts::TrainingStarts;
use crate::{EnvError, VecEnvConfig};

/// Most envs a chunk (one rayon task, one [`TaskScratch`]) steps.
const MAX_CHUNK: usize = 64;

/// N envs of one task, stepped in parallel. See the crate docs for the buffer layout.
pub struct VecEnv {
    pub(crate) task: Task,
    pub(crate) cfg: VecEnvConfig,
    /// Envs per chunk: `min(64, ⌈N / threads⌉)`, at least 1.
    pub(crate) chunk: usize,
    pub(crate) pool: rayon::ThreadPool,
    pub(crate) buffers: Buffers,
    /// One per chunk.
    pub(crate) scratch: Vec<TaskScratch>,
    pub(crate) log: EpisodeLog,
    pub(crate) starts: TrainingStarts,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("task", &self.task.name())
            .field("cfg", &self.cfg)
            .finish()
    }
}

impl VecEnv {
    /// Builds `cfg.num_envs` envs of `task` and resets them all, so observations are valid
    /// at once (a [`VecEnv::reset`] before the first step is not needed; it would draw fresh
    /// starts). Refused for `num_envs = 0` or when the thread pool cannot be built.
    pub fn new(task: Task, cfg: VecEnvConfig) -> Result<Self, EnvError> {
        if cfg.num_envs == 0 {
            return Err(EnvError::Config {
                field: "num_envs",
                reason: "must be ≥ 1".into(),
            });
        }
        let threads = if cfg.threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            cfg.threads
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| EnvError::Pool(e.to_string()))?;
        let n = cfg.num_envs;
        // About one chunk per thread, at most MAX_CHUNK envs each. The chunking depends on the
        // thread count but results do not: an env's step reads only its own buffers, its
        // actions and the shared read-only task and reset context, and the chunk's scratch is
        // work space written before it is read.
        let chunk = MAX_CHUNK.min(n.div_ceil(threads.max(1))).max(1);
        let scratch = (0..n.div_ceil(chunk)).map(|_| task.scratch()).collect();
        let mut env = Self {
            cfg,
            chunk,
            pool,
            buffers: Buffers::new(&task, n, cfg.seed),
            scratch,
            log: EpisodeLog::default(),
            starts: TrainingStarts::new(&task),
            task,
        };
        env.reset();
        Ok(env)
    }

    /// Curriculum level in [0, 1] for the next resets: `initial + (1 − initial) · steps / ramp`
    /// (race tasks with the curriculum on; 0 otherwise).
    pub fn curriculum_level(&self) -> f64 {
        self.starts.curriculum_level()
    }

    /// Sets the demonstration starts: from now on a training-mode auto-reset starts on a
    /// uniformly drawn one of `starts` with probability `fraction` (see
    /// [`slung_tasks::race::DemoStart`] and [`slung_tasks::race::demo_start`]); the other
    /// resets are unchanged. Race tasks only; `fraction` in [0, 1], `starts` non-empty when
    /// `fraction > 0`, each start's gate a gate of the track. An empty list clears them. Eval
    /// mode ignores them. Refused, with the starts unchanged, otherwise.
    pub fn set_demo_starts(
        &mut self,
        starts: Vec<DemoStart>,
        fraction: f64,
    ) -> Result<(), EnvError> {
        self.starts
            .set_demo(&self.task, starts, Vec::new(), fraction)
    }

    /// Sets whole-state demonstration starts (e.g. the nodes of a `slung plan` full-model lap),
    /// replacing any demo starts set before: from now on a training-mode auto-reset starts on
    /// a uniformly drawn one of `states` (copied, then the start disturbance; see
    /// [`slung_tasks::race::DemoState`]) with probability `fraction`. Refused as
    /// [`VecEnv::set_demo_starts`] is, and for a state of the wrong length, not finite or off
    /// its manifolds.
    pub fn set_demo_states(
        &mut self,
        states: Vec<DemoState>,
        fraction: f64,
    ) -> Result<(), EnvError> {
        self.starts
            .set_demo(&self.task, Vec::new(), states, fraction)
    }

    /// The demonstration starts' count and fraction, if set.
    pub fn demo_starts(&self) -> Option<(usize, f64)> {
        self.starts.demo()
    }

    /// Control steps taken by each env since construction or the last
    /// [`VecEnv::set_steps_taken`] (drives the curriculum).
    pub fn steps_taken(&self) -> u64 {
        self.starts.steps_taken()
    }

    /// Sets the step counter that drives the curriculum (e.g. when resuming training).
    pub fn set_steps_taken(&mut self, steps: u64) {
        self.starts.set_steps_taken(steps);
    }

    /// The task.
    pub fn task(&self) -> &Task {
        &self.task
    }
    /// The configuration.
    pub fn config(&self) -> &VecEnvConfig {
        &self.cfg
    }
    /// Number of envs N.
    pub fn num_envs(&self) -> usize {
        self.cfg.num_envs
    }
    /// Observation length per env.
    pub fn obs_dim(&self) -> usize {
        self.task.obs_dim()
    }
    /// Action length per env.
    pub fn act_dim(&self) -> usize {
        self.task.act_dim()
    }
    /// Observations, N × obs_dim row-major.
    pub fn observations(&self) -> &[f32] {
        &self.buffers.obs
    }
    /// Rewards of the last step.
    pub fn rewards(&self) -> &[f32] {
        &self.buffers.rewards
    }
    /// 1 where the last step ended the episode by a terminal event.
    pub fn terminated(&self) -> &[u8] {
        &self.buffers.terminated
    }
    /// 1 where the last step ended the episode at the time limit.
    pub fn truncated(&self) -> &[u8] {
        &self.buffers.truncated
    }
    /// Control steps taken in each env's current episode.
    pub fn episode_lengths(&self) -> &[u32] {
        &self.buffers.episode_len
    }
    /// Overrides episode step counters (rsl-rl randomizes them to spread time-outs); values
    /// are clamped to `max_episode_steps − 1`. Refused unless `lengths` has N values.
    pub fn set_episode_lengths(&mut self, lengths: &[u32]) -> Result<(), EnvError> {
        if lengths.len() != self.cfg.num_envs {
            return Err(EnvError::Length {
                what: "episode_lengths",
                expected: self.cfg.num_envs,
                got: lengths.len(),
            });
        }
        let max = self.task.max_episode_steps().saturating_sub(1);
        let b = &mut self.buffers;
        for ((ep, l), out) in b.episodes.iter_mut().zip(lengths).zip(&mut b.episode_len) {
            ep.steps = (*l).min(max);
            *out = ep.steps;
        }
        Ok(())
    }

    /// Flat dynamics state of env `i` (`slung_dynamics::StateLayout`; SI units, world frame).
    pub fn state(&self, i: usize) -> &[f64] {
        self.buffers.state(i)
    }
    /// All flat dynamics states, N × state_dim.
    pub fn states(&self) -> &[f64] {
        &self.buffers.states
    }
    /// Episode bookkeeping of env `i`.
    pub fn episode(&self, i: usize) -> &EpisodeState {
        &self.buffers.episodes[i]
    }
    /// The episode env `i` finished in the last step, if any.
    pub fn finished(&self, i: usize) -> Option<&Finished> {
        self.buffers.finished[i].as_ref()
    }
    /// False for envs frozen after finishing (only without auto-reset).
    pub fn is_active(&self, i: usize) -> bool {
        self.buffers.active[i]
    }

    /// Episode statistics since the last call, as `(name, value)` pairs:
    /// `episode/count`; when episodes finished, the means `episode/return`,
    /// `episode/length_s` (seconds), `reward/<term>` (the term's mean per step) and, race tasks,
    /// `episode/gates_passed` and `episode/laps`; race tasks `train/curriculum_level`; the
    /// totals `episode/crash_ground`, `episode/crash_wall`, `episode/crash_gate`,
    /// `episode/diverged`, `episode/timeouts`, `env/invalid_actions` and `env/steps` (env
    /// steps: N per step). Means are over the episodes that finished.
    pub fn take_log(&mut self) -> Vec<(String, f64)> {
        let level = self.curriculum_level();
        self.log.take(&self.task, level)
    }

    pub(crate) fn check_index(&self, i: usize) -> Result<(), EnvError> {
        if i >= self.cfg.num_envs {
            return Err(EnvError::Index {
                index: i,
                num_envs: self.cfg.num_envs,
            });
        }
        Ok(())
    }
}
