//! Task files as overlays, and `key.path=value` overrides.
//!
//! A task file may say `extends = "race3"`: a built-in task name, or a path relative to the
//! directory of the file that says it. The file then holds only the keys it changes: its tables
//! are merged into the base's, key by key and table by table, the overlay winning; arrays and
//! other values are replaced whole. Bases may extend further bases; a chain that comes back to
//! a file already in it is refused with the chain in the error. The resolved task
//! ([`crate::Task::to_toml`]) is the merged, validated whole and never holds `extends`.
//!
//! Overrides ([`Override`], `slung … --set sim.substeps=8`) are applied after the merge, in
//! order. A key path the schema does not have is refused by name when the result is read.
//!
//! ```
//! use slung_tasks::{builtin_toml, Task};
//! let dir = std::env::temp_dir().join(format!("slung-overlay-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let file = dir.join("race3_margin.toml");
//! std::fs::write(&file, "extends = \"race3\"\nname = \"race3_margin\"\n[task.race]\ntrain_gate_margin_m = 0.05\n").unwrap();
//! let t = slung_tasks::resolve_task(file.to_str().unwrap(), &[]).unwrap();
//! let r = t.race_config().unwrap();
//! assert_eq!((r.train_gate_margin_m, r.proximity_m), (0.05, 0.4)); // one key changed, the rest kept
//! assert!(!t.to_toml().contains("extends"));
//! ```

use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::builtins::{builtin_toml, Source, BUILTIN_NAMES};
use crate::TaskError;

