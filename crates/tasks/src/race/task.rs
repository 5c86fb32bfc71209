//! The validated race task: its parameters, the resolved track and the reference index, with
//! the reset, observation and reward that [`crate::Task`] dispatches to.

use glam::DVec3;
use slung_dynamics::{Model, StateRef};

use crate::episode::{EpisodeState, ResetContext, ResetMode};
use crate::race::{
    contacts, observe, safety, start, Disturbance, RaceConfig, RaceReward, RaceTaskConfig,
    ReferenceIndex, StepProgress, Track,
};
use crate::Rng;

/// A race task's own part, validated: shared read-only by all envs.
#[derive(Debug, Clone)]
pub struct RaceTask {
    /// `[task.race]`, with the track stored inline.
    pub config: RaceConfig,
    /// The race terms of `[reward]`.
    pub reward: RaceReward,
    /// The track.
    pub track: Track,
    /// The reference line prepared for queries, when `[task.race.reference]` is given.
    pub reference: Option<ReferenceIndex>,
    term_names: Vec<&'static str>,
}

impl RaceTask {
    /// Builds the task from a validated config and its resolved track.
    pub fn new(cfg: &RaceTaskConfig, track: Track) -> Self {
        let mut term_names = vec!["progress"];
        if cfg.race.reference.is_some() {
            term_names.push("reference_excess");
        }
        if cfg.reward.gate_safety > 0.0 {
            term_names.push("gate_safety");
        }
        Self {
            config: cfg.race.clone(),
            reward: cfg.reward,
            reference: cfg.race.reference.as_ref().map(ReferenceIndex::new),
            track,
            term_names,
        }
    }

    /// Names of the shaped reward terms logged per episode: `progress` [m], then
    /// `reference_excess` [m] with a reference line and `gate_safety` [1] when its weight is on.
    pub fn term_names(&self) -> &[&'static str] {
        &self.term_names
    }

    /// The gate-safety violation at payload position `p` [m, world]: of the gate ahead, plus
    /// of the gate passed last once one was ([`safety::violation`]).
    pub fn gate_safety_violation(&self, ep: &EpisodeState, p: DVec3) -> f64 {
        let (r, gates) = (&self.reward, &self.track.gates);
        let next = ep.race.next_gate as usize;
        let at = |k: usize| {
            safety::violation(
                &gates[k],
                p,
                r.gate_safety_margin_m,
                r.gate_safety_distance_m,
            )
        };
        let mut v = at(next);
        if ep.race.gates_passed > 0 {
            v += at((next + gates.len() - 1) % gates.len());
        }
        v
    }

    /// Draws a start state: a demonstration start (training, with the context's fraction), a
    /// saved state of the context's segment (training, distributed init) or the nominal start;
    /// then the start disturbance, plus the curriculum's in training.
    pub fn reset(
        &self,
        model: &Model,
        mode: ResetMode,
        rng: &mut Rng,
        state: &mut [f64],
        ep: &mut EpisodeState,
        ctx: &ResetContext<'_>,
    ) {
        let (rc, track) = (&self.config, &self.track);
        let base = Disturbance {
            position_m: rc.start.position_m,
            velocity_mps: rc.start.velocity_mps,
            angle_deg: rc.start.angle_deg,
        };
        let mut d = base;
        if mode == ResetMode::Train && rc.curriculum.enabled {
            let c = &rc.curriculum;
            let level = ctx.curriculum_level.clamp(0.0, 1.0);
            d = d.plus(Disturbance {
                position_m: level * c.position_m,
                velocity_mps: level * c.velocity_mps,
                angle_deg: level * c.angle_deg,
            });
        }
        if let Some(demos) = ctx
            .demo
            .filter(|d| d.starts.len() + d.states.len() > 0 && d.fraction > 0.0)
        {
            if mode == ResetMode::Train && rng.unit() < demos.fraction {
                let k = rng.below(demos.starts.len() + demos.states.len());
                let next = match demos.starts.get(k) {
                    Some(demo) => {
                        start::demo_start(&rc.start, track, model, demo, state);
                        demo.next_gate
                    }
                    None => {
                        let demo = &demos.states[k - demos.starts.len()];
                        state.copy_from_slice(&demo.state);
                        demo.next_gate
                    }
                };
                ep.race.next_gate = next % track.len() as u32;
                ep.race.from_start = false;
                start::disturb(model, d, rng, state);
                return;
            }
        }
        let sd = model.layout().len();
        let use_saved = mode == ResetMode::Train
            && rc.distributed_init.enabled
            && rng.unit() >= rc.distributed_init.start_fraction;
        match ctx.saved.filter(|s| use_saved && s.states.len() >= sd) {
            Some(saved) => {
                let k = rng.below(saved.states.len() / sd);
                state.copy_from_slice(&saved.states[k * sd..(k + 1) * sd]);
                ep.race.next_gate = saved.segment % track.len() as u32;
                ep.race.from_start = false;
            }
            None => start::nominal_start(&rc.start, track, model, state),
        }
        start::disturb(model, d, rng, state);
    }

    /// Writes the race observation (see [`crate::race::observe`]).
    pub fn observe(&self, model: &Model, s: &StateRef<'_>, ep: &EpisodeState, out: &mut [f32]) {
        observe::observe(
            &self.track,
            model,
            s,
            ep.race.next_gate as usize,
            self.config.observe_gates,
            out,
        );
    }

    /// The reward of a step that ended in `s` without a crash, from what its substeps
    /// accumulated in `acc`; counts quad–gate contacts (quad paths `quads_before` →
    /// `quads_after`, the latter written here) and proximity events, and adds the unweighted
    /// terms to `ep.terms`.
    pub fn reward(
        &self,
        model: &Model,
        s: &StateRef<'_>,
        acc: &StepProgress,
        ep: &mut EpisodeState,
        quads_before: &[DVec3],
        quads_after: &mut [DVec3],
    ) -> f64 {
        let n = model.n();
        for (i, q) in quads_after.iter_mut().enumerate().take(n) {
            *q = s.quad_position(model, i);
        }
        ep.race.quad_gate_contacts +=
            contacts::quad_gate_contacts(&self.track, quads_before, quads_after);
        if contacts::quads_too_close(model, s, self.config.proximity_m) {
            ep.race.proximity_events += 1;
        }
        ep.terms.add(0, acc.progress);
        let rates = (0..n)
            .map(|i| s.quad_angular_velocity(i).length())
            .sum::<f64>()
            / n as f64;
        let off_line = match (&self.config.reference, &self.reference) {
            (Some(rf), Some(index)) => {
                let excess = index.excess(s.payload_position());
                ep.terms.add(1, excess);
                rf.weight * excess
            }
            _ => 0.0,
        };
        let unsafe_gate = if self.reward.gate_safety > 0.0 {
            let v = self.gate_safety_violation(ep, s.payload_position());
            ep.terms.add(self.term_names.len() - 1, v);
            self.reward.gate_safety * v
        } else {
            0.0
        };
        self.reward.progress * acc.progress + acc.bonus
            - self.reward.body_rate_penalty * rates
            - off_line
            - unsafe_gate
    }
}
