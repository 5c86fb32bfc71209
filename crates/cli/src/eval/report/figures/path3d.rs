//! The 3D payload path of one episode: race gates drawn as frames (opening and outer border),
//! the start, and every 0.5 s the quads (arms and heading) and their links to the payload;
//! hover: the path toward the goal. Race: the first lap is drawn bold with the snapshots, the
//! rest of the episode thin. x and y are drawn to one scale; z is stretched (at most 2×, said
//! on its axis) when the flight is flat.
//!
//! plotters' 3D chart is right-handed with its vertical axis second, so world `(x, y, z)` (z up)
//! is plotted as chart `(x, z, −y)`.

use glam::DVec3;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::super::record::{EpisodeTrace, Scene};
use super::canvas::{caption, label, series_colour, DrawError, Figure, LIMIT};

/// Interval between the drawn snapshots of quads and links [s].
pub const SNAPSHOT_INTERVAL_S: f64 = 0.5;

/// 3D path figure of one episode.
pub struct Path3d<'a> {
    /// Task, gates, goal, link lengths.
    pub scene: &'a Scene,
    /// The episode.
    pub trace: &'a EpisodeTrace,
    /// Caption.
    pub title: &'a str,
}

fn chart_xyz(p: DVec3) -> (f64, f64, f64) {
    (p.x, p.z, -p.y)
}

/// The box drawn [m, world]: centre, half side of x and y, and the z range.
struct Bounds {
    centre: DVec3,
    half: f64,
    z: (f64, f64),
}

impl Bounds {
    /// How much z is stretched against x and y (≥ 1).
    fn z_stretch(&self) -> f64 {
        2.0 * self.half / (self.z.1 - self.z.0)
    }
}

impl Path3d<'_> {
    /// The box holding the path, the quads, the gates and the goal.
    fn bounds(&self) -> Bounds {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        let mut add = |p: DVec3| {
            lo = lo.min(p);
            hi = hi.max(p);
        };
        for s in &self.trace.samples {
            add(s.payload.position);
            for q in &s.quads {
                add(q.position);
            }
        }
        for g in &self.scene.gates {
            for c in g.corners(g.frame) {
                add(c);
            }
        }
        if let Some(g) = self.scene.goal {
            add(g);
        }
        let centre = 0.5 * (lo + hi);
        let mut half = (0.5 * (hi.x - lo.x).max(hi.y - lo.y)).max(0.5) * 1.05;
        // Race: down to the ground; hover: around the flight.
        let zlo = if self.scene.gates.is_empty() {
            lo.z - 0.2
        } else {
            lo.z.min(self.scene.arena[0][2])
        };
        let zhi = hi.z + 0.2;
        // At least half the horizontal side (z stretched by at most 2); a tall flight widens
        // x and y instead, so z is never squeezed.
        let zspan = (zhi - zlo).max(half);
        half = half.max(0.5 * zspan);
        Bounds {
            centre,
            half,
            z: (zlo, zlo + zspan),
        }
    }

    /// Samples drawn bold with snapshots: race, up to the end of the first lap (the whole
    /// episode when it completed none); hover, all.
    fn first_lap_end(&self) -> usize {
        let gates = self.scene.gates.len();
        let n = self.trace.samples.len();
        if gates == 0 || self.trace.passages.len() < gates {
            return n;
        }
        let t = self.trace.passages[gates - 1].time_s;
        self.trace
            .samples
            .iter()
            .position(|s| s.time >= t - 1e-9)
            .map_or(n, |k| k + 1)
    }

    /// Sample indices of the snapshots: every [`SNAPSHOT_INTERVAL_S`], and the last sample.
    fn snapshots(&self) -> Vec<usize> {
        let every = (SNAPSHOT_INTERVAL_S / self.scene.dt).round().max(1.0) as usize;
        let n = self.first_lap_end();
        let mut v: Vec<usize> = (0..n).step_by(every).collect();
        if n > 0 && v.last() != Some(&(n - 1)) {
            v.push(n - 1);
        }
        v
    }
}

