//! [`VecEnv::reset`] and [`VecEnv::step`]: the chunked rayon loop over the envs, auto-reset,
//! then the sequential, env-ordered updates of the start strategies and the episode log.

use rayon::prelude::*;

use crate::buffers::ChunkMut;
use crate::log::Finished;
use crate::{EnvError, VecEnv};

impl VecEnv {
    /// Resets every env with fresh draws (the task's start distribution of `cfg.mode`, without
    /// the training-start strategies) and clears all flags.
    pub fn reset(&mut self) {
        let Self {
            task,
            cfg,
            chunk,
            pool,
            buffers,
            scratch,
            ..
        } = self;
        let (task, mode) = (&*task, cfg.mode);
        let (sd, od) = (buffers.state_dim, buffers.obs_dim);
        let chunks = buffers.chunks(*chunk, scratch);
        pool.install(|| {
            chunks.into_par_iter().for_each(|ch: ChunkMut<'_>| {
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
    /// finished envs are reset (when `auto_reset`, with the training-start strategies of this
    /// step) and their observation is the new episode's first one. Refused, with nothing
    /// stepped, when `actions` has the wrong length.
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
        let Self {
            task,
            cfg,
            chunk,
            pool,
            buffers,
            scratch,
            log,
            starts,
        } = self;
        let (task, mode, auto) = (&*task, cfg.mode, cfg.auto_reset);
        let (sd, od) = (buffers.state_dim, buffers.obs_dim);
        let ctx = starts.context();
        let chunks = buffers.chunks(*chunk, scratch);
        pool.install(|| {
            chunks.into_par_iter().for_each(|ch: ChunkMut<'_>| {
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
                        ch.finished[j] = Some(Finished::new(ep, out.termination, out.truncated));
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
        // Sequential, in env order: deterministic whatever the thread count.
        starts.record(buffers);
        log.record_step(&buffers.finished);
        Ok(())
    }
}
