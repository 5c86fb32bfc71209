//! Contracts of the resolver, overlays (`extends`), overrides (`key.path=value`) and the
//! kind-specific fields: what resolves to what, and what is refused with which name.

use std::path::{Path, PathBuf};

use slung_tasks::config::TaskKindConfig;
use slung_tasks::{
    builtin_toml, resolve_task, resolve_task_config, Override, Task, TaskError, BUILTIN_NAMES,
};

/// A fresh directory for one test's files.
fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slung-overlay-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn set(list: &[&str]) -> Vec<Override> {
    list.iter().map(|s| Override::parse(s).unwrap()).collect()
}

/// An overlay resolves to exactly the task written out in full (same TOML, same config).
#[test]
fn an_overlay_equals_the_hand_written_full_config() {
    let dir = scratch_dir("full");
    let overlay = write(
        &dir,
        "race3_margin.toml",
        "extends = \"race3\"\nname = \"race3_margin\"\n[task.race]\ntrain_gate_margin_m = 0.05\n\
         [task.race.curriculum]\nramp_steps = 5000\n[reward]\nlap_bonus = 20.0\n",
    );
    let full = builtin_toml("race3")
        .unwrap()
        .replace("name = \"race3\"", "name = \"race3_margin\"")
        .replace(
            "proximity_m = 0.4",
            "proximity_m = 0.4\ntrain_gate_margin_m = 0.05",
        )
        .replace("ramp_steps = 20000", "ramp_steps = 5000")
        .replace("lap_bonus = 10.0", "lap_bonus = 20.0");
    let a = resolve_task(&overlay, &[]).unwrap();
    let b = Task::from_toml_str(&full, "full").unwrap();
    assert_eq!(a.config(), b.config());
    assert_eq!(a.to_toml(), b.to_toml());
    assert!(!a.to_toml().contains("extends"));
    // The keys not named are the base's.
    let base = Task::builtin("race3").unwrap();
    assert_eq!(
        a.race_config().unwrap().distributed_init,
        base.race_config().unwrap().distributed_init
    );
}

/// Chains: a file extends a file that extends a built-in; each layer wins over the one below,
/// tables merge key by key, arrays are replaced whole; paths are relative to the file that
/// names them, not to the working directory.
#[test]
fn chains_merge_layer_by_layer_with_paths_relative_to_each_file() {
    let dir = scratch_dir("chain");
    write(
        &dir,
        "bases/hover_base.toml",
        "extends = \"hover3\"\nname = \"base\"\n[sim]\nsubsteps = 4\n[task.hover]\ngoal = [1.0, 1.0, 4.0]\n[reset.train]\nmax_speed = 1.0\n",
    );
    let top = write(
        &dir,
        "top/hover_top.toml",
        "extends = \"../bases/hover_base.toml\"\nname = \"top\"\n[sim]\nepisode_seconds = 4.0\n\
         [task.hover]\ngoal = [0.0, 2.0, 3.0]\n[reset.train]\nquad_rate = 0.25\n",
    );
    let t = resolve_task(&top, &[]).unwrap();
    let c = t.config();
    assert_eq!(c.name, "top");
    assert_eq!((c.sim.substeps, c.sim.episode_seconds), (4, 4.0));
    let TaskKindConfig::Hover(h) = &c.task else {
        panic!("a hover task")
    };
    assert_eq!(h.hover.goal, [0.0, 2.0, 3.0]);
    assert_eq!(
        (h.reset.train.max_speed, h.reset.train.quad_rate),
        (1.0, 0.25)
    );
    // The untouched eval distribution is hover3's.
    let hover3 = Task::builtin("hover3").unwrap();
    let TaskKindConfig::Hover(h3) = &hover3.config().task else {
        panic!()
    };
    assert_eq!(h.reset.eval, h3.reset.eval);
    // The same file through Task::from_toml_file.
    assert_eq!(Task::from_toml_file(&top).unwrap().to_toml(), t.to_toml());
}