impl Figure for Path3d<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 1000)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let b = self.bounds();
        let (c, h) = (b.centre, b.half);
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, caption())
            .margin(16)
            .build_cartesian_3d(c.x - h..c.x + h, b.z.0..b.z.1, -c.y - h..-c.y + h)?;
        chart.with_projection(|mut p| {
            p.yaw = 0.7;
            p.pitch = 0.45;
            p.scale = 0.85;
            p.into_matrix()
        });
        // Whole metres on a long axis, tenths on a short one (the vertical axis is often short
        // on a wide chart: whole metres would repeat labels); chart y is world z, chart z is −y.
        let digits = |span: f64| if span > 6.0 { 0 } else { 1 };
        let (dh, dz) = (digits(2.0 * h), digits(b.z.1 - b.z.0));
        let fmt = move |v: &f64| format!("{:.*}", dh, v + 0.0);
        let fmt_up = move |v: &f64| format!("{:.*}", dz, v + 0.0);
        let fmt_y = move |v: &f64| format!("{:.*}", dh, 0.0 - v);
        chart
            .configure_axes()
            .label_style(label())
            .light_grid_style(BLACK.mix(0.06))
            .max_light_lines(2)
            .x_formatter(&fmt)
            .y_formatter(&fmt_up)
            .z_formatter(&fmt_y)
            .draw()?;
        // Axis names, at the far end of each axis.
        let stretch = b.z_stretch();
        let z_name = if stretch > 1.05 {
            format!("z [m] (up; drawn {stretch:.1}x)")
        } else {
            "z [m] (up)".to_string()
        };
        chart.draw_series([
            Text::new("x [m]".to_string(), (c.x + h, b.z.0, -c.y + h), label()),
            Text::new(z_name, (c.x - h, b.z.1, -c.y + h), label()),
            Text::new("y [m]".to_string(), (c.x + h, b.z.0, -c.y - h), label()),
        ])?;
        for (k, g) in self.scene.gates.iter().enumerate() {
            for (grow, style) in [
                (0.0, BLACK.stroke_width(2)),
                (g.frame, BLACK.mix(0.4).stroke_width(1)),
            ] {
                let mut ring: Vec<_> = g.corners(grow).iter().map(|&p| chart_xyz(p)).collect();
                ring.push(ring[0]);
                chart.draw_series(std::iter::once(PathElement::new(ring, style)))?;
            }
            let top = g.centre + g.up * (g.half[1] + g.frame + 0.3);
            chart.draw_series(std::iter::once(Text::new(
                format!("gate {}", k + 1),
                chart_xyz(top),
                label(),
            )))?;
        }
        let path: Vec<_> = self
            .trace
            .samples
            .iter()
            .map(|s| chart_xyz(s.payload.position))
            .collect();
        let bold = self.first_lap_end();
        if bold < path.len() {
            chart
                .draw_series(LineSeries::new(
                    path[bold - 1..].iter().copied(),
                    series_colour(0).mix(0.35).stroke_width(1),
                ))?
                .label("payload path, later laps")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], series_colour(0).mix(0.35))
                });
        }
        let first = if bold < path.len() {
            "payload path, first lap"
        } else {
            "payload path"
        };
        chart
            .draw_series(LineSeries::new(
                path[..bold].iter().copied(),
                series_colour(0).stroke_width(2),
            ))?
            .label(first)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], series_colour(0)));
        let d = self.scene.arm_length / std::f64::consts::SQRT_2;
        let motors = [
            DVec3::new(d, -d, 0.0),
            DVec3::new(-d, d, 0.0),
            DVec3::new(d, d, 0.0),
            DVec3::new(-d, -d, 0.0),
        ];
        let link = BLACK.mix(0.35);
        for k in self.snapshots() {
            let s = &self.trace.samples[k];
            let p0 = s.payload.position;
            for (i, q) in s.quads.iter().enumerate() {
                let m: Vec<DVec3> = motors
                    .iter()
                    .map(|&b| q.position + q.attitude * b)
                    .collect();
                let nose =
                    q.position + q.attitude * DVec3::new(1.2 * self.scene.arm_length, 0.0, 0.0);
                let col = series_colour(i + 1);
                chart.draw_series([
                    PathElement::new(
                        vec![chart_xyz(p0), chart_xyz(q.position)],
                        link.stroke_width(1),
                    ),
                    PathElement::new(vec![chart_xyz(m[0]), chart_xyz(m[1])], col.stroke_width(2)),
                    PathElement::new(vec![chart_xyz(m[2]), chart_xyz(m[3])], col.stroke_width(2)),
                    PathElement::new(
                        vec![chart_xyz(q.position), chart_xyz(nose)],
                        LIMIT.stroke_width(2),
                    ),
                ])?;
            }
            chart.draw_series(std::iter::once(Circle::new(
                chart_xyz(p0),
                3,
                series_colour(0).filled(),
            )))?;
        }
        if let Some(first) = path.first() {
            chart
                .draw_series(std::iter::once(Circle::new(*first, 6, GREEN.filled())))?
                .label("start")
                .legend(|(x, y)| Circle::new((x + 9, y), 5, GREEN.filled()));
        }
        if let Some(g) = self.scene.goal {
            chart
                .draw_series(std::iter::once(Cross::new(
                    chart_xyz(g),
                    8,
                    LIMIT.stroke_width(3),
                )))?
                .label("goal")
                .legend(|(x, y)| Cross::new((x + 9, y), 5, LIMIT.stroke_width(2)));
        }
        chart
            .draw_series(std::iter::once(PathElement::new(vec![chart_xyz(c)], link)))?
            .label(format!(
                "every {SNAPSHOT_INTERVAL_S} s: quads (arms, red: heading), links"
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], link));
        chart
            .configure_series_labels()
            .label_font(label())
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
    }
}
