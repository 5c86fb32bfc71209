//! A whole task configuration, and its TOML form.
//!
//! In the TOML the tables are `name`, `system`, `[sim]`, `[arena]`, `[task.hover]` or
//! `[task.race]`, `[reward]`, `[reset]` (hover only) and `[observation]`. `[reward]` holds the
//! shared crash and physical-flight terms and the kind's own weights; a key that exists only for the other kind
//! (e.g. `lap_bonus` in a hover task, `position` or `[reset.train]` in a race task) is refused
//! by name, as unknown keys are. The serialized form ([`crate::Task::to_toml`]) holds exactly
//! the fields meaningful for the kind, with every default filled in.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::arena::ArenaConfig;
use crate::config::{CrashReward, ObservationConfig, PhysicalReward, SimConfig, SystemChoice};
use crate::hover::{HoverConfig, HoverReward, HoverTaskConfig, ResetConfig};
use crate::race::{RaceConfig, RaceReward, RaceTaskConfig};
use crate::TaskError;

/// A whole task configuration, as written in TOML.
///
/// ```
/// let cfg: slung_tasks::TaskConfig = toml::from_str(r#"
///     name = "mine"
///     system = "hover1"
///     [task.hover]
///     goal = [0.0, 0.0, 4.0]
/// "#).unwrap();
/// assert_eq!(cfg.sim.substeps, 2);
/// assert!(toml::from_str::<slung_tasks::TaskConfig>("name = 'x'\nsystem = 'hover1'\ncolour = 1\n[task.hover]\n").is_err());
/// // A race-only reward term means nothing for a hover task.
/// let e = toml::from_str::<slung_tasks::TaskConfig>(
///     "name = 'x'\nsystem = 'hover1'\n[task.hover]\n[reward]\nlap_bonus = 1.0\n",
/// ).unwrap_err();
/// assert!(e.to_string().contains("reward.lap_bonus: means nothing for a hover task"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TaskConfig {
    /// Task name (reported in logs and eval output).
    pub name: String,
    /// The system flown.
    pub system: SystemChoice,
    /// `[sim]`: timing.
    pub sim: SimConfig,
    /// `[arena]`: arena bounds (a race task's track replaces them).
    pub arena: ArenaConfig,
    /// The kind of task and its own tables.
    pub task: TaskKindConfig,
    /// The crash terms of `[reward]`.
    pub crash: CrashReward,
    /// The physical-flight penalties of `[reward]` (link compression and excess tension,
    /// command changes), shared by every kind; off by default.
    pub physical: PhysicalReward,
    /// `[observation]`: extra observation terms appended after the task's own layout.
    pub observation: ObservationConfig,
}

/// Which task, with its own tables.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskKindConfig {
    /// Bring the payload to a goal and hover there.
    Hover(HoverTaskConfig),
    /// Race the payload through the gates of a track.
    Race(RaceTaskConfig),
}

impl TaskKindConfig {
    /// `"hover"` or `"race"`, as in `[task.hover]` / `[task.race]`.
    pub fn name(&self) -> &'static str {
        match self {
            TaskKindConfig::Hover(_) => "hover",
            TaskKindConfig::Race(_) => "race",
        }
    }
}

impl TaskConfig {
    /// Checks every value; errors name the field.
    pub fn validate(&self) -> Result<(), TaskError> {
        if self.name.trim().is_empty() {
            return Err(TaskError::invalid("name", "must not be empty"));
        }
        self.sim.validate("sim")?;
        self.arena.validate("arena")?;
        self.crash.validate("reward")?;
        self.physical.validate("reward")?;
        match &self.task {
            TaskKindConfig::Hover(h) => h.validate(&self.arena),
            TaskKindConfig::Race(r) => r.validate(),
        }
    }

    /// Builds a config from a parsed TOML table (after `extends` and overrides are applied:
    /// see [`crate::overlay`]). Unknown keys and keys of the other kind are refused by name;
    /// `source_name` appears in the errors.
    pub fn from_table(table: toml::Table, source_name: &str) -> Result<Self, TaskError> {
        if let Some(toml::Value::Table(kinds)) = table.get("task") {
            if kinds.len() > 1 {
                let names: Vec<String> = kinds.keys().map(|k| format!("[task.{k}]")).collect();
                return Err(TaskError::parse(
                    source_name,
                    format!(
                        "task: {} given: a task is exactly one kind (hover or race), and an \
                         overlay cannot change its parent's",
                        names.join(" and ")
                    ),
                ));
            }
        }
        let file: TaskFile =
            deserialize_table(table, "").map_err(|m| TaskError::parse(source_name, m))?;
        file.into_config().map_err(|e| match e {
            FileError::NotForKind { field, kind } => TaskError::NotForKind {
                source_name: source_name.to_string(),
                field,
                kind,
            },
            FileError::Message(m) => TaskError::parse(source_name, m),
        })
    }
}

/// The TOML form as read: `[reward]` and `[reset]` are kept as tables until the kind is known.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    name: String,
    system: SystemChoice,
    #[serde(default)]
    sim: SimConfig,
    #[serde(default)]
    arena: ArenaConfig,
    task: KindTable,
    #[serde(default)]
    reward: toml::Table,
    #[serde(default)]
    reset: Option<toml::Table>,
    #[serde(default)]
    observation: ObservationConfig,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum KindTable {
    Hover(HoverConfig),
    Race(RaceConfig),
}

