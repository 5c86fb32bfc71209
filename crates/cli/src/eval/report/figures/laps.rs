//! Race: the lap-time distribution over all episodes, as a histogram of first laps (from rest
//! at the start pose) and flying laps (first gate to first gate).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::canvas::{caption, label, series_colour, DrawError, Figure};

/// Lap times of every episode of the eval.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LapTimes {
    /// First laps from rest [s], one per episode that completed one.
    pub first_lap_s: Vec<f64>,
    /// Flying laps [s], all of every episode.
    pub flying_lap_s: Vec<f64>,
}

impl LapTimes {
    /// Shared bins over both kinds: `(lowest edge, width, count)`.
    pub fn bins(&self) -> (f64, f64, usize) {
        let all = || self.first_lap_s.iter().chain(&self.flying_lap_s).copied();
        let lo = all().fold(f64::INFINITY, f64::min);
        let hi = all().fold(f64::NEG_INFINITY, f64::max);
        if lo > hi {
            return (0.0, 1.0, 1);
        }
        let total = all().count();
        let count = ((total as f64).sqrt().ceil() as usize).clamp(5, 30);
        let width = ((hi - lo) / count as f64).max(0.01);
        (lo - 0.5 * width, width, count + 1)
    }

    /// Counts of `v` in the bins of [`LapTimes::bins`].
    pub fn histogram(&self, v: &[f64]) -> Vec<usize> {
        let (lo, w, n) = self.bins();
        let mut h = vec![0; n];
        for &x in v {
            let k = (((x - lo) / w).floor().max(0.0) as usize).min(n - 1);
            h[k] += 1;
        }
        h
    }
}

/// The lap-time histogram figure.
pub struct LapHistogram<'a>(pub &'a LapTimes, pub &'a str);

impl Figure for LapHistogram<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 550)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>> {
        let laps = self.0;
        let (lo, w, n) = laps.bins();
        let first = laps.histogram(&laps.first_lap_s);
        let flying = laps.histogram(&laps.flying_lap_s);
        let top = first
            .iter()
            .chain(&flying)
            .copied()
            .max()
            .unwrap_or(1)
            .max(1) as f64;
        let mut c = ChartBuilder::on(root)
            .caption(self.1, caption())
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(lo..lo + w * n as f64, 0.0..top * 1.15)?;
        c.configure_mesh()
            .x_desc("lap time [s]")
            .y_desc("laps [count]")
            .label_style(label())
            .axis_desc_style(label())
            .light_line_style(BLACK.mix(0.05))
            .draw()?;
        for (k, (h, name)) in [(&flying, "flying laps"), (&first, "first laps (from rest)")]
            .into_iter()
            .enumerate()
        {
            let col = series_colour(k);
            let total: usize = h.iter().sum();
            // The two kinds share the bins, each drawn in half of the bin's width.
            let (a, b) = (k as f64 * 0.5, k as f64 * 0.5 + 0.5);
            c.draw_series(h.iter().enumerate().filter(|(_, &v)| v > 0).map(|(i, &v)| {
                let x = lo + w * i as f64;
                Rectangle::new([(x + a * w, 0.0), (x + b * w, v as f64)], col.filled())
            }))?
            .label(format!("{name} ({total})"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], col.filled()));
        }
        c.configure_series_labels()
            .label_font(label())
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_lap_falls_in_one_bin() {
        let laps = LapTimes {
            first_lap_s: vec![5.8, 5.9, 6.4],
            flying_lap_s: vec![6.0, 6.1, 6.1, 6.2, 7.5],
        };
        let (lo, w, n) = laps.bins();
        assert!(lo < 5.8 && lo + w * n as f64 > 7.5);
        assert_eq!(laps.histogram(&laps.first_lap_s).iter().sum::<usize>(), 3);
        assert_eq!(laps.histogram(&laps.flying_lap_s).iter().sum::<usize>(), 5);
        let empty = LapTimes {
            first_lap_s: vec![],
            flying_lap_s: vec![],
        };
        assert_eq!(empty.bins(), (0.0, 1.0, 1));
    }
}
