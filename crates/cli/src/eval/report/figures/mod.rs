//! The report's figures, each written as PNG and SVG (plotters): `series` (the data each
//! figure plots, also written as a JSON sidecar), `canvas` (font, both backends, colours),
//! `path3d`, `time_series` (speed, thrust, body rates, tensions, distance to goal), `laps` and
//! `margins` (the payload's margin to the frame per gate).

mod canvas;
mod laps;
mod margins;
mod path3d;
mod series;
mod time_series;

pub use canvas::save;
pub use laps::{LapHistogram, LapTimes};
pub use margins::{GateMargins, MarginFigure};
pub use path3d::Path3d;
pub use series::EpisodeSeries;
pub use time_series::{BodyRates, GoalDistance, Speed, Tensions, Thrust};
