//! `replay.html`: one self-contained page (three.js inlined, no network) replaying every
//! episode of the eval in 3D. The frames of each episode are embedded as base64 little-endian
//! 16-bit integers, `7 (n + 1)` a frame (frame `k` is the sample at `t_k = k · dt`): the
//! payload's position and attitude quaternion `w x y z` (body → world), then each quad's.
//! Positions are counts of [`PositionGrid::step`] from the arena's centre (under 1 mm for the
//! shipped arenas), quaternion components counts of `1 / 32767`; the page turns them back into
//! metres and unit quaternions. The page's script is `assets/replay/replay.js`; three.js is
//! the subset bundled by `scripts/vendor-three.sh` (`assets/replay/three.bundle.min.js`, MIT,
//! licence beside it).

use base64::Engine;
use serde::Serialize;

use super::record::{EpisodeTrace, Recording};

const TEMPLATE: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/replay/replay.html"
));
const THREE: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/replay/three.bundle.min.js"
));
const APP: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/replay/replay.js"
));

/// Radius the payload is drawn with [m] (the model's payload is a point mass with inertia; this
/// is only its marker).
const PAYLOAD_RADIUS_M: f64 = 0.12;

/// A quaternion component `c` [1] is stored as `round(c · QUATERNION_SCALE)`.
pub const QUATERNION_SCALE: f64 = 32767.0;

/// 16-bit values per frame for `n` quads: position (3) and attitude (4) of the payload and of
/// each quad.
pub fn values_per_frame(n: usize) -> usize {
    7 * (n + 1)
}

/// The grid the page's positions lie on: a position `p` [m, world] is stored as the 16-bit
/// counts `round((p − origin) / step)`, clamped to the 16-bit range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionGrid {
    /// The arena's centre [m, world].
    pub origin: [f64; 3],
    /// Grid spacing [m]: the arena's largest half-extent / 16383, so positions up to twice
    /// the arena's half-extent from its centre are stored unclamped (0.73 mm for race3's
    /// 24 m × 22 m × 8 m arena). An episode ends when the payload leaves the arena, so only
    /// the quads of a final sample can lie beyond it, by at most a link length.
    pub step: f64,
}

impl PositionGrid {
    /// The grid of the arena with corners `arena` [m, world].
    pub fn of(arena: [[f64; 3]; 2]) -> Self {
        let half = (0..3)
            .map(|k| (arena[1][k] - arena[0][k]) / 2.0)
            .fold(0.0, f64::max);
        Self {
            origin: std::array::from_fn(|k| (arena[0][k] + arena[1][k]) / 2.0),
            step: (half / 16383.0).max(1e-6),
        }
    }

    /// The counts `p` [m, world] is stored as.
    pub fn encode(&self, p: glam::DVec3) -> [i16; 3] {
        std::array::from_fn(|k| counts((p[k] - self.origin[k]) / self.step))
    }
}

/// `x` rounded to the nearest 16-bit integer, clamped to the range (NaN stores 0).
fn counts(x: f64) -> i16 {
    x.round().clamp(-32767.0, 32767.0) as i16
}

#[derive(Serialize)]
struct GateOut {
    centre: [f64; 3],
    normal: [f64; 3],
    across: [f64; 3],
    up: [f64; 3],
    half: [f64; 2],
    frame: f64,
}

#[derive(Serialize)]
struct EpisodeOut {
    episode: usize,
    label: String,
    gate_passages: usize,
    data: String,
}

#[derive(Serialize)]
struct DataOut<'a> {
    task: &'a str,
    track: Option<&'a str>,
    dt: f64,
    n: usize,
    values_per_frame: usize,
    position_origin: [f64; 3],
    position_step: f64,
    quaternion_scale: f64,
    link_lengths: &'a [f64],
    arm_length: f64,
    payload_radius: f64,
    arena: [[f64; 3]; 2],
    goal: Option<[f64; 3]>,
    gates: Vec<GateOut>,
    episodes: Vec<EpisodeOut>,
}

/// The frames of `trace` as 16-bit values on `grid` (see the module doc for the layout).
pub fn frames(trace: &EpisodeTrace, grid: &PositionGrid) -> Vec<i16> {
    let mut v = Vec::new();
    let mut body = |p: glam::DVec3, q: glam::DQuat| {
        v.extend(grid.encode(p));
        v.extend([q.w, q.x, q.y, q.z].map(|c| counts(c * QUATERNION_SCALE)));
    };
    for s in &trace.samples {
        body(s.payload.position, s.payload.attitude);
        for quad in &s.quads {
            body(quad.position, quad.attitude);
        }
    }
    v
}

/// Replaces each marker of `template` (in the template only, never inside inserted text).
fn fill(template: &str, pairs: &[(&str, &str)]) -> String {
    let mut out =
        String::with_capacity(template.len() + pairs.iter().map(|p| p.1.len()).sum::<usize>());
    let mut rest = template;
    loop {
        let next = pairs
            .iter()
            .filter_map(|(m, v)| rest.find(m).map(|i| (i, *m, *v)))
            .min_by_key(|x| x.0);
        match next {
            Some((i, m, v)) => {
                out.push_str(&rest[..i]);
                out.push_str(v);
                rest = &rest[i + m.len()..];
            }
            None => {
                out.push_str(rest);
                return out;
            }
        }
    }
}

