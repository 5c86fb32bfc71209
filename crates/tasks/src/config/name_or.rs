//! Values written either as a name (a preset, a built-in or a path) or as an inline table.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use slung_dynamics::{presets, SystemSpec};

use crate::TaskError;

/// A value written either as a name (a preset, a built-in or a file path) or as an inline table.
///
/// Serializes back to the same form; a table that does not parse reports which kind of table
/// it was (`system: …`, `track: …`).
#[derive(Debug, Clone, PartialEq)]
pub enum NameOr<T> {
    /// A name to resolve.
    Name(String),
    /// An inline table.
    Inline(Box<T>),
}

/// Label used in errors for an inline table of this type.
pub trait InlineLabel {
    /// E.g. `"system"`.
    const LABEL: &'static str;
}

impl InlineLabel for SystemSpec {
    const LABEL: &'static str = "system";
}

impl InlineLabel for crate::race::TrackSpec {
    const LABEL: &'static str = "track";
}

impl<T: Serialize> Serialize for NameOr<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            NameOr::Name(name) => s.serialize_str(name),
            NameOr::Inline(v) => v.serialize(s),
        }
    }
}

impl<'de, T: serde::de::DeserializeOwned + InlineLabel> Deserialize<'de> for NameOr<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) => Ok(NameOr::Name(s)),
            other => T::deserialize(other)
                .map(|v| NameOr::Inline(Box::new(v)))
                .map_err(|e| D::Error::custom(format!("{}: {e}", T::LABEL))),
        }
    }
}

/// The system flown: a preset name (`"hover3"`, one of [`slung_dynamics::presets::NAMES`]) or a
/// full [`SystemSpec`] table.
pub type SystemChoice = NameOr<SystemSpec>;

impl SystemChoice {
    /// The system spec this choice names.
    pub fn spec(&self) -> Result<SystemSpec, TaskError> {
        match self {
            NameOr::Name(name) => {
                presets::by_name(name).map_err(|e| TaskError::invalid("system", e.to_string()))
            }
            NameOr::Inline(s) => Ok((**s).clone()),
        }
    }
}