/// An `extends` cycle is refused, naming the chain.
#[test]
fn cycles_are_refused_with_the_chain() {
    let dir = scratch_dir("cycle");
    write(&dir, "a.toml", "extends = \"b.toml\"\nname = \"a\"\n");
    write(&dir, "b.toml", "extends = \"c.toml\"\n");
    write(&dir, "c.toml", "extends = \"a.toml\"\n");
    let e = resolve_task(dir.join("a.toml").to_str().unwrap(), &[]).unwrap_err();
    assert!(matches!(e, TaskError::ExtendsCycle { .. }), "{e}");
    let msg = e.to_string();
    for f in ["a.toml", "b.toml", "c.toml"] {
        assert!(msg.contains(f), "{msg}");
    }
    write(&dir, "self.toml", "extends = \"self.toml\"\n");
    let e = resolve_task(dir.join("self.toml").to_str().unwrap(), &[]).unwrap_err();
    assert!(matches!(e, TaskError::ExtendsCycle { .. }), "{e}");
}

/// A base that does not exist is named, with the built-ins.
#[test]
fn a_missing_base_is_named() {
    let dir = scratch_dir("missing");
    let f = write(&dir, "x.toml", "extends = \"nowhere.toml\"\n");
    let e = resolve_task(&f, &[]).unwrap_err().to_string();
    assert!(e.contains("nowhere.toml") && e.contains("race3"), "{e}");
}

/// `--set` overrides apply after the merge: numbers, bare words as strings, nested keys,
/// tables that the file does not have yet.
#[test]
fn overrides_apply_after_the_merge() {
    let t = resolve_task(
        "race3",
        &set(&[
            "sim.substeps=8",
            "sim.integrator=euler",
            "task.race.train_gate_margin_m=0.05",
            "task.race.progress_to=opening",
            "reward.lap_bonus=2",
            "observation.previous_action=true",
        ]),
    )
    .unwrap();
    let c = t.config();
    assert_eq!(c.sim.substeps, 8);
    assert_eq!(c.sim.integrator, slung_dynamics::Integrator::Euler);
    let r = t.race_config().unwrap();
    assert_eq!(r.train_gate_margin_m, 0.05);
    assert_eq!(r.progress_to, slung_tasks::race::ProgressTarget::Opening);
    let TaskKindConfig::Race(rt) = &c.task else {
        panic!()
    };
    assert_eq!(rt.reward.lap_bonus, 2.0);
    assert_eq!(t.obs_dim(), 60 + 12);
    // Overrides win over an overlay's own values, in order.
    let dir = scratch_dir("set");
    let f = write(&dir, "o.toml", "extends = \"race3\"\n[sim]\nsubsteps = 4\n");
    let c = resolve_task_config(&f, &set(&["sim.substeps=6", "sim.substeps=3"])).unwrap();
    assert_eq!(c.sim.substeps, 3);
}

