//! Helpers shared by the race test files.
#![allow(dead_code)] // each test file uses its own subset

use glam::DVec3;
use slung_dynamics::State;
use slung_tasks::race::Track;
use slung_tasks::{EpisodeState, StepOutcome, Task};

/// The built-in Split-S track.
pub fn split_s() -> Track {
    Track::resolve("split_s").unwrap()
}

/// One control step of `task` from the payload at `p` [m, world] in the hover configuration,
/// moving +x at `vx` [m/s], with rate commands 0 and about hover thrust. Returns the state
/// after the step, the episode and the outcome.
pub fn coast(
    task: &Task,
    p: DVec3,
    vx: f64,
    training: bool,
) -> (Vec<f64>, EpisodeState, StepOutcome) {
    let mut hover = State::hover(task.model(), p.to_array());
    hover
        .view_mut()
        .set_payload_velocity(DVec3::new(vx, 0.0, 0.0));
    let mut s = hover.as_slice().to_vec();
    let mut ep = EpisodeState {
        max_steps: 100,
        training,
        ..EpisodeState::default()
    };
    let out = task.step(
        &mut s,
        &mut ep,
        &[0.0, 0.0, 0.0, -0.26],
        &mut task.scratch(),
    );
    (s, ep, out)
}
