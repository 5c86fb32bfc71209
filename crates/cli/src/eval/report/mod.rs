//! `slung eval --report DIR`: what the eval did, to look at. `record` (per-step samples while
//! the eval flies), `pick` (best and median episode), `precision` (the
//! decimals kept of each quantity), `csv` (trajectories), `figures` (PNG and
//! SVG), `replay` (the 3D replay page), `index` (the report's front page), `output_dir` (what
//! the report may write where) and `write` (the report as a whole; its layout).

mod csv;
mod figures;
mod index;
mod output_dir;
mod pick;
mod precision;
mod record;
mod replay;
mod write;

pub use figures::{GateMargins, LapTimes};
pub use record::{
    EpisodeTrace, GatePassage, PayloadSample, QuadSample, Recorder, Recording, Sample, Scene,
};
pub use write::{write_report, ReportInput};
