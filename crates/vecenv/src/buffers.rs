//! The per-env buffers: struct-of-arrays, each contiguous over envs and never reallocated
//! (so the Python bindings can alias them zero-copy), and their split into the disjoint
//! chunks that the step loop hands to rayon tasks.

use slung_tasks::{EpisodeState, Rng, Task, TaskScratch};

use crate::log::Finished;

/// Every per-env array of a [`crate::VecEnv`]; env `i`'s row of a `*_dim`-wide buffer is
/// `i * dim .. (i + 1) * dim`. The layout is the crate docs' table.
#[derive(Debug)]
pub(crate) struct Buffers {
    /// Values per flat dynamics state (`Task::state_dim`).
    pub state_dim: usize,
    /// Values per observation (`Task::obs_dim`).
    pub obs_dim: usize,
    /// N × state_dim flat dynamics states (SI units, world frame).
    pub states: Vec<f64>,
    /// Episode bookkeeping of each env.
    pub episodes: Vec<EpisodeState>,
    /// Each env's random stream (`Rng::new(seed, env id)`); drives resets only.
    pub rngs: Vec<Rng>,
    /// N × obs_dim observations.
    pub obs: Vec<f32>,
    /// Reward of the last step.
    pub rewards: Vec<f32>,
    /// 1 = the last step ended the episode by a terminal event.
    pub terminated: Vec<u8>,
    /// 1 = the last step ended the episode at the time limit.
    pub truncated: Vec<u8>,
    /// Control steps in the current episode.
    pub episode_len: Vec<u32>,
    /// False for an env frozen after finishing (without auto-reset).
    pub active: Vec<bool>,
    /// The episode each env finished in the last step, if any.
    pub finished: Vec<Option<Finished>>,
}

/// One chunk's disjoint slices of [`Buffers`]: envs `first .. first + len`, and the chunk's
/// own task scratch.
pub(crate) struct ChunkMut<'a> {
    /// Index of the chunk's first env.
    pub first: usize,
    pub states: &'a mut [f64],
    pub episodes: &'a mut [EpisodeState],
    pub rngs: &'a mut [Rng],
    pub obs: &'a mut [f32],
    pub rewards: &'a mut [f32],
    pub terminated: &'a mut [u8],
    pub truncated: &'a mut [u8],
    pub episode_len: &'a mut [u32],
    pub active: &'a mut [bool],
    pub finished: &'a mut [Option<Finished>],
    pub scratch: &'a mut TaskScratch,
}

impl Buffers {
    /// Zeroed buffers for `n` envs of `task`, env `i`'s stream seeded by `(seed, i)`.
    pub fn new(task: &Task, n: usize, seed: u64) -> Self {
        let (sd, od) = (task.state_dim(), task.obs_dim());
        Self {
            state_dim: sd,
            obs_dim: od,
            states: vec![0.0; n * sd],
            episodes: vec![EpisodeState::default(); n],
            rngs: (0..n).map(|i| Rng::new(seed, i as u64)).collect(),
            obs: vec![0.0; n * od],
            rewards: vec![0.0; n],
            terminated: vec![0; n],
            truncated: vec![0; n],
            episode_len: vec![0; n],
            active: vec![true; n],
            finished: vec![None; n],
        }
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.rngs.len()
    }

    /// Env `i`'s flat dynamics state.
    pub fn state(&self, i: usize) -> &[f64] {
        &self.states[i * self.state_dim..(i + 1) * self.state_dim]
    }

    /// Splits the buffers into chunks of `chunk` envs (the last one shorter), chunk `k`
    /// paired with `scratch[k]`.
    pub fn chunks<'a>(
        &'a mut self,
        chunk: usize,
        scratch: &'a mut [TaskScratch],
    ) -> Vec<ChunkMut<'a>> {
        let (c, sd, od) = (chunk, self.state_dim, self.obs_dim);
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
            .zip(scratch.iter_mut());
        iter.enumerate()
            .map(
                |(k, ((((((((((st, ep), rng), ob), rw), te), tr), el), ac), fi), sc))| ChunkMut {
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
                },
            )
            .collect()
    }
}
