//! `replay.html`: one self-contained page (three.js inlined, no network) replaying every
//! episode of the eval in 3D. The frames of each episode are embedded as a base64
//! little-endian `Float32Array`, `8 + 7 n` floats per frame: `t` [s], payload position
//! [m, world] and attitude quaternion `w x y z` (body → world), then per quad position and
//! attitude. The page's script is `assets/replay/replay.js`; three.js is the subset bundled by
//! `scripts/vendor-three.sh` (`assets/replay/three.bundle.min.js`, MIT, licence beside it).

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

/// Floats per frame for `n` quads.
pub fn stride(n: usize) -> usize {
    8 + 7 * n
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
    stride: usize,
    link_lengths: &'a [f64],
    arm_length: f64,
    payload_radius: f64,
    arena: [[f64; 3]; 2],
    goal: Option<[f64; 3]>,
    gates: Vec<GateOut>,
    episodes: Vec<EpisodeOut>,
}

/// The frames of `trace` as `f32`s (see the module doc for the layout).
pub fn frames(trace: &EpisodeTrace) -> Vec<f32> {
    let mut v = Vec::new();
    for s in &trace.samples {
        let p = s.payload.position;
        let q = s.payload.attitude;
        v.extend([s.time, p.x, p.y, p.z, q.w, q.x, q.y, q.z].map(|x| x as f32));
        for quad in &s.quads {
            let (p, q) = (quad.position, quad.attitude);
            v.extend([p.x, p.y, p.z, q.w, q.x, q.y, q.z].map(|x| x as f32));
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
    let episodes = order
        .iter()
        .map(|(e, label)| {
            let tr = &rec.episodes[*e];
            let bytes: Vec<u8> = frames(tr).iter().flat_map(|x| x.to_le_bytes()).collect();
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
        stride: stride(sc.n()),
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

    #[test]
    fn fill_replaces_markers_of_the_template_only() {
        let t = "a X b Y c X";
        assert_eq!(fill(t, &[("X", "Y"), ("Y", "[y]")]), "a Y b [y] c Y");
    }

    #[test]
    fn the_inlined_scripts_cannot_end_their_script_element() {
        for s in [THREE, APP] {
            assert!(!s.contains("</script") && !s.contains("<!--"));
        }
        assert!(!TEMPLATE.contains("src=\"http") && !TEMPLATE.contains("src='http"));
    }
}
