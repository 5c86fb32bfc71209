//! Vectorized slung envs: N envs of one [`Task`] stepped in parallel with rayon, auto-reset
//! inside [`VecEnv::step`], results bit-identical for a seed whatever the thread count.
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
//! Each env's RNG is seeded by `(seed, env id)`; envs are split into fixed chunks, each stepped
//! by one rayon task with its own scratch, so no result depends on scheduling.
//!
//! [`VecEnv::snapshot`] copies one env's whole simulation (state and episode bookkeeping) and
//! [`VecEnv::restore`] puts it into any env of the same task, which then steps on bit for bit as
//! the original: what a sampling planner or a replay needs.
//!
//! ```
//! use slung_tasks::{ResetMode, Task};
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

use std::sync::Arc;

use rayon::prelude::*;
use slung_tasks::race::DemoStart;
use slung_tasks::terms::CrashKind;
use slung_tasks::{
    DemoStarts, EpisodeState, ResetContext, ResetMode, Rng, SavedStates, Task, TaskScratch,
    TermSums, Termination,
};
use thiserror::Error;

/// Errors of the vectorized env.
#[derive(Debug, Error)]
pub enum EnvError {
    /// The action buffer has the wrong length.
    #[error("actions: expected {expected} values ({num_envs} envs × {act_dim}), got {got}")]
    ActionShape {
        /// Expected length.
        expected: usize,
        /// Number of envs.
        num_envs: usize,
        /// Actions per env.
        act_dim: usize,
        /// Length given.
        got: usize,
    },
    /// A buffer given to a setter has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// Bad configuration.
    #[error("vecenv config `{field}`: {reason}")]
    Config {
        /// Field name.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The rayon pool could not be built.
    #[error("thread pool: {0}")]
    Pool(String),
    /// An env index out of range.
    #[error("env index {index} out of range (num_envs = {num_envs})")]
    Index {
        /// Index given.
        index: usize,
        /// Number of envs.
        num_envs: usize,
    },
    /// A snapshot that does not fit this env.
    #[error("snapshot: {0}")]
    Snapshot(String),
}

/// One env's whole simulation at a control step: its flat dynamics state and its episode
/// bookkeeping (time, next gate, laps, lap times, returns). Stepping two envs restored from the
/// same snapshot with the same actions gives bit-identical results, which is what a
/// sampling planner (MPPI, tree search) or a replay needs. The env's random stream is not part
/// of it: it only drives resets, and each env keeps its own.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSnapshot {
    /// Name of the task it was taken from.
    pub task: String,
    /// Flat dynamics state (`slung_dynamics::StateLayout`; SI units, world frame).
    pub state: Vec<f64>,
    /// Episode bookkeeping.
    pub episode: EpisodeState,
}

/// How to build a [`VecEnv`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VecEnvConfig {
    /// Number of envs N (≥ 1). Default 100 (the seed's).
    pub num_envs: usize,
    /// Run seed; env `i` draws from `Rng::new(seed, i)`.
    pub seed: u64,
    /// Worker threads; 0 = one per core.
    pub threads: usize,
    /// Start distribution.
    pub mode: ResetMode,
    /// Reset finished envs inside `step` (training). When false, a finished env is frozen
    /// (not stepped, reward 0, its flags kept) until [`VecEnv::reset`] (evaluation).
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

/// Summary of a finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finished {
    /// Sum of rewards.
    pub ret: f64,
    /// Control steps.
    pub steps: u32,
    /// Why it ended early, if it did.
    pub termination: Option<Termination>,
    /// True when it hit the time limit.
    pub truncated: bool,
    /// Unweighted shaped reward terms, summed over the episode.
    pub term_sums: TermSums,
    /// The episode's final bookkeeping (race: gates, laps, lap times, …).
    pub episode: EpisodeState,
}

#[derive(Debug, Default, Clone)]
struct LogAcc {
    episodes: u64,
    ret: f64,
    steps: f64,
    crashes: [u64; 3],
    diverged: u64,
    invalid: u64,
    timeouts: u64,
    terms: [f64; 8],
    env_steps: u64,
    gates: f64,
    laps: f64,
}

