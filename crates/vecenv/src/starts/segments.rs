//! Distributed initialization: training restarts from states saved along the track.

use slung_tasks::{SavedStates, Task, Termination};

use crate::buffers::Buffers;

/// Valid states saved per track segment (the segment of a state is its episode's next gate),
/// a ring buffer of `cap` states each, and the segment of the latest crash. After each step it
/// is updated sequentially in env order ([`SegmentPool::record`]); while envs step it is
/// read-only. A training reset that does not start from the start pose (probability
/// `1 − start_fraction`) copies a uniformly drawn saved state of the latest crash's segment.
#[derive(Debug, Clone, Default)]
pub(crate) struct SegmentPool {
    /// States kept per segment (`states_per_segment`).
    cap: usize,
    /// Save an env's state every this many control steps of its episode (`save_every`).
    every: u32,
    /// Per segment, up to `cap` flat states back to back.
    states: Vec<Vec<f64>>,
    /// Per segment, states pushed so far (the ring's write position modulo `cap`).
    pushes: Vec<usize>,
    /// Next gate of the latest episode that ended in a crash.
    crash_segment: Option<u32>,
}

impl SegmentPool {
    /// The pool of a race task with `[task.race.distributed_init]` on; `None` otherwise.
    pub fn new(task: &Task) -> Option<Self> {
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

    /// After a step, in env order: an env whose episode ended in a crash marks its segment
    /// as the crash segment; an active env that did not finish and is at a positive multiple
    /// of `every` steps into its episode saves its state in its segment.
    pub fn record(&mut self, b: &Buffers) {
        for e in 0..b.len() {
            match &b.finished[e] {
                Some(f) => {
                    if matches!(f.termination, Some(Termination::Crash(_))) {
                        self.crash_segment = Some(f.episode.race.next_gate);
                    }
                }
                None => {
                    let ep = &b.episodes[e];
                    if b.active[e] && ep.steps > 0 && ep.steps % self.every == 0 {
                        self.push(ep.race.next_gate as usize, b.state(e));
                    }
                }
            }
        }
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

    /// The saved states of the latest crash's segment and that segment, once it has any.
    pub fn saved(&self) -> Option<SavedStates<'_>> {
        let seg = self.crash_segment?;
        let buf = &self.states[seg as usize];
        (!buf.is_empty()).then_some(SavedStates {
            states: buf.as_slice(),
            segment: seg,
        })
    }
}
