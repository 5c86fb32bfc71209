//! Per-episode figures over time: payload speed (with gate passages), per-quad thrust against
//! its limit, commanded vs actual body rates, link tensions (pull vs push), distance to goal.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::canvas::{caption, label, padded_range, series_colour, DrawError, Figure, LIMIT};
use super::series::EpisodeSeries;

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A 2D chart on `area` over time [s] and `y`, with a caption, labelled axes and a light mesh.
fn time_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    s: &EpisodeSeries,
    y: (f64, f64),
    y_desc: &str,
) -> Result<Chart<'a, DB>, DrawError<DB>> {
    let t_end = s
        .time_s
        .last()
        .copied()
        .unwrap_or(1.0)
        .max(s.time_s[0] + 1e-6);
    let mut chart = ChartBuilder::on(area)
        .caption(title, caption())
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(s.time_s[0]..t_end, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc(y_desc)
        .label_style(label())
        .axis_desc_style(label())
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;
    Ok(chart)
}

fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Result<(), DrawError<DB>> {
    chart
        .configure_series_labels()
        .label_font(label())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
}

fn line<'b>(t: &'b [f64], v: &'b [f64]) -> impl Iterator<Item = (f64, f64)> + 'b {
    t.iter().copied().zip(v.iter().copied())
}

/// Payload speed over time; race: gate passages marked with the gate number.
pub struct Speed<'a>(pub &'a EpisodeSeries, pub &'a str);

impl Figure for Speed<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 500)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let s = self.0;
        let (_, hi) = padded_range(s.payload_speed_mps.iter().copied(), 1.0);
        let mut c = time_chart(root, self.1, s, (0.0, hi * 1.08), "payload speed [m/s]")?;
        c.draw_series(LineSeries::new(
            line(&s.time_s, &s.payload_speed_mps),
            series_colour(0).stroke_width(1),
        ))?
        .label("|v0|")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], series_colour(0)));
        if !s.gate_passages.is_empty() {
            c.draw_series(s.gate_passages.iter().map(|g| {
                PathElement::new(
                    vec![(g.time_s, 0.0), (g.time_s, hi * 1.08)],
                    BLACK.mix(0.12),
                )
            }))?;
            c.draw_series(s.gate_passages.iter().map(|g| {
                let v = s.speed_at(g.time_s);
                EmptyElement::at((g.time_s, v))
                    + TriangleMarker::new((0, 0), 5, LIMIT.filled())
                    + Text::new(format!("{}", g.gate + 1), (-4, -18), label())
            }))?
            .label("gate passage (gate number)")
            .legend(|(x, y)| TriangleMarker::new((x + 9, y), 5, LIMIT.filled()));
        }
        legend(&mut c)
    }
}

/// Per-quad applied collective thrust over time against its limit, one panel per quad.
pub struct Thrust<'a>(pub &'a EpisodeSeries, pub &'a str);

impl Figure for Thrust<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 60 + 260 * self.0.thrust_n.len() as u32)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let s = self.0;
        let root = root.titled(self.1, caption())?;
        let panels = root.split_evenly((s.thrust_n.len(), 1));
        let limit = s.thrust_limit_n;
        for (i, (area, f)) in panels.iter().zip(&s.thrust_n).enumerate() {
            let title = format!("quad {i}");
            let mut c = time_chart(area, &title, s, (0.0, limit * 1.12), "thrust [N]")?;
            c.draw_series(LineSeries::new(
                line(&s.time_s, f),
                series_colour(i).stroke_width(1),
            ))?
            .label("applied collective thrust")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], series_colour(i)));
            let t = (s.time_s[0], *s.time_s.last().unwrap_or(&1.0));
            c.draw_series(DashedLineSeries::new(
                [(t.0, limit), (t.1, limit)],
                8,
                5,
                LIMIT.stroke_width(2),
            ))?
            .label(format!("limit {limit:.3} N (4 motors)"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], LIMIT));
            legend(&mut c)?;
        }
        Ok(())
    }
}