/// Saved valid states per track segment (distributed initialization), ring buffers filled in
/// env order after each step, read-only while envs step: deterministic.
#[derive(Debug, Clone, Default)]
struct SegmentPool {
    cap: usize,
    every: u32,
    states: Vec<Vec<f64>>,
    pushes: Vec<usize>,
    crash_segment: Option<u32>,
}

impl SegmentPool {
    fn new(task: &Task) -> Option<Self> {
        let rc = task.race_config()?;
        let d = rc.distributed_init;
        if !d.enabled {
            return None;
        }
        let segments = task.track().map_or(0, |t| t.len());
        Some(Self {
            cap: d.states_per_segment as usize,
            every: d.save_every,
            states: vec![Vec::new(); segments],
            pushes: vec![0; segments],
            crash_segment: None,
        })
    }

    fn push(&mut self, segment: usize, state: &[f64]) {
        let sd = state.len();
        let buf = &mut self.states[segment];
        let k = self.pushes[segment] % self.cap;
        if buf.len() < self.cap * sd {
            buf.extend_from_slice(state);
        } else {
            buf[k * sd..(k + 1) * sd].copy_from_slice(state);
        }
        self.pushes[segment] += 1;
    }

    fn saved(&self) -> Option<SavedStates<'_>> {
        let seg = self.crash_segment?;
        let buf = &self.states[seg as usize];
        (!buf.is_empty()).then_some(SavedStates {
            states: buf.as_slice(),
            segment: seg,
        })
    }
}

/// N envs of one task, stepped in parallel. See the crate docs for the buffer layout.
pub struct VecEnv {
    task: Arc<Task>,
    cfg: VecEnvConfig,
    chunk: usize,
    pool: Arc<rayon::ThreadPool>,
    states: Vec<f64>,
    episodes: Vec<EpisodeState>,
    rngs: Vec<Rng>,
    obs: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
    episode_len: Vec<u32>,
    active: Vec<bool>,
    finished: Vec<Option<Finished>>,
    scratch: Vec<TaskScratch>,
    log: LogAcc,
    segments: Option<SegmentPool>,
    demo: Option<(Arc<[DemoStart]>, f64)>,
    steps_taken: u64,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("task", &self.task.name())
            .field("cfg", &self.cfg)
            .finish()
    }
}

struct ChunkMut<'a> {
    first: usize,
    states: &'a mut [f64],
    episodes: &'a mut [EpisodeState],
    rngs: &'a mut [Rng],
    obs: &'a mut [f32],
    rewards: &'a mut [f32],
    terminated: &'a mut [u8],
    truncated: &'a mut [u8],
    episode_len: &'a mut [u32],
    active: &'a mut [bool],
    finished: &'a mut [Option<Finished>],
    scratch: &'a mut TaskScratch,
}

