//! The trajectory CSV of one recorded episode: one row per control step (and the final state),
//! a header naming each column with its unit and frame in brackets, e.g.
//! `payload_position_x [m; world]`. No field is quoted (names and values hold no comma).
//!
//! Columns, in order: `time [s]`; payload position, velocity (world), attitude quaternion
//! `w x y z` (payload body → world) and body rates (payload body); race `next_gate` and
//! `gates_passed`; then for each quad `i` (0-based, `quad{i}_…`): position and velocity
//! (world), attitude quaternion (quad body → world), actual body rates (quad body), the raw
//! action `[rx ry rz thrust]` (policy output, nominally in [−1, 1]), the commanded body rates
//! (quad body) and collective thrust it maps to, the collective thrust applied after the rate
//! controller and the motor limits, that thrust's limit, and the link tension (positive pulls,
//! negative pushes). Values are rounded to their quantity's resolution ([`Quantity`]: time to
//! 1 µs, positions to 0.1 mm, velocities to 0.1 mm/s, quaternions to 1e-5, body rates to
//! 1e-4 rad/s, actions to 1e-5, forces to 1 mN), fixed point without trailing zeros.

use super::precision::{write_rounded, Quantity};
use super::record::{EpisodeTrace, Scene};

/// The header fields, in column order, for `n` quads.
pub fn header(n: usize) -> Vec<String> {
    columns(n).into_iter().map(|(name, _)| name).collect()
}

/// The quantity of each column, in column order, for `n` quads (what it is rounded to).
pub fn quantities(n: usize) -> Vec<Quantity> {
    columns(n).into_iter().map(|(_, q)| q).collect()
}

/// Each column's header field and quantity, in column order, for `n` quads.
fn columns(n: usize) -> Vec<(String, Quantity)> {
    let h = names(n);
    let mut q = vec![Quantity::Time];
    let body = |q: &mut Vec<Quantity>| {
        q.extend([Quantity::Length; 3]);
        q.extend([Quantity::Velocity; 3]);
        q.extend([Quantity::Quaternion; 4]);
        q.extend([Quantity::BodyRate; 3]);
    };
    body(&mut q);
    q.extend([Quantity::Count; 2]);
    for _ in 0..n {
        body(&mut q);
        q.extend([Quantity::Action; 4]);
        q.extend([Quantity::BodyRate; 3]);
        q.extend([Quantity::Force; 4]);
    }
    debug_assert_eq!(h.len(), q.len());
    h.into_iter().zip(q).collect()
}

/// The header fields alone, in column order, for `n` quads.
fn names(n: usize) -> Vec<String> {
    let mut h = vec!["time [s]".to_string()];
    let xyz = ["x", "y", "z"];
    let wxyz = ["w", "x", "y", "z"];
    for (what, unit) in [("position", "m; world"), ("velocity", "m/s; world")] {
        h.extend(xyz.iter().map(|a| format!("payload_{what}_{a} [{unit}]")));
    }
    h.extend(
        wxyz.iter()
            .map(|a| format!("payload_attitude_{a} [1; payload body to world]")),
    );
    h.extend(
        xyz.iter()
            .map(|a| format!("payload_body_rate_{a} [rad/s; payload body]")),
    );
    h.push("next_gate [index]".into());
    h.push("gates_passed [count]".into());
    for i in 0..n {
        let q = format!("quad{i}");
        for (what, unit) in [("position", "m; world"), ("velocity", "m/s; world")] {
            h.extend(xyz.iter().map(|a| format!("{q}_{what}_{a} [{unit}]")));
        }
        h.extend(
            wxyz.iter()
                .map(|a| format!("{q}_attitude_{a} [1; quad body to world]")),
        );
        h.extend(
            xyz.iter()
                .map(|a| format!("{q}_body_rate_{a} [rad/s; quad body]")),
        );
        h.extend(
            ["rx", "ry", "rz", "thrust"]
                .iter()
                .map(|a| format!("{q}_action_{a} [1; policy output]")),
        );
        h.extend(
            xyz.iter()
                .map(|a| format!("{q}_commanded_body_rate_{a} [rad/s; quad body]")),
        );
        h.push(format!("{q}_commanded_thrust [N; quad body z]"));
        h.push(format!("{q}_thrust [N; quad body z]"));
        h.push(format!("{q}_thrust_limit [N]"));
        h.push(format!("{q}_link_tension [N; + pulls - pushes]"));
    }
    h
}

/// The CSV text of one episode.
pub fn trajectory_csv(scene: &Scene, trace: &EpisodeTrace) -> String {
    let n = scene.n();
    let quantities = quantities(n);
    let mut out = header(n).join(",");
    out.push('\n');
    let mut row: Vec<f64> = Vec::with_capacity(16 + 24 * n);
    for s in &trace.samples {
        row.clear();
        row.push(s.time);
        let p = &s.payload;
        row.extend(p.position.to_array());
        row.extend(p.velocity.to_array());
        row.extend(wxyz(p.attitude));
        row.extend(p.body_rate.to_array());
        row.push(f64::from(s.next_gate));
        row.push(f64::from(s.gates_passed));
        for q in &s.quads {
            row.extend(q.position.to_array());
            row.extend(q.velocity.to_array());
            row.extend(wxyz(q.attitude));
            row.extend(q.body_rate.to_array());
            row.extend(q.action.map(f64::from));
            row.extend(q.commanded_body_rate.to_array());
            row.push(q.commanded_thrust);
            row.push(q.thrust);
            row.push(scene.thrust_limit);
            row.push(q.tension);
        }
        debug_assert_eq!(row.len(), quantities.len());
        for (k, (&v, &q)) in row.iter().zip(&quantities).enumerate() {
            if k > 0 {
                out.push(',');
            }
            write_rounded(&mut out, v, q);
        }
        out.push('\n');
    }
    out
}

/// Quaternion as `[w, x, y, z]`.
fn wxyz(q: glam::DQuat) -> [f64; 4] {
    [q.w, q.x, q.y, q.z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_units_and_has_no_commas_inside_fields() {
        let h = header(3);
        assert_eq!(h.len(), 16 + 24 * 3);
        assert!(h.iter().all(|f| f.contains('[') && !f.contains(',')));
        assert_eq!(h[0], "time [s]");
        assert!(h.contains(&"quad2_thrust [N; quad body z]".to_string()));
        let mut sorted = h.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), h.len(), "column names are unique");
    }

    #[test]
    fn each_column_is_rounded_as_its_unit_says() {
        let (h, q) = (header(2), quantities(2));
        assert_eq!(h.len(), q.len());
        for (name, q) in h.iter().zip(&q) {
            let want = if name.starts_with("time") {
                Quantity::Time
            } else if name.contains("[m;") {
                Quantity::Length
            } else if name.contains("[m/s;") {
                Quantity::Velocity
            } else if name.contains("attitude") {
                Quantity::Quaternion
            } else if name.contains("[rad/s;") {
                Quantity::BodyRate
            } else if name.contains("policy output") {
                Quantity::Action
            } else if name.contains("[N") {
                Quantity::Force
            } else {
                Quantity::Count
            };
            assert_eq!(*q, want, "{name}");
        }
    }
}