/// Text safe inside HTML element content.
pub fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The replay page of `rec`, its episodes in the order of `order` with their labels (the
/// first is shown when the page opens).
pub fn replay_html(rec: &Recording, order: &[(usize, String)]) -> String {
    let sc = &rec.scene;
    let b64 = base64::engine::general_purpose::STANDARD;
    let grid = PositionGrid::of(sc.arena);
    let episodes = order
        .iter()
        .map(|(e, label)| {
            let tr = &rec.episodes[*e];
            let bytes: Vec<u8> = frames(tr, &grid)
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect();
            EpisodeOut {
                episode: tr.episode,
                label: label.clone(),
                gate_passages: tr.passages.len(),
                data: b64.encode(bytes),
            }
        })
        .collect();
    let data = DataOut {
        task: &sc.task,
        track: sc.track.as_deref(),
        dt: sc.dt,
        n: sc.n(),
        values_per_frame: values_per_frame(sc.n()),
        position_origin: grid.origin,
        position_step: grid.step,
        quaternion_scale: QUATERNION_SCALE,
        link_lengths: &sc.link_lengths,
        arm_length: sc.arm_length,
        payload_radius: PAYLOAD_RADIUS_M,
        arena: sc.arena,
        goal: sc.goal.map(|g| g.to_array()),
        gates: sc
            .gates
            .iter()
            .map(|g| GateOut {
                centre: g.centre.to_array(),
                normal: g.normal.to_array(),
                across: g.across.to_array(),
                up: g.up.to_array(),
                half: g.half,
                frame: g.frame,
            })
            .collect(),
        episodes,
    };
    // `<` never appears raw inside the data script, so it cannot close it.
    let json = serde_json::to_string(&data)
        .expect("the replay data serializes")
        .replace('<', "\\u003c");
    let title = html_escape(&match &sc.track {
        Some(t) => format!("{} on {t}", sc.task),
        None => sc.task.clone(),
    });
    fill(
        TEMPLATE,
        &[
            ("SLUNG_TITLE", &title),
            ("SLUNG_DATA", &json),
            ("SLUNG_THREE", THREE),
            ("SLUNG_APP", APP),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The position [m, world] the page decodes from the counts `c` (as `replay.js` does).
    fn decode(g: &PositionGrid, c: [i16; 3]) -> glam::DVec3 {
        glam::DVec3::from_array(std::array::from_fn(|k| {
            g.origin[k] + g.step * f64::from(c[k])
        }))
    }

    #[test]
    fn fill_replaces_markers_of_the_template_only() {
        let t = "a X b Y c X";
        assert_eq!(fill(t, &[("X", "Y"), ("Y", "[y]")]), "a Y b [y] c Y");
    }

    #[test]
    fn positions_on_the_grid_are_within_half_a_step_and_clamped_far_out() {
        let arena = [[-10.0, -10.0, 0.0], [14.0, 12.0, 8.0]];
        let g = PositionGrid::of(arena);
        assert_eq!(g.origin, [2.0, 1.0, 4.0]);
        assert!((g.step - 12.0 / 16383.0).abs() < 1e-15 && g.step < 1e-3);
        for k in 0..500 {
            let f = k as f64 * 0.37;
            // Inside the arena and up to one half-extent beyond it on every side.
            let p = glam::DVec3::new(
                2.0 + 24.0 * f.sin(),
                1.0 + 22.0 * f.cos(),
                4.0 + 8.0 * (2.0 * f).sin(),
            );
            let back = decode(&g, g.encode(p));
            assert!(
                (back - p).abs().max_element() <= 0.5 * g.step * (1.0 + 1e-9),
                "{p} → {back}"
            );
        }
        let far = decode(&g, g.encode(glam::DVec3::new(1e3, -1e3, 4.0)));
        assert_eq!(far.x, 2.0 + 32767.0 * g.step);
        assert_eq!(far.y, 1.0 - 32767.0 * g.step);
    }

    #[test]
    fn a_frame_holds_each_body_once_with_quaternions_scaled() {
        use super::super::record::{PayloadSample, QuadSample, Sample};
        use glam::{DQuat, DVec3};
        let q = DQuat::from_rotation_z(0.5);
        let quad = QuadSample {
            position: DVec3::new(1.0, 2.0, 3.0),
            velocity: DVec3::ZERO,
            attitude: q,
            body_rate: DVec3::ZERO,
            action: [0.0; 4],
            commanded_body_rate: DVec3::ZERO,
            commanded_thrust: 0.0,
            thrust: 0.0,
            tension: 0.0,
        };
        let sample = Sample {
            time: 0.0,
            payload: PayloadSample {
                position: DVec3::new(2.0, 1.0, 4.0),
                velocity: DVec3::ZERO,
                attitude: DQuat::IDENTITY,
                body_rate: DVec3::ZERO,
            },
            quads: vec![quad; 2],
            next_gate: 0,
            gates_passed: 0,
        };
        let trace = EpisodeTrace {
            episode: 0,
            samples: vec![sample.clone(), sample],
            passages: Vec::new(),
        };
        let g = PositionGrid::of([[-10.0, -10.0, 0.0], [14.0, 12.0, 8.0]]);
        let v = frames(&trace, &g);
        assert_eq!(v.len(), 2 * values_per_frame(2));
        // The payload sits at the arena's centre with the identity attitude.
        assert_eq!(&v[..7], &[0, 0, 0, 32767, 0, 0, 0]);
        assert_eq!(&v[7..10], &g.encode(quad.position));
        let stored = [v[10], v[11], v[12], v[13]].map(|c| f64::from(c) / QUATERNION_SCALE);
        for (s, c) in stored.iter().zip([q.w, q.x, q.y, q.z]) {
            assert!((s - c).abs() <= 0.5 / QUATERNION_SCALE);
        }
        assert_eq!(&v[14..21], &v[7..14]);
    }

    #[test]
    fn the_inlined_scripts_cannot_end_their_script_element() {
        for s in [THREE, APP] {
            assert!(!s.contains("</script") && !s.contains("<!--"));
        }
        assert!(!TEMPLATE.contains("src=\"http") && !TEMPLATE.contains("src='http"));
    }
}