/// Commanded vs actual body rates, one row per quad, one column per body axis.
pub struct BodyRates<'a>(pub &'a EpisodeSeries, pub &'a str);

impl Figure for BodyRates<'_> {
    fn size(&self) -> (u32, u32) {
        (1500, 60 + 240 * self.0.body_rate_radps.len() as u32)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let s = self.0;
        let n = s.body_rate_radps.len();
        let root = root.titled(self.1, caption())?;
        let panels = root.split_evenly((n, 3));
        for i in 0..n {
            for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
                let area = &panels[3 * i + k];
                let cmd: Vec<f64> = s.commanded_body_rate_radps[i]
                    .iter()
                    .map(|v| v[k])
                    .collect();
                let act: Vec<f64> = s.body_rate_radps[i].iter().map(|v| v[k]).collect();
                let lim = s.max_body_rate_radps[k];
                let (lo, hi) =
                    padded_range(cmd.iter().chain(&act).copied().chain([lim, -lim]), 1.0);
                let title = format!("quad {i}, body {axis}");
                let mut c = time_chart(area, &title, s, (lo, hi), &format!("rate {axis} [rad/s]"))?;
                c.draw_series(LineSeries::new(line(&s.time_s, &cmd), BLACK.mix(0.55)))?
                    .label("commanded")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.55)));
                c.draw_series(LineSeries::new(line(&s.time_s, &act), series_colour(i)))?
                    .label("actual")
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], series_colour(i))
                    });
                let t = (s.time_s[0], *s.time_s.last().unwrap_or(&1.0));
                for l in [lim, -lim] {
                    c.draw_series(DashedLineSeries::new(
                        [(t.0, l), (t.1, l)],
                        6,
                        4,
                        LIMIT.mix(0.7).stroke_width(1),
                    ))?;
                }
                legend(&mut c)?;
            }
        }
        Ok(())
    }
}

/// Link tensions over time: pulls above the zero line, pushes in the shaded band below it.
pub struct Tensions<'a>(pub &'a EpisodeSeries, pub &'a str);

impl Figure for Tensions<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 550)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let s = self.0;
        let all = s.link_tension_n.iter().flatten().copied();
        let (lo, hi) = padded_range(all.chain([0.0]), 1.0);
        let mut c = time_chart(root, self.1, s, (lo, hi), "link tension [N]")?;
        let t = (s.time_s[0], *s.time_s.last().unwrap_or(&1.0));
        if lo < 0.0 {
            c.draw_series(std::iter::once(Rectangle::new(
                [(t.0, lo), (t.1, 0.0)],
                LIMIT.mix(0.08).filled(),
            )))?
            .label("push (tension < 0, rigid link in compression)")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 5), (x + 18, y + 5)], LIMIT.mix(0.2).filled())
            });
        }
        c.draw_series(std::iter::once(PathElement::new(
            vec![(t.0, 0.0), (t.1, 0.0)],
            BLACK.stroke_width(1),
        )))?;
        for (i, v) in s.link_tension_n.iter().enumerate() {
            c.draw_series(LineSeries::new(line(&s.time_s, v), series_colour(i)))?
                .label(format!("link {i}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], series_colour(i))
                });
            // Pushes stand out as filled dots on the line.
            c.draw_series(
                line(&s.time_s, v)
                    .filter(|&(_, f)| f < 0.0)
                    .map(|p| Circle::new(p, 1, LIMIT.filled())),
            )?;
        }
        legend(&mut c)
    }
}

/// Hover: payload distance to the goal over time.
pub struct GoalDistance<'a>(pub &'a EpisodeSeries, pub &'a [f64], pub &'a str);

impl Figure for GoalDistance<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 500)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let s = self.0;
        let (_, hi) = padded_range(self.1.iter().copied(), 0.1);
        let mut c = time_chart(root, self.2, s, (0.0, hi), "distance to goal [m]")?;
        c.draw_series(LineSeries::new(
            line(&s.time_s, self.1),
            series_colour(0).stroke_width(1),
        ))?
        .label("|x0 - goal|")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], series_colour(0)));
        legend(&mut c)
    }
}
