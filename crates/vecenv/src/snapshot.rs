//! [`EnvSnapshot`]: one env's whole simulation, copied out of a [`VecEnv`] and put back into
//! any env of the same task.

use slung_tasks::EpisodeState;

use crate::{EnvError, VecEnv};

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

impl VecEnv {
    /// A copy of env `i`'s simulation (see [`EnvSnapshot`]). Refused for an index out of range.
    pub fn snapshot(&self, i: usize) -> Result<EnvSnapshot, EnvError> {
        self.check_index(i)?;
        Ok(EnvSnapshot {
            task: self.task.name().to_string(),
            state: self.state(i).to_vec(),
            episode: self.buffers.episodes[i],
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
        let b = &mut self.buffers;
        b.states[i * sd..(i + 1) * sd].copy_from_slice(&snap.state);
        b.episodes[i] = snap.episode;
        self.task.observe(
            &b.states[i * sd..(i + 1) * sd],
            &b.episodes[i],
            &mut b.obs[i * od..(i + 1) * od],
        );
        b.rewards[i] = 0.0;
        b.terminated[i] = 0;
        b.truncated[i] = 0;
        b.episode_len[i] = snap.episode.steps;
        b.active[i] = true;
        b.finished[i] = None;
        Ok(())
    }
}
