//! Task configuration: TOML with `deny_unknown_fields`, validated once when loaded; each
//! struct validates itself next to its definition.
//!
//! The tables shared by every task live here ([`TaskConfig`], [`SimConfig`], [`CrashReward`], [`PhysicalReward`],
//! [`ObservationConfig`], [`SystemChoice`]; the arena in [`crate::arena`]); each kind's own
//! tables live with the kind ([`crate::hover::config`], [`crate::race::config`]) and are
//! re-exported here.

mod name_or;
mod observation;
mod physical;
mod reward;
mod sim;
mod task_config;

pub use crate::arena::ArenaConfig;
pub use crate::hover::{HoverConfig, HoverReward, HoverTaskConfig, ResetConfig, StartConfig};
pub use crate::race::{
    CurriculumConfig, DistributedInitConfig, ProgressAtPassage, ProgressTarget, RaceConfig,
    RaceReward, RaceStartConfig, RaceTaskConfig, ReferenceConfig, TrackChoice,
};
pub use name_or::{InlineLabel, NameOr, SystemChoice};
pub use observation::ObservationConfig;
pub use physical::{PhysicalMeasure, PhysicalReward};
pub use reward::CrashReward;
pub use sim::SimConfig;
pub use task_config::{TaskConfig, TaskKindConfig};
