//! The series the per-episode figures plot, taken from a trace once, so the figures and the
//! JSON sidecar (`figures.json` beside them) hold the very same numbers.

use serde::Serialize;

use super::super::record::{EpisodeTrace, GatePassage, Scene};

/// What the per-episode figures plot, per control step (the trace's samples).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeSeries {
    /// Episode id (as in the summary's `per_episode`).
    pub episode: usize,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Payload speed |v0| [m/s].
    pub payload_speed_mps: Vec<f64>,
    /// Gate passages (race; empty for hover).
    pub gate_passages: Vec<GatePassage>,
    /// Applied collective thrust per quad [N] (`thrust_n[i][k]`: quad i, sample k).
    pub thrust_n: Vec<Vec<f64>>,
    /// Collective thrust limit of one quad [N] (the model's 4 motors at their limit).
    pub thrust_limit_n: f64,
    /// Commanded body-rate limits about body x, y, z [rad/s].
    pub max_body_rate_radps: [f64; 3],
    /// Commanded body rates per quad [rad/s, quad body] (`[i][k] = [x, y, z]`).
    pub commanded_body_rate_radps: Vec<Vec<[f64; 3]>>,
    /// Actual body rates per quad [rad/s, quad body].
    pub body_rate_radps: Vec<Vec<[f64; 3]>>,
    /// Link tension per link [N] (positive pulls, negative pushes).
    pub link_tension_n: Vec<Vec<f64>>,
    /// Hover: payload distance to the goal [m]; `None` for race.
    pub goal_distance_m: Option<Vec<f64>>,
}

impl EpisodeSeries {
    /// The series of `trace`.
    pub fn of(scene: &Scene, trace: &EpisodeTrace) -> Self {
        let n = scene.n();
        let per_quad = |f: &dyn Fn(&super::super::record::QuadSample) -> f64| -> Vec<Vec<f64>> {
            (0..n)
                .map(|i| trace.samples.iter().map(|s| f(&s.quads[i])).collect())
                .collect()
        };
        let per_quad3 = |commanded: bool| -> Vec<Vec<[f64; 3]>> {
            (0..n)
                .map(|i| {
                    trace
                        .samples
                        .iter()
                        .map(|s| {
                            let q = &s.quads[i];
                            if commanded {
                                q.commanded_body_rate.to_array()
                            } else {
                                q.body_rate.to_array()
                            }
                        })
                        .collect()
                })
                .collect()
        };
        Self {
            episode: trace.episode,
            time_s: trace.samples.iter().map(|s| s.time).collect(),
            payload_speed_mps: trace
                .samples
                .iter()
                .map(|s| s.payload.velocity.length())
                .collect(),
            gate_passages: trace.passages.clone(),
            thrust_n: per_quad(&|q| q.thrust),
            thrust_limit_n: scene.thrust_limit,
            max_body_rate_radps: scene.max_body_rate.to_array(),
            commanded_body_rate_radps: per_quad3(true),
            body_rate_radps: per_quad3(false),
            link_tension_n: per_quad(&|q| q.tension),
            goal_distance_m: scene.goal.map(|g| {
                trace
                    .samples
                    .iter()
                    .map(|s| (s.payload.position - g).length())
                    .collect()
            }),
        }
    }

    /// Payload speed [m/s] at time `t` [s], linearly interpolated between samples (for marking
    /// gate passages on the speed curve).
    pub fn speed_at(&self, t: f64) -> f64 {
        let k = self.time_s.partition_point(|&s| s < t);
        if k == 0 {
            return self.payload_speed_mps.first().copied().unwrap_or(0.0);
        }
        if k >= self.time_s.len() {
            return self.payload_speed_mps.last().copied().unwrap_or(0.0);
        }
        let (t0, t1) = (self.time_s[k - 1], self.time_s[k]);
        let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        self.payload_speed_mps[k - 1]
            + f * (self.payload_speed_mps[k] - self.payload_speed_mps[k - 1])
    }
}
