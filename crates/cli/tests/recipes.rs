//! The shipped recipes' task files are overlays that resolve to exactly the tasks the shipped
//! policies carry: for each policy in `policies/recipes/final.toml`, its final overlay resolved
//! (`extends` chains merged, defaults filled in) equals the `slung.task` metadata of
//! `policies/NAME.onnx`, field for field, and `policies/NAME.task.toml` is that metadata's
//! text. An entry may be a table `{ overlay, set }`: the overlay with the overrides its recipe
//! sets on it. Every other overlay under `policies/recipes/` resolves to a valid task.

use std::path::{Path, PathBuf};

use slung_policy_runtime::Policy;
use slung_tasks::{registry::resolve_task_text, resolve_task, resolve_task_config, Override};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `(policy name, overlay path, overrides)` of each entry of `policies/recipes/final.toml`.
fn final_overlays() -> Vec<(String, PathBuf, Vec<Override>)> {
    let dir = root().join("policies/recipes");
    let text = std::fs::read_to_string(dir.join("final.toml")).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    table
        .into_iter()
        .map(|(name, v)| match v {
            toml::Value::String(path) => (name, dir.join(path), Vec::new()),
            toml::Value::Table(t) => {
                let path = t["overlay"].as_str().expect("overlay path");
                let set = t.get("set").map_or(Vec::new(), |s| {
                    let list = s.as_array().expect("set: a list");
                    list.iter()
                        .map(|x| Override::parse(x.as_str().unwrap()).unwrap())
                        .collect()
                });
                (name, dir.join(path), set)
            }
            other => panic!("{name}: an overlay path or {{ overlay, set }}, got {other}"),
        })
        .collect()
}

#[test]
fn every_shipped_policy_has_a_final_overlay() {
    let names: Vec<String> = final_overlays().into_iter().map(|(n, ..)| n).collect();
    for p in ["hover1", "hover3", "race1", "race3"] {
        assert!(names.iter().any(|n| n == p), "{p} missing from final.toml");
    }
}

#[test]
fn final_overlays_resolve_to_the_shipped_policies_tasks() {
    for (name, overlay, set) in final_overlays() {
        let policy = Policy::load(root().join(format!("policies/{name}.onnx"))).unwrap();
        let meta = policy.metadata().get("slung.task").unwrap().clone();
        let shipped = resolve_task_text(&meta, &name, &[]).unwrap();
        let from_overlay = resolve_task(overlay.to_str().unwrap(), &set).unwrap();
        assert_eq!(
            from_overlay.config(),
            shipped.config(),
            "{} does not resolve to the task of policies/{name}.onnx",
            overlay.display()
        );
        assert_eq!(from_overlay.to_toml(), meta, "{name}: resolved TOML text");
        let file = std::fs::read_to_string(root().join(format!("policies/{name}.task.toml")));
        assert_eq!(
            file.unwrap(),
            meta,
            "policies/{name}.task.toml is not its metadata"
        );
    }
}

#[test]
fn every_recipe_overlay_resolves() {
    let mut n = 0;
    for dir in std::fs::read_dir(root().join("policies/recipes")).unwrap() {
        let dir = dir.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(&dir).unwrap() {
            let f = f.unwrap().path();
            // recipe.toml is a recipe (slung_train.recipe), not a task overlay.
            if f.extension().is_some_and(|e| e == "toml") && !f.ends_with("recipe.toml") {
                let cfg = resolve_task_config(f.to_str().unwrap(), &[]);
                let task = cfg.and_then(slung_tasks::Task::new);
                assert!(task.is_ok(), "{}: {}", f.display(), task.unwrap_err());
                n += 1;
            }
        }
    }
    assert!(n >= 10, "only {n} overlays found");
}