/// A key path that the schema does not have is refused by name, from an override or a file.
#[test]
fn unknown_keys_are_refused_by_name() {
    let e = resolve_task("race3", &set(&["sim.substepz=3"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("substepz"), "{e}");
    let e = resolve_task("race3", &set(&["task.race.start.cone=3"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cone"), "{e}");
    let e = resolve_task("hover1", &set(&["sim.substeps.x=3"]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("sim.substeps") && e.contains("not a table"),
        "{e}"
    );
    let dir = scratch_dir("unknown");
    let f = write(
        &dir,
        "u.toml",
        "extends = \"hover1\"\n[sim]\ncontrol_hz = 50\n",
    );
    let e = resolve_task(&f, &[]).unwrap_err().to_string();
    assert!(e.contains("control_hz"), "{e}");
    // A nested unknown key: named with its full path, and no second, wrong path after it
    // (toml's own "in `key`" trailer).
    let f = write(
        &dir,
        "t.toml",
        "extends = \"race1\"\n[task.race.track]\nbogus = 1\n",
    );
    let e = resolve_task(&f, &[]).unwrap_err().to_string();
    assert!(
        e.contains("task.race.track") && e.contains("unknown field `bogus`"),
        "{e}"
    );
    assert!(!e.contains("in `"), "{e}");
    // Two kinds in one task (an overlay of a race task adding [task.hover]).
    let f = write(
        &dir,
        "k.toml",
        "extends = \"race1\"\n[task.hover]\ngoal = [0.0, 0.0, 5.0]\n",
    );
    let e = resolve_task(&f, &[]).unwrap_err().to_string();
    assert!(
        e.contains("[task.hover] and [task.race]") && e.contains("exactly one kind"),
        "{e}"
    );
    assert!(Override::parse("sim.substeps").is_err());
    assert!(Override::parse("=3").is_err());
}

/// Fields of the other kind are refused by name; the serialized task holds only its kind's.
#[test]
fn fields_of_the_other_kind_are_refused_by_name() {
    let cases = [
        (
            "hover1",
            "reward.lap_bonus=1.0",
            "reward.lap_bonus",
            "hover",
        ),
        ("hover3", "reward.progress=1.0", "reward.progress", "hover"),
        (
            "hover1",
            "reward.body_rate_penalty=0.0",
            "reward.body_rate_penalty",
            "hover",
        ),
        ("race3", "reward.position=1.0", "reward.position", "race"),
        (
            "race1",
            "reward.quad_velocity=0.25",
            "reward.quad_velocity",
            "race",
        ),
        ("race3", "reset.train.max_speed=0.5", "reset.train", "race"),
    ];
    for (task, o, field, kind) in cases {
        let e = resolve_task(task, &set(&[o])).unwrap_err();
        assert!(
            matches!(&e, TaskError::NotForKind { field: f, kind: k, .. } if f == field && *k == kind),
            "{task} {o}: {e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("{field}: means nothing for a {kind} task")),
            "{msg}"
        );
    }
    // Crash terms are shared.
    resolve_task("hover1", &set(&["reward.crash_base=1.0"])).unwrap();
    resolve_task("race1", &set(&["reward.crash_base=1.0"])).unwrap();
    let race_only = ["progress", "gate_bonus", "lap_bonus", "body_rate_penalty"];
    let hover_only = [
        "position",
        "velocity",
        "attitude",
        "body_rate",
        "quad_velocity",
    ];
    for name in BUILTIN_NAMES {
        let t = Task::builtin(name).unwrap();
        let table: toml::Table = t.to_toml().parse().unwrap();
        let reward = table["reward"].as_table().unwrap();
        let mut keys: Vec<&str> = reward.keys().map(String::as_str).collect();
        keys.sort_unstable();
        let mut want: Vec<&str> = if name.starts_with("race") {
            race_only.to_vec()
        } else {
            hover_only.to_vec()
        };
        want.extend(["crash_base", "crash_per_mps"]);
        want.sort_unstable();
        assert_eq!(keys, want, "{name}");
        assert_eq!(
            table.contains_key("reset"),
            name.starts_with("hover"),
            "{name}"
        );
    }
}

/// Defaults of the split reward and start tables are the ones before the split.
#[test]
fn defaults_are_unchanged() {
    let hover = Task::from_toml_str("name = 'h'\nsystem = 'hover1'\n[task.hover]\n", "h").unwrap();
    let TaskKindConfig::Hover(h) = &hover.config().task else {
        panic!()
    };
    let w = h.reward;
    assert_eq!(
        [
            w.position,
            w.velocity,
            w.attitude,
            w.body_rate,
            w.quad_velocity
        ],
        [1.0, 0.5, 0.25, 0.1, 0.25]
    );
    assert_eq!(
        (
            hover.config().crash.crash_per_mps,
            hover.config().crash.crash_base
        ),
        (10.0, 0.0)
    );
    let s = h.reset.train;
    assert_eq!(
        [
            s.position_range,
            s.max_speed,
            s.single_link_tilt_deg,
            s.cone_min_deg,
            s.cone_max_deg
        ],
        [2.0, 0.5, 20.0, 20.0, 40.0]
    );
    assert_eq!(
        [
            s.azimuth_jitter_deg,
            s.quad_tilt_deg,
            s.quad_yaw_deg,
            s.quad_rate
        ],
        [10.0, 10.0, 30.0, 0.5]
    );
    assert_eq!(h.reset.eval, h.reset.train);
    let race = Task::from_toml_str(
        "name = 'r'\nsystem = 'race1'\n[task.race]\ntrack = 'circle'\n",
        "r",
    )
    .unwrap();
    let TaskKindConfig::Race(r) = &race.config().task else {
        panic!()
    };
    let w = r.reward;
    assert_eq!(
        [w.progress, w.gate_bonus, w.lap_bonus, w.body_rate_penalty],
        [1.0, 0.0, 10.0, 0.0]
    );
    assert_eq!(race.config().crash.crash_per_mps, 10.0);
}

/// The resolved TOML is a fixed point: reading it back gives the same task and the same text.
#[test]
fn the_resolved_toml_reads_back_to_itself() {
    for name in BUILTIN_NAMES {
        let t = Task::builtin(name).unwrap();
        let back = Task::from_toml_str(t.to_toml(), name).unwrap();
        assert_eq!(back.config(), t.config(), "{name}");
        assert_eq!(back.to_toml(), t.to_toml(), "{name}");
    }
}

/// The task text shipped with each policy is in the resolved form (what `slung train` writes
/// into the ONNX metadata) and reads back to itself.
#[test]
fn shipped_policy_tasks_are_in_the_resolved_form() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../policies");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if !p.to_string_lossy().ends_with(".task.toml") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let t = Task::from_toml_str(&text, &p.display().to_string())
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(t.to_toml(), text, "{}", p.display());
        seen += 1;
    }
    assert!(seen >= 4, "found {seen} policy task files");
}

/// One resolver: a built-in name first, else a file; unknown names list the built-ins, a
/// missing path says so.
#[test]
fn the_resolver_tries_builtins_then_files() {
    let e = resolve_task("hover9", &[]).unwrap_err();
    assert!(matches!(e, TaskError::UnknownBuiltin(_)), "{e}");
    assert!(e.to_string().contains(&BUILTIN_NAMES.join(", ")), "{e}");
    let e = resolve_task("no/such/file.toml", &[]).unwrap_err();
    assert!(
        matches!(&e, TaskError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound),
        "{e}"
    );
    let e = slung_tasks::resolve_track("oval").unwrap_err().to_string();
    assert!(e.contains("oval") && e.contains("split_s"), "{e}");
    assert_eq!(
        Task::resolve("race1").unwrap().to_toml(),
        Task::builtin("race1").unwrap().to_toml()
    );
}

/// The built-in tasks on other tracks are overlays of race1 / race3: each resolves to its base
/// with only the name and the track changed.
#[test]
fn builtin_track_variants_are_their_base_on_another_track() {
    for n in [1, 3] {
        for track in ["circle", "figure8"] {
            let name = format!("race{n}_{track}");
            let text = builtin_toml(&name).unwrap();
            assert!(text.contains(&format!("extends = \"race{n}\"")), "{name}");
            let full = builtin_toml(&format!("race{n}"))
                .unwrap()
                .replace(
                    &format!("name = \"race{n}\""),
                    &format!("name = \"{name}\""),
                )
                .replace("track = \"split_s\"", &format!("track = \"{track}\""));
            let want = Task::from_toml_str(&full, "full").unwrap();
            let got = Task::builtin(&name).unwrap();
            assert_eq!(got.to_toml(), want.to_toml(), "{name}");
        }
    }
}
