//! Summary statistics of per-episode figures: the extremes and mean, and the distribution
//! (median, 10th and 90th percentiles) that results are reported by.

use serde::Serialize;

/// The smallest, mean and largest value of a figure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Extremes {
    /// Smallest value.
    pub(super) min: f64,
    /// Arithmetic mean.
    pub(super) mean: f64,
    /// Largest value.
    pub(super) max: f64,
}

/// The [`Extremes`] of a non-empty slice; `None` for an empty one.
pub(super) fn min_mean_max(v: &[f64]) -> Option<Extremes> {
    if v.is_empty() {
        return None;
    }
    Some(Extremes {
        min: v.iter().copied().fold(f64::INFINITY, f64::min),
        mean: v.iter().sum::<f64>() / v.len() as f64,
        max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

/// The `q`-quantile (`q` in [0, 1]) of a sorted, non-empty slice, interpolated linearly between
/// the two nearest order statistics (NumPy's default, "linear"): position `q (len − 1)`.
pub(super) fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    let frac = pos - lo as f64;
    sorted[lo] + frac * (sorted[hi] - sorted[lo])
}

/// The distribution of a figure over the episodes that have it: median, p10, p90 (linear
/// interpolation, as NumPy's default) and how many values they are taken over. All `None` when
/// no episode has the figure.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub(super) struct Spread {
    /// Median.
    pub(super) median: Option<f64>,
    /// 10th percentile.
    pub(super) p10: Option<f64>,
    /// 90th percentile.
    pub(super) p90: Option<f64>,
    /// Number of values (episodes, or laps) the figures are taken over.
    pub(super) count: usize,
}

impl Spread {
    /// The spread of `v` (NaN values are not allowed: callers pass finite figures only).
    pub(super) fn of(v: &[f64]) -> Self {
        if v.is_empty() {
            return Self {
                median: None,
                p10: None,
                p90: None,
                count: 0,
            };
        }
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        Self {
            median: Some(quantile_sorted(&s, 0.5)),
            p10: Some(quantile_sorted(&s, 0.1)),
            p90: Some(quantile_sorted(&s, 0.9)),
            count: s.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_numpy_linear() {
        // numpy.percentile([4, 1, 3, 2, 5], [10, 50, 90]) = [1.4, 3.0, 4.6]
        let s = Spread::of(&[4.0, 1.0, 3.0, 2.0, 5.0]);
        assert_eq!(s.count, 5);
        assert!((s.p10.unwrap() - 1.4).abs() < 1e-12);
        assert_eq!(s.median, Some(3.0));
        assert!((s.p90.unwrap() - 4.6).abs() < 1e-12);
        // Even count: the median is the mean of the middle two.
        assert_eq!(Spread::of(&[1.0, 2.0, 3.0, 10.0]).median, Some(2.5));
        assert_eq!(Spread::of(&[7.0]).p90, Some(7.0));
        assert_eq!(Spread::of(&[]).median, None);
    }

    #[test]
    fn extremes_and_mean() {
        let e = min_mean_max(&[2.0, 4.0, 0.0]).unwrap();
        assert_eq!((e.min, e.mean, e.max), (0.0, 2.0, 4.0));
        assert_eq!(min_mean_max(&[]), None);
    }
}
