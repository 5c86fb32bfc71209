//! The built-in tasks and tracks: TOML files owned by this crate (`configs/`, `tracks/`), by
//! name, and [`Source`], where a task's or track's text comes from. The resolver that reads
//! them (with files and overlays) is [`crate::registry`].

use std::path::PathBuf;

/// Built-in task names.
pub const BUILTIN_NAMES: [&str; 8] = [
    "hover1",
    "hover3",
    "race1",
    "race3",
    "race1_circle",
    "race3_circle",
    "race1_figure8",
    "race3_figure8",
];

/// TOML text of a built-in task.
pub fn builtin_toml(name: &str) -> Option<&'static str> {
    match name {
        "hover1" => Some(include_str!("../configs/hover1.toml")),
        "hover3" => Some(include_str!("../configs/hover3.toml")),
        "race1" => Some(include_str!("../configs/race1.toml")),
        "race3" => Some(include_str!("../configs/race3.toml")),
        "race1_circle" => Some(include_str!("../configs/race1_circle.toml")),
        "race3_circle" => Some(include_str!("../configs/race3_circle.toml")),
        "race1_figure8" => Some(include_str!("../configs/race1_figure8.toml")),
        "race3_figure8" => Some(include_str!("../configs/race3_figure8.toml")),
        _ => None,
    }
}

/// Built-in track names.
pub const BUILTIN_TRACKS: [&str; 3] = ["circle", "figure8", "split_s"];

/// TOML text of a built-in track.
pub fn builtin_track_toml(name: &str) -> Option<&'static str> {
    match name {
        "circle" => Some(include_str!("../tracks/circle.toml")),
        "figure8" => Some(include_str!("../tracks/figure8.toml")),
        "split_s" => Some(include_str!("../tracks/split_s.toml")),
        _ => None,
    }
}

/// Where a task's or track's TOML text comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A built-in, by name.
    Builtin(&'static str),
    /// A file.
    File(PathBuf),
}

impl Source {
    /// How errors name it: `<builtin NAME>` or the path.
    pub fn label(&self) -> String {
        match self {
            Source::Builtin(name) => format!("<builtin {name}>"),
            Source::File(p) => p.display().to_string(),
        }
    }
}