enum FileError {
    NotForKind { field: String, kind: &'static str },
    Message(String),
}

/// Deserializes `table`; an error reads `prefix.path: message` (the parts that are not empty).
/// The message alone: toml's Display adds an "in `key`" line of its own, whose path is not the
/// one the error concerns.
fn deserialize_table<T: serde::de::DeserializeOwned>(
    table: toml::Table,
    prefix: &str,
) -> Result<T, String> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().message().to_string();
        let at = match (prefix, path.as_str()) {
            (p, "." | "") => p.to_string(),
            ("", q) => q.to_string(),
            (p, q) => format!("{p}.{q}"),
        };
        if at.is_empty() {
            inner
        } else {
            format!("{at}: {inner}")
        }
    })
}

fn sub_table<T: serde::de::DeserializeOwned>(
    table: toml::Table,
    prefix: &str,
) -> Result<T, FileError> {
    deserialize_table(table, prefix).map_err(FileError::Message)
}

impl TaskFile {
    fn into_config(self) -> Result<TaskConfig, FileError> {
        let (mut crash, mut physical, mut own) =
            (toml::Table::new(), toml::Table::new(), toml::Table::new());
        for (k, v) in self.reward {
            if CrashReward::KEYS.contains(&k.as_str()) {
                crash.insert(k, v);
            } else if PhysicalReward::KEYS.contains(&k.as_str()) {
                physical.insert(k, v);
            } else {
                own.insert(k, v);
            }
        }
        let crash: CrashReward = sub_table(crash, "reward")?;
        let physical: PhysicalReward = sub_table(physical, "reward")?;
        let not_for = |field: String, kind| FileError::NotForKind { field, kind };
        let task = match self.task {
            KindTable::Hover(hover) => {
                if let Some(k) = own.keys().find(|k| RaceReward::KEYS.contains(&k.as_str())) {
                    return Err(not_for(format!("reward.{k}"), "hover"));
                }
                let reward: HoverReward = sub_table(own, "reward")?;
                let reset: ResetConfig = match self.reset {
                    Some(t) => sub_table(t, "reset")?,
                    None => ResetConfig::default(),
                };
                TaskKindConfig::Hover(HoverTaskConfig {
                    hover,
                    reward,
                    reset,
                })
            }
            KindTable::Race(race) => {
                if let Some(k) = own.keys().find(|k| HoverReward::KEYS.contains(&k.as_str())) {
                    return Err(not_for(format!("reward.{k}"), "race"));
                }
                if let Some(t) = &self.reset {
                    let field = match t.keys().next() {
                        Some(k) => format!("reset.{k}"),
                        None => "reset".to_string(),
                    };
                    return Err(not_for(field, "race"));
                }
                let reward: RaceReward = sub_table(own, "reward")?;
                TaskKindConfig::Race(RaceTaskConfig { race, reward })
            }
        };
        Ok(TaskConfig {
            name: self.name,
            system: self.system,
            sim: self.sim,
            arena: self.arena,
            task,
            crash,
            physical,
            observation: self.observation,
        })
    }
}

impl<'de> Deserialize<'de> for TaskConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        TaskFile::deserialize(d)?
            .into_config()
            .map_err(|e| match e {
                FileError::NotForKind { field, kind } => {
                    D::Error::custom(format!("{field}: means nothing for a {kind} task"))
                }
                FileError::Message(m) => D::Error::custom(m),
            })
    }
}

/// The TOML form as written: the fields meaningful for the kind, in the order of the file.
#[derive(Serialize)]
struct TaskFileOut<'a> {
    name: &'a str,
    system: &'a SystemChoice,
    sim: &'a SimConfig,
    arena: &'a ArenaConfig,
    task: KindOut<'a>,
    reward: RewardOut<'a>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reset: Option<&'a ResetConfig>,
    #[serde(skip_serializing_if = "ObservationConfig::is_default")]
    observation: &'a ObservationConfig,
}

#[derive(Serialize)]
#[serde(rename_all = "snake_case")]
enum KindOut<'a> {
    Hover(&'a HoverConfig),
    Race(&'a RaceConfig),
}

#[derive(Serialize)]
#[serde(untagged)]
enum RewardOut<'a> {
    Hover {
        #[serde(flatten)]
        own: &'a HoverReward,
        #[serde(flatten)]
        crash: &'a CrashReward,
        #[serde(flatten)]
        physical: &'a PhysicalReward,
    },
    Race {
        #[serde(flatten)]
        crash: &'a CrashReward,
        #[serde(flatten)]
        own: &'a RaceReward,
        #[serde(flatten)]
        physical: &'a PhysicalReward,
    },
}

impl Serialize for TaskConfig {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (task, reward, reset) = match &self.task {
            TaskKindConfig::Hover(h) => (
                KindOut::Hover(&h.hover),
                RewardOut::Hover {
                    own: &h.reward,
                    crash: &self.crash,
                    physical: &self.physical,
                },
                Some(&h.reset),
            ),
            TaskKindConfig::Race(r) => (
                KindOut::Race(&r.race),
                RewardOut::Race {
                    crash: &self.crash,
                    own: &r.reward,
                    physical: &self.physical,
                },
                None,
            ),
        };
        TaskFileOut {
            name: &self.name,
            system: &self.system,
            sim: &self.sim,
            arena: &self.arena,
            task,
            reward,
            reset,
            observation: &self.observation,
        }
        .serialize(s)
    }
}
