//! Race: the payload's margin to the frame at every gate passage of every episode, per gate —
//! each passage a dot, the gate's median and 10th percentile as bars, zero (the frame) as a line.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::canvas::{caption, label, padded_range, series_colour, DrawError, Figure};

/// The margins of an eval's gate passages [m] (`Gate::edge_margin` of each crossing point).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GateMargins {
    /// Per gate (track order), every passage's margin [m].
    pub per_gate_m: Vec<Vec<f64>>,
}

/// The `q`-quantile of `v` (the eval's linear interpolation), `None` for no values.
fn quantile(v: &[f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some(crate::eval::stats::quantile_sorted(&s, q))
}

/// The per-gate margin figure.
pub struct MarginFigure<'a>(pub &'a GateMargins, pub &'a str);

impl Figure for MarginFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 550)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let gates = &self.0.per_gate_m;
        let all = gates.iter().flatten().copied().chain([0.0, 0.1]);
        let (lo, hi) = padded_range(all, 0.2);
        let n = gates.len().max(1) as f64;
        let mut c = ChartBuilder::on(root)
            .caption(self.1, caption())
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(0.5..n + 0.5, lo..hi)?;
        c.configure_mesh()
            .x_desc("gate (track order)")
            .y_desc("payload margin to the frame [m]")
            .x_labels(gates.len().max(1))
            .x_label_formatter(&|x| format!("{}", x.round() as i64))
            .label_style(label())
            .axis_desc_style(label())
            .light_line_style(BLACK.mix(0.05))
            .draw()?;
        c.draw_series(LineSeries::new(
            [(0.5, 0.0), (n + 0.5, 0.0)],
            RED.stroke_width(2),
        ))?
        .label("the frame (margin 0)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RED.stroke_width(2)));
        let dots = series_colour(0);
        c.draw_series(gates.iter().enumerate().flat_map(|(g, v)| {
            let x0 = (g + 1) as f64;
            let k = v.len().max(1) as f64;
            // Spread across the gate's slot so that many passages stay visible.
            v.iter().enumerate().map(move |(i, &m)| {
                let x = x0 - 0.3 + 0.6 * (i as f64 + 0.5) / k;
                Circle::new((x, m), 2, dots.mix(0.5).filled())
            })
        }))?
        .label("a passage")
        .legend(move |(x, y)| Circle::new((x + 9, y), 3, dots.filled()));
        for (q, name, col) in [
            (0.5, "median", BLACK),
            (0.1, "10th percentile", series_colour(1)),
        ] {
            let bars: Vec<_> = gates
                .iter()
                .enumerate()
                .filter_map(|(g, v)| quantile(v, q).map(|m| ((g + 1) as f64, m)))
                .collect();
            c.draw_series(bars.iter().map(|&(x, m)| {
                PathElement::new([(x - 0.35, m), (x + 0.35, m)], col.stroke_width(3))
            }))?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(3)));
        }
        c.configure_series_labels()
            .label_font(label())
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_and_the_figure_draws_empty_gates() {
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), Some(2.0));
        assert!((quantile(&[0.0, 1.0], 0.1).unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(quantile(&[], 0.5), None);
        let dir = tempfile::tempdir().unwrap();
        let m = GateMargins {
            per_gate_m: vec![vec![0.3, 0.5, 0.1], vec![], vec![-0.02]],
        };
        let [png, svg] = super::super::save(&MarginFigure(&m, "t"), &dir.path().join("m")).unwrap();
        assert!(png.exists() && std::fs::read_to_string(svg).unwrap().contains("<svg"));
    }
}