/// Merges `overlay` into `base`: tables key by key (recursively), everything else (values,
/// arrays, a table replacing a value or the reverse) replaced whole by the overlay's.
///
/// ```
/// let mut base: toml::Table = toml::from_str("a = 1\n[t]\nx = 1\ny = [1, 2]\n").unwrap();
/// let over: toml::Table = toml::from_str("[t]\ny = [3]\nz = true\n").unwrap();
/// slung_tasks::overlay::merge(&mut base, over);
/// assert_eq!(base.to_string(), "a = 1\n\n[t]\nx = 1\ny = [3]\nz = true\n");
/// ```
pub fn merge(base: &mut toml::Table, overlay: toml::Table) {
    for (k, v) in overlay {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn parse_table(text: &str, label: &str) -> Result<toml::Table, TaskError> {
    text.parse::<toml::Table>()
        .map_err(|e| TaskError::parse(label, e))
}

fn identity(source: &Source) -> String {
    match source {
        Source::Builtin(name) => format!("<builtin {name}>"),
        Source::File(p) => std::fs::canonicalize(p)
            .unwrap_or_else(|_| p.clone())
            .display()
            .to_string(),
    }
}

/// Where `extends = "name"` in a task read from `from` points: a built-in name first, else a
/// path relative to the directory of `from` (of the working directory for text without a
/// file; built-ins may only extend built-ins).
fn base_source(name: &str, from: Option<&Source>, label: &str) -> Result<Source, TaskError> {
    if let Some(b) = BUILTIN_NAMES.iter().find(|n| **n == name) {
        return Ok(Source::Builtin(b));
    }
    let path = match from {
        Some(Source::Builtin(_)) => {
            return Err(TaskError::invalid(
                "extends",
                format!("{label}: a built-in task may only extend a built-in, not `{name}`"),
            ))
        }
        Some(Source::File(p)) => p.parent().unwrap_or_else(|| Path::new("")).join(name),
        None => PathBuf::from(name),
    };
    if path.is_file() {
        Ok(Source::File(path))
    } else {
        Err(TaskError::invalid(
            "extends",
            format!(
                "{label}: `{name}` is neither a built-in task ({}) nor a file ({} not found)",
                BUILTIN_NAMES.join(", "),
                path.display()
            ),
        ))
    }
}

/// Reads a task's TOML table from `source`, with its `extends` chain merged in.
pub fn load(source: &Source) -> Result<toml::Table, TaskError> {
    load_chain(source, &mut Vec::new())
}

/// Parses task TOML text not read from a file (`extends` then names a built-in or a path
/// relative to the working directory), with its `extends` chain merged in.
pub fn load_text(text: &str, label: &str) -> Result<toml::Table, TaskError> {
    let table = parse_table(text, label)?;
    resolve_extends(table, None, label, &mut Vec::new())
}

fn load_chain(source: &Source, chain: &mut Vec<String>) -> Result<toml::Table, TaskError> {
    let id = identity(source);
    if chain.contains(&id) {
        chain.push(id);
        return Err(TaskError::ExtendsCycle {
            chain: chain.join(" → "),
        });
    }
    chain.push(id);
    let label = source.label();
    let text = match source {
        Source::Builtin(name) => builtin_toml(name)
            .ok_or_else(|| TaskError::UnknownBuiltin(name.to_string()))?
            .to_string(),
        Source::File(p) => std::fs::read_to_string(p).map_err(|e| TaskError::Io {
            path: label.clone(),
            source: e,
        })?,
    };
    let table = parse_table(&text, &label)?;
    resolve_extends(table, Some(source), &label, chain)
}

fn resolve_extends(
    mut table: toml::Table,
    from: Option<&Source>,
    label: &str,
    chain: &mut Vec<String>,
) -> Result<toml::Table, TaskError> {
    let Some(ext) = table.remove("extends") else {
        return Ok(table);
    };
    let toml::Value::String(name) = ext else {
        return Err(TaskError::invalid(
            "extends",
            format!("{label}: must be a string naming a built-in task or a task file"),
        ));
    };
    let mut base = load_chain(&base_source(&name, from, label)?, chain)?;
    merge(&mut base, table);
    Ok(base)
}

/// One `key.path=value` override, applied after the `extends` merge.
///
/// The value is read as a TOML value (number, bool, quoted string, array, inline table); a
/// bare word that is not valid TOML is taken as a string, so `sim.integrator=euler` works.
///
/// ```
/// use slung_tasks::Override;
/// let o = Override::parse("task.race.train_gate_margin_m=0.05").unwrap();
/// assert_eq!(o.path, ["task", "race", "train_gate_margin_m"]);
/// assert_eq!(o.value, toml::Value::Float(0.05));
/// assert_eq!(Override::parse("sim.integrator=euler").unwrap().value, toml::Value::String("euler".into()));
/// assert_eq!(Override::parse("sim.substeps=8").unwrap().value, toml::Value::Integer(8));
/// assert!(Override::parse("no_equals_sign").is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The key path, e.g. `["sim", "substeps"]`.
    pub path: Vec<String>,
    /// The value to set.
    pub value: toml::Value,
}

impl Override {
    /// Parses `key.path=value`.
    pub fn parse(text: &str) -> Result<Self, TaskError> {
        let bad = |reason: &str| TaskError::Override {
            text: text.to_string(),
            reason: reason.to_string(),
        };
        let (key, value) = text
            .split_once('=')
            .ok_or_else(|| bad("expected key.path=value"))?;
        let path: Vec<String> = key
            .trim()
            .split('.')
            .map(|k| k.trim().to_string())
            .collect();
        if path.iter().any(|k| k.is_empty()) {
            return Err(bad("empty key in the key path"));
        }
        if path[0] == "extends" {
            return Err(bad("`extends` cannot be overridden"));
        }
        let value = value.trim();
        let value = match format!("v = {value}").parse::<toml::Table>() {
            Ok(mut t) => t.remove("v").expect("parsed `v = …`"),
            Err(_) => toml::Value::String(value.to_string()),
        };
        Ok(Self { path, value })
    }

    /// The dotted key path.
    pub fn key(&self) -> String {
        self.path.join(".")
    }

    /// Sets the value in `table`, creating the tables on the way; refuses to descend into a
    /// key that holds a value rather than a table.
    pub fn apply(&self, table: &mut toml::Table) -> Result<(), TaskError> {
        let (leaf, parents) = self.path.split_last().expect("a key path is never empty");
        let mut t = table;
        for (depth, k) in parents.iter().enumerate() {
            let entry = t
                .entry(k.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = match entry {
                toml::Value::Table(inner) => inner,
                _ => {
                    return Err(TaskError::Override {
                        text: format!("{}={}", self.key(), self.value),
                        reason: format!("`{}` is not a table", self.path[..=depth].join(".")),
                    })
                }
            };
        }
        t.insert(leaf.clone(), self.value.clone());
        Ok(())
    }
}

impl FromStr for Override {
    type Err = TaskError;
    fn from_str(s: &str) -> Result<Self, TaskError> {
        Self::parse(s)
    }
}