impl VecEnv {
    /// Builds `cfg.num_envs` envs of `task`. Call [`VecEnv::reset`] before the first step
    /// (construction already draws start states, so observations are valid at once).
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
        // Fixed chunking independent of the thread count: 64 envs a chunk (fewer for small N).
        let chunk = 64.min(n.div_ceil(threads.max(1))).max(1);
        let num_chunks = n.div_ceil(chunk);
        let sd = task.state_dim();
        let od = task.obs_dim();
        let scratch = (0..num_chunks).map(|_| task.scratch()).collect();
        let mut env = Self {
            cfg,
            chunk,
            pool: Arc::new(pool),
            states: vec![0.0; n * sd],
            episodes: vec![EpisodeState::default(); n],
            rngs: (0..n).map(|i| Rng::new(cfg.seed, i as u64)).collect(),
            obs: vec![0.0; n * od],
            rewards: vec![0.0; n],
            terminated: vec![0; n],
            truncated: vec![0; n],
            episode_len: vec![0; n],
            active: vec![true; n],
            finished: vec![None; n],
            scratch,
            log: LogAcc::default(),
            segments: SegmentPool::new(&task),
            demo: None,
            steps_taken: 0,
            task: Arc::new(task),
        };
        env.reset();
        Ok(env)
    }

    fn chunks(&mut self) -> Vec<ChunkMut<'_>> {
        let c = self.chunk;
        let sd = self.task.state_dim();
        let od = self.task.obs_dim();
        let mut out = Vec::new();
        let iter = self
            .states
            .chunks_mut(c * sd)
            .zip(self.episodes.chunks_mut(c))
            .zip(self.rngs.chunks_mut(c))
            .zip(self.obs.chunks_mut(c * od))
            .zip(self.rewards.chunks_mut(c))
            .zip(self.terminated.chunks_mut(c))
            .zip(self.truncated.chunks_mut(c))
            .zip(self.episode_len.chunks_mut(c))
            .zip(self.active.chunks_mut(c))
            .zip(self.finished.chunks_mut(c))
            .zip(self.scratch.iter_mut());
        for (k, ((((((((((st, ep), rng), ob), rw), te), tr), el), ac), fi), sc)) in iter.enumerate()
        {
            out.push(ChunkMut {
                first: k * c,
                states: st,
                episodes: ep,
                rngs: rng,
                obs: ob,
                rewards: rw,
                terminated: te,
                truncated: tr,
                episode_len: el,
                active: ac,
                finished: fi,
                scratch: sc,
            });
        }
        out
    }

    /// Resets every env with fresh draws and clears all flags.
    pub fn reset(&mut self) {
        let task = Arc::clone(&self.task);
        let mode = self.cfg.mode;
        let sd = task.state_dim();
        let od = task.obs_dim();
        let pool = Arc::clone(&self.pool);
        let chunks = self.chunks();
        pool.install(|| {
            chunks.into_par_iter().for_each(|ch| {
                for j in 0..ch.rngs.len() {
                    let st = &mut ch.states[j * sd..(j + 1) * sd];
                    task.reset(mode, &mut ch.rngs[j], st, &mut ch.episodes[j]);
                    task.observe(st, &ch.episodes[j], &mut ch.obs[j * od..(j + 1) * od]);
                    ch.rewards[j] = 0.0;
                    ch.terminated[j] = 0;
                    ch.truncated[j] = 0;
                    ch.episode_len[j] = 0;
                    ch.active[j] = true;
                    ch.finished[j] = None;
                }
            });
        });
    }

    /// Steps every env by one control step with `actions` (N × act_dim, row-major, clipped to
    /// [−1, 1]). Envs whose actions contain NaN/inf are terminated (and counted in the log);
    /// finished envs are reset (when `auto_reset`) and their observation is the new episode's
    /// first one.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), EnvError> {
        let ad = self.task.act_dim();
        let n = self.cfg.num_envs;
        if actions.len() != n * ad {
            return Err(EnvError::ActionShape {
                expected: n * ad,
                num_envs: n,
                act_dim: ad,
                got: actions.len(),
            });
        }
        let task = Arc::clone(&self.task);
        let mode = self.cfg.mode;
        let auto = self.cfg.auto_reset;
        let sd = task.state_dim();
        let od = task.obs_dim();
        let pool = Arc::clone(&self.pool);
        let level = self.curriculum_level();
        let saved_pool = self.segments.take();
        let demo = self.demo.clone();
        let ctx = ResetContext {
            curriculum_level: level,
            saved: saved_pool.as_ref().and_then(SegmentPool::saved),
            demo: demo.as_ref().map(|(d, f)| DemoStarts {
                starts: &d[..],
                fraction: *f,
            }),
        };
        let chunks = self.chunks();
        pool.install(|| {
            chunks.into_par_iter().for_each(|ch| {
                for j in 0..ch.rngs.len() {
                    ch.finished[j] = None;
                    if !ch.active[j] {
                        ch.rewards[j] = 0.0;
                        continue;
                    }
                    let e = ch.first + j;
                    let st = &mut ch.states[j * sd..(j + 1) * sd];
                    let ep = &mut ch.episodes[j];
                    let out = task.step(st, ep, &actions[e * ad..(e + 1) * ad], ch.scratch);
                    ch.rewards[j] = out.reward as f32;
                    ch.terminated[j] = u8::from(out.termination.is_some());
                    ch.truncated[j] = u8::from(out.truncated);
                    if out.termination.is_some() || out.truncated {
                        ch.finished[j] = Some(Finished {
                            ret: ep.ret,
                            steps: ep.steps,
                            termination: out.termination,
                            truncated: out.truncated,
                            term_sums: ep.terms,
                            episode: *ep,
                        });
                        if auto {
                            task.reset_with(mode, &mut ch.rngs[j], st, ep, &ctx);
                        } else {
                            ch.active[j] = false;
                        }
                    }
                    task.observe(st, ep, &mut ch.obs[j * od..(j + 1) * od]);
                    ch.episode_len[j] = ep.steps;
                }
            });
        });
        self.segments = saved_pool;
        self.steps_taken += 1;
        // Sequential, ordered updates (segment pool, log): deterministic.
        if let Some(p) = self.segments.as_mut() {
            let sd = self.task.state_dim();
            for e in 0..n {
                match &self.finished[e] {
                    Some(f) => {
                        if matches!(f.termination, Some(Termination::Crash(_))) {
                            p.crash_segment = Some(f.episode.race.next_gate);
                        }
                    }
                    None => {
                        let ep = &self.episodes[e];
                        if self.active[e] && ep.steps > 0 && ep.steps % p.every == 0 {
                            p.push(
                                ep.race.next_gate as usize,
                                &self.states[e * sd..(e + 1) * sd],
                            );
                        }
                    }
                }
            }
        }
        self.log.env_steps += n as u64;
        for f in self.finished.iter().flatten() {
            let l = &mut self.log;
            l.episodes += 1;
            l.ret += f.ret;
            l.steps += f64::from(f.steps);
            if f.truncated {
                l.timeouts += 1;
            }
            match f.termination {
                Some(Termination::Crash(c)) => {
                    l.crashes[match c.kind {
                        CrashKind::Ground => 0,
                        CrashKind::Wall => 1,
                        CrashKind::Gate => 2,
                    }] += 1
                }
                Some(Termination::Diverged) => l.diverged += 1,
                Some(Termination::InvalidAction) => l.invalid += 1,
                None => {}
            }
            for k in 0..8 {
                l.terms[k] += f.term_sums[k] / f64::from(f.steps.max(1));
            }
            l.gates += f64::from(f.episode.race.gates_passed);
            l.laps += f64::from(f.episode.race.laps);
        }
        Ok(())
    }

    /// Curriculum level in [0, 1] for the next resets: `initial + (1 − initial) · steps / ramp`
    /// (race tasks with the curriculum on; 0 otherwise).
    pub fn curriculum_level(&self) -> f64 {
        match self.task.race_config() {
            Some(rc) if rc.curriculum.enabled => {
                let c = rc.curriculum;
                let f = (self.steps_taken as f64 / c.ramp_steps as f64).min(1.0);
                c.initial + (1.0 - c.initial) * f
            }
            _ => 0.0,
        }
    }

    /// Sets the demonstration starts: from now on a training-mode auto-reset starts on a
    /// uniformly drawn one of `starts` with probability `fraction` (see
    /// [`slung_tasks::race::DemoStart`] and [`slung_tasks::race::demo_start`]); the other
    /// resets are unchanged. Race tasks only; `fraction` in [0, 1], `starts` non-empty when
    /// `fraction > 0`, each start's gate a gate of the track. An empty list clears them. Eval
    /// mode ignores them.
    pub fn set_demo_starts(
        &mut self,
        starts: Vec<DemoStart>,
        fraction: f64,
    ) -> Result<(), EnvError> {
        let Some(track) = self.task.track() else {
            return Err(EnvError::Config {
                field: "demo_starts",
                reason: format!("task `{}` is not a race task", self.task.name()),
            });
        };
        if !(0.0..=1.0).contains(&fraction) {
            return Err(EnvError::Config {
                field: "demo_fraction",
                reason: format!("must be in [0, 1], got {fraction}"),
            });
        }
        // Validated (finite, a non-zero thrust direction, normalized; a gate of the track)
        // whether or not the caller built them with `DemoStart::new`.
        let starts = starts
            .iter()
            .enumerate()
            .map(|(k, d)| {
                DemoStart::new(
                    d.position.to_array(),
                    d.velocity.to_array(),
                    d.thrust_dir.to_array(),
                    d.next_gate,
                    track.len(),
                    &format!("start {k}"),
                )
                .map_err(|e| EnvError::Config {
                    field: "demo_starts",
                    reason: e.to_string(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        if starts.is_empty() {
            if fraction > 0.0 {
                return Err(EnvError::Config {
                    field: "demo_starts",
                    reason: "no starts given for a fraction > 0".into(),
                });
            }
            self.demo = None;
        } else {
            self.demo = Some((starts.into(), fraction));
        }
        Ok(())
    }

    /// The demonstration starts' count and fraction, if set.
    pub fn demo_starts(&self) -> Option<(usize, f64)> {
        self.demo.as_ref().map(|(d, f)| (d.len(), *f))
    }

    /// Control steps taken by each env since construction (drives the curriculum).
    pub fn steps_taken(&self) -> u64 {
        self.steps_taken
    }

    /// Sets the step counter that drives the curriculum (e.g. when resuming training).
    pub fn set_steps_taken(&mut self, steps: u64) {
        self.steps_taken = steps;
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
        &self.obs
    }
    /// Rewards of the last step.
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }
    /// 1 where the last step ended the episode by a terminal event.
    pub fn terminated(&self) -> &[u8] {
        &self.terminated
    }
    /// 1 where the last step ended the episode at the time limit.
    pub fn truncated(&self) -> &[u8] {
        &self.truncated
    }
    /// Control steps taken in each env's current episode.
    pub fn episode_lengths(&self) -> &[u32] {
        &self.episode_len
    }
    /// Overrides episode step counters (rsl-rl randomizes them to spread time-outs).
    pub fn set_episode_lengths(&mut self, lengths: &[u32]) -> Result<(), EnvError> {
        if lengths.len() != self.cfg.num_envs {
            return Err(EnvError::Length {
                what: "episode_lengths",
                expected: self.cfg.num_envs,
                got: lengths.len(),
            });
        }
        let max = self.task.max_episode_steps().saturating_sub(1);
        for ((ep, l), out) in self
            .episodes
            .iter_mut()
            .zip(lengths)
            .zip(&mut self.episode_len)
        {
            ep.steps = (*l).min(max);
            *out = ep.steps;
        }
        Ok(())
    }
    /// A copy of env `i`'s simulation (see [`EnvSnapshot`]).
    pub fn snapshot(&self, i: usize) -> Result<EnvSnapshot, EnvError> {
        self.check_index(i)?;
        Ok(EnvSnapshot {
            task: self.task.name().to_string(),
            state: self.state(i).to_vec(),
            episode: self.episodes[i],
        })
    }

    /// Puts `snap` into env `i`: its dynamics state and episode bookkeeping, the observation
    /// computed afresh, the env active again (also after it finished without auto-reset) and
    /// its step flags cleared. The snapshot may come from another env of the same task, in
    /// this `VecEnv` or another. Refused, with the env unchanged, when the index is out of
    /// range, the state has the wrong length or a non-finite value, or the snapshot's next gate
    /// is not a gate of this task's track.
    pub fn restore(&mut self, i: usize, snap: &EnvSnapshot) -> Result<(), EnvError> {
        self.check_index(i)?;
        let sd = self.task.state_dim();
        if snap.state.len() != sd {
            return Err(EnvError::Snapshot(format!(
                "state has {} values, task `{}` has {sd} (snapshot of task `{}`)",
                snap.state.len(),
                self.task.name(),
                snap.task
            )));
        }
        if let Some(k) = snap.state.iter().position(|x| !x.is_finite()) {
            return Err(EnvError::Snapshot(format!(
                "state value {k} is not finite ({})",
                snap.state[k]
            )));
        }
        let gates = self.task.track().map_or(0, |t| t.len());
        if gates > 0 && snap.episode.race.next_gate as usize >= gates {
            return Err(EnvError::Snapshot(format!(
                "next gate {} is not a gate of the track ({gates} gates)",
                snap.episode.race.next_gate
            )));
        }
        let od = self.task.obs_dim();
        self.states[i * sd..(i + 1) * sd].copy_from_slice(&snap.state);
        self.episodes[i] = snap.episode;
        self.task.observe(
            &self.states[i * sd..(i + 1) * sd],
            &self.episodes[i],
            &mut self.obs[i * od..(i + 1) * od],
        );
        self.rewards[i] = 0.0;
        self.terminated[i] = 0;
        self.truncated[i] = 0;
        self.episode_len[i] = snap.episode.steps;
        self.active[i] = true;
        self.finished[i] = None;
        Ok(())
    }

    fn check_index(&self, i: usize) -> Result<(), EnvError> {
        if i >= self.cfg.num_envs {
            return Err(EnvError::Index {
                index: i,
                num_envs: self.cfg.num_envs,
            });
        }
        Ok(())
    }

    /// Flat dynamics state of env `i`.
    pub fn state(&self, i: usize) -> &[f64] {
        let sd = self.task.state_dim();
        &self.states[i * sd..(i + 1) * sd]
    }
    /// All flat dynamics states, N × state_dim.
    pub fn states(&self) -> &[f64] {
        &self.states
    }
    /// Episode bookkeeping of env `i`.
    pub fn episode(&self, i: usize) -> &EpisodeState {
        &self.episodes[i]
    }
    /// The episode env `i` finished in the last step, if any.
    pub fn finished(&self, i: usize) -> Option<&Finished> {
        self.finished[i].as_ref()
    }
    /// False for envs frozen after finishing (only without auto-reset).
    pub fn is_active(&self, i: usize) -> bool {
        self.active[i]
    }

    /// Episode statistics since the last call, as `(name, value)` pairs:
    /// `episode/return`, `episode/length_s`, `episode/count`, `episode/crash_ground`,
    /// `episode/crash_wall`, `episode/crash_gate`, `episode/diverged`, `episode/timeouts`,
    /// `env/invalid_actions`, `reward/<term>` (mean per step), `env/steps`. Means are over the
    /// episodes that finished; counts are totals.
    pub fn take_log(&mut self) -> Vec<(String, f64)> {
        let l = std::mem::take(&mut self.log);
        let ne = l.episodes.max(1) as f64;
        let mut out = vec![("episode/count".to_string(), l.episodes as f64)];
        if l.episodes > 0 {
            out.push(("episode/return".into(), l.ret / ne));
            out.push((
                "episode/length_s".into(),
                l.steps / ne * self.task.control_dt(),
            ));
            for (k, name) in self.task.term_names().iter().enumerate() {
                out.push((format!("reward/{name}"), l.terms[k] / ne));
            }
            if self.task.track().is_some() {
                out.push(("episode/gates_passed".into(), l.gates / ne));
                out.push(("episode/laps".into(), l.laps / ne));
            }
        }
        if self.task.track().is_some() {
            out.push(("train/curriculum_level".into(), self.curriculum_level()));
        }
        out.push(("episode/crash_ground".into(), l.crashes[0] as f64));
        out.push(("episode/crash_wall".into(), l.crashes[1] as f64));
        out.push(("episode/crash_gate".into(), l.crashes[2] as f64));
        out.push(("episode/diverged".into(), l.diverged as f64));
        out.push(("episode/timeouts".into(), l.timeouts as f64));
        out.push(("env/invalid_actions".into(), l.invalid as f64));
        out.push(("env/steps".into(), l.env_steps as f64));
        out
    }
}
