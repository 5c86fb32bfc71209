//! Which episodes the report draws: the best and the median one by the summary's own figure
//! (race: first lap from rest; hover: final position error), lower is better.

/// The episodes drawn in detail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Picked {
    /// The episode with the lowest figure (the summary's `best` for race).
    pub best: usize,
    /// The lower median of the episodes that have the figure: with `m` of them sorted
    /// ascending, the one at `(m − 1) / 2`.
    pub median: usize,
}

/// Picks from `figure[e]` (lower is better; `None`: the episode has no such figure, e.g. no
/// lap completed or a crash before the final window). Episodes without the figure rank after
/// all that have it, by `fallback[e]` (higher is better: gates passed, time flown); ties go to
/// the lower episode id. With no episode having the figure, the median is the middle of that
/// fallback ranking. `figure` must not be empty.
pub fn pick(figure: &[Option<f64>], fallback: &[f64]) -> Picked {
    let mut with: Vec<usize> = (0..figure.len()).filter(|&e| figure[e].is_some()).collect();
    with.sort_by(|&a, &b| {
        figure[a]
            .unwrap()
            .total_cmp(&figure[b].unwrap())
            .then(a.cmp(&b))
    });
    let mut without: Vec<usize> = (0..figure.len()).filter(|&e| figure[e].is_none()).collect();
    without.sort_by(|&a, &b| fallback[b].total_cmp(&fallback[a]).then(a.cmp(&b)));
    if with.is_empty() {
        return Picked {
            best: without[0],
            median: without[(without.len() - 1) / 2],
        };
    }
    Picked {
        best: with[0],
        median: with[(with.len() - 1) / 2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_is_lowest_median_is_the_lower_middle() {
        let f = [Some(6.0), None, Some(5.8), Some(6.4), Some(6.1)];
        let p = pick(&f, &[0.0; 5]);
        assert_eq!(p.best, 2);
        // Sorted: 5.8 (2), 6.0 (0), 6.1 (4), 6.4 (3): lower middle = 6.0.
        assert_eq!(p.median, 0);
        assert_eq!(pick(&[Some(1.0)], &[0.0]), Picked { best: 0, median: 0 });
    }

    #[test]
    fn without_the_figure_the_fallback_ranks() {
        let p = pick(&[None, None, None], &[3.0, 9.0, 5.0]);
        assert_eq!(p, Picked { best: 1, median: 2 });
        // Ties go to the lower id.
        assert_eq!(pick(&[Some(2.0), Some(2.0)], &[0.0; 2]).best, 0);
    }
}
