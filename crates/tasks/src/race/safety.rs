//! The gate-safety term (seed §4.2: "a safety margin in how close … the payload gets to the
//! edges of the gate"): a penalty on the payload coming nearer than a margin to a gate's frame
//! while it is at or near the gate's plane.
//!
//! For a gate and the payload at gate-frame coordinates `(x, y, z)` ([`crate::race::Gate::local`]),
//! with `e` its margin to the opening's border in the plane ([`crate::race::Gate::edge_margin`]),
//! `m = gate_safety_margin_m` and `d = gate_safety_distance_m`:
//!
//! ```text
//! violation = (1 − |x|/d) · clamp((m − e)/m, 0, 1)²     when |x| < d and the payload is
//!                                                        within the frame's outline grown by m
//! violation = 0                                          otherwise
//! ```
//!
//! It is 0 for a payload that keeps `m` from the frame (wherever it flies inside that), grows
//! quadratically as the margin is used up, is 1 at the frame edge on the plane, and fades out
//! linearly within `d` of the plane on either side. "Within the outline" (`|y| ≤ half_w + frame
//! + m` and `|z| ≤ half_h + frame + m`) keeps a payload flying past a gate, well beside it, free
//! of charge. A step's term sums the violation of the gate ahead and of the gate passed last, at
//! the step's end; the reward subtracts `gate_safety ·` that sum.

use glam::DVec3;

use crate::race::Gate;

/// The gate-safety violation [1] of the payload at `p` [m, world] against `gate`, with margin
/// `margin` [m] (> 0) and reach `distance` [m] (> 0) from the plane (see the module doc).
///
/// ```
/// use glam::DVec3;
/// use slung_tasks::race::safety::violation;
/// let g = &slung_tasks::resolve_track("split_s").unwrap().gates[0]; // passing +x, 1.5 m wide
/// // At the centre, on the plane: 0.75 m from every edge, more than the margin.
/// assert_eq!(violation(g, g.centre, 0.2, 1.0), 0.0);
/// // 0.1 m from the side edge on the plane: half the margin used, (0.5)² = 0.25.
/// let near = g.centre + 0.65 * DVec3::Y;
/// assert!((violation(g, near, 0.2, 1.0) - 0.25).abs() < 1e-12);
/// // The same 0.5 m before the plane: faded by half.
/// assert!((violation(g, near - 0.5 * DVec3::X, 0.2, 1.0) - 0.125).abs() < 1e-12);
/// // Far beside the gate: nothing.
/// assert_eq!(violation(g, g.centre + 3.0 * DVec3::Y, 0.2, 1.0), 0.0);
/// ```
pub fn violation(gate: &Gate, p: DVec3, margin: f64, distance: f64) -> f64 {
    let l = gate.local(p);
    let along = l.x.abs();
    if along >= distance {
        return 0.0;
    }
    let reach = |half: f64| half + gate.frame + margin;
    if l.y.abs() > reach(gate.half[0]) || l.z.abs() > reach(gate.half[1]) {
        return 0.0;
    }
    let used = ((margin - gate.edge_margin(l)) / margin).clamp(0.0, 1.0);
    (1.0 - along / distance) * used * used
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate() -> Gate {
        crate::resolve_track("split_s").unwrap().gates[0]
    }

    #[test]
    fn zero_with_the_margin_kept_and_one_at_the_edge_on_the_plane() {
        let g = gate();
        let (m, d) = (0.2, 1.0);
        // Anywhere inside the opening shrunk by the margin, on or near the plane: 0.
        for &(y, z) in &[(0.0, 0.0), (0.549, 0.0), (0.0, -0.549), (0.549, 0.549)] {
            for &x in &[-0.9, -0.3, 0.0, 0.4] {
                let p = g.centre + g.rotation * DVec3::new(x, y, z);
                assert_eq!(violation(&g, p, m, d), 0.0, "({x}, {y}, {z})");
            }
        }
        // On the edge, on the plane: 1; on the frame: 1 (clamped).
        let edge = g.centre + g.rotation * DVec3::new(0.0, 0.75, 0.0);
        assert!((violation(&g, edge, m, d) - 1.0).abs() < 1e-12);
        let frame = g.centre + g.rotation * DVec3::new(0.0, 0.0, 0.8);
        assert_eq!(violation(&g, frame, m, d), 1.0);
    }

    #[test]
    fn grows_monotonically_toward_the_edge_and_the_plane() {
        let g = gate();
        let mut last = 0.0;
        for k in 0..=20 {
            let y = 0.5 + 0.25 * f64::from(k) / 20.0;
            let v = violation(
                &g,
                g.centre + g.rotation * DVec3::new(0.0, y, 0.0),
                0.2,
                1.0,
            );
            assert!(v >= last, "y {y}: {v} < {last}");
            last = v;
        }
        let at = |x: f64| {
            violation(
                &g,
                g.centre + g.rotation * DVec3::new(x, 0.7, 0.0),
                0.2,
                1.0,
            )
        };
        assert!(at(0.0) > at(0.3) && at(0.3) > at(-0.6) && at(-0.6) > 0.0);
        assert_eq!(at(1.0), 0.0);
        assert_eq!(at(-1.2), 0.0);
    }
}
