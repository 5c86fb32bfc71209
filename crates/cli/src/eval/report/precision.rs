//! How many decimals the report keeps of each quantity. `trajectory.csv` writes every value
//! rounded to its quantity's decimals (fixed point, trailing zeros dropped), and the figures
//! plot (and `figures.json` holds) the very same rounded numbers, so a figure's data equal the
//! CSV's exactly. The resolutions are far below what the figures or the replay can show and
//! keep a 20-episode race report under 10 MB (see `docs/report.md`).

use std::fmt::Write;

/// A kind of quantity in the report, by the resolution it is kept to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Time [s], to 1 µs.
    Time,
    /// Position or distance [m], to 0.1 mm.
    Length,
    /// Velocity or speed [m/s], to 0.1 mm/s.
    Velocity,
    /// Unit-quaternion component [1], to 1e-5 (about 2e-5 rad of attitude).
    Quaternion,
    /// Angular velocity [rad/s], to 1e-4 rad/s.
    BodyRate,
    /// The policy's raw action [1], to 1e-5.
    Action,
    /// Force [N] (thrust, link tension), to 1 mN.
    Force,
    /// An index or a count, whole.
    Count,
}

impl Quantity {
    /// Decimals kept (digits after the point).
    pub const fn decimals(self) -> usize {
        match self {
            Quantity::Time => 6,
            Quantity::Length | Quantity::Velocity | Quantity::BodyRate => 4,
            Quantity::Quaternion | Quantity::Action => 5,
            Quantity::Force => 3,
            Quantity::Count => 0,
        }
    }
}

/// Appends `v` to `out` rounded to the decimals of `q`, as the shortest text that parses to
/// the rounded value: fixed point, trailing zeros and a bare point dropped, `-0` written `0`
/// (`1.5`, `-0.0312`, `12`). Non-finite values are written as Rust writes them (`NaN`, `inf`).
pub fn write_rounded(out: &mut String, v: f64, q: Quantity) {
    let start = out.len();
    write!(out, "{v:.*}", q.decimals()).expect("writing to a String cannot fail");
    if out[start..].contains('.') {
        let kept = out.trim_end_matches('0').trim_end_matches('.').len();
        out.truncate(kept);
    }
    if &out[start..] == "-0" {
        out.replace_range(start.., "0");
    }
}

/// `v` rounded to the decimals of `q`: exactly the number the text [`write_rounded`] writes
/// parses to.
pub fn rounded(v: f64, q: Quantity) -> f64 {
    let mut s = String::with_capacity(24);
    write_rounded(&mut s, v, q);
    s.parse()
        .expect("a number Rust wrote parses back (NaN and inf included)")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: f64, q: Quantity) -> String {
        let mut s = String::new();
        write_rounded(&mut s, v, q);
        s
    }

    #[test]
    fn fixed_point_without_trailing_zeros() {
        assert_eq!(text(1.5, Quantity::Length), "1.5");
        assert_eq!(text(12.0, Quantity::Force), "12");
        assert_eq!(text(-0.031_249_9, Quantity::Length), "-0.0312");
        assert_eq!(text(0.02 * 3.0, Quantity::Time), "0.06");
        assert_eq!(text(33.196_000_000_000_1, Quantity::Force), "33.196");
        assert_eq!(text(2.0, Quantity::Count), "2");
    }

    #[test]
    fn negative_zero_is_zero_and_non_finite_values_survive() {
        assert_eq!(text(-0.000_01, Quantity::Length), "0");
        assert_eq!(text(-0.0, Quantity::Force), "0");
        assert!(rounded(f64::NAN, Quantity::Length).is_nan());
        assert_eq!(rounded(f64::INFINITY, Quantity::Force), f64::INFINITY);
    }

    #[test]
    fn rounding_is_within_half_a_unit_and_idempotent() {
        for q in [
            Quantity::Time,
            Quantity::Length,
            Quantity::Quaternion,
            Quantity::Force,
        ] {
            let unit = 10f64.powi(-(q.decimals() as i32));
            for k in 0..1000 {
                let v = (k as f64 * 0.618_033_988_7).sin() * 345.678_912_3;
                let r = rounded(v, q);
                assert!((r - v).abs() <= 0.5 * unit * (1.0 + 1e-9), "{v} → {r}");
                assert_eq!(rounded(r, q), r);
                assert_eq!(text(r, q), text(v, q));
            }
        }
    }
}
