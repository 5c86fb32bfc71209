"""(d) Train a few iterations, export to ONNX, compare torch with the exported graph and with
the Rust runtime; resume from a checkpoint; export a checkpoint alone."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from conftest import SLUNG_MISSING, rust_actions

pytest.importorskip("slung", reason=SLUNG_MISSING)
torch = pytest.importorskip("torch")
onnx = pytest.importorskip("onnx")
from onnx.reference import ReferenceEvaluator  # noqa: E402

from slung_train import export as slung_export  # noqa: E402
from slung_train import train as slung_train  # noqa: E402
from slung_train.env import SlungVecEnv  # noqa: E402
from training_support import ARGS, TOL, observations, resume, run, torch_actions  # noqa: E402, F401


def test_training_outputs(run):
    out, summary = run["out"], run["summary"]
    assert summary["iterations"] == 2 and summary["total_iterations"] == 2
    on_disk = json.loads((out / "train_summary.json").read_text())
    assert on_disk["iterations"] == 2
    for key in (
        "wall_time_s",
        "iteration_time_s",
        "env_step_time_s",
        "env_step_share",
        "collect_time_s",
        "learn_time_s",
    ):
        assert on_disk[key] > 0, key
    assert 0 < on_disk["env_step_share"] < 1
    assert (out / "model_0.pt").is_file() and (out / "model_1.pt").is_file()
    assert not list(out.glob("*.tmp")) and not list(out.glob(".*.tmp"))
    mode = slung_export.default_file_mode()
    for f in ("model_1.pt", "train_summary.json", "task.toml"):
        assert (out / f).stat().st_mode & 0o777 == mode, f"{f}: not the default file mode"
    assert list(out.glob("events.out.tfevents.*")), "no TensorBoard log"
    assert (out / "task.toml").read_text() == SlungVecEnv("hover1", num_envs=1).task_spec
    json.loads((out / "train_cfg.json").read_text())


def test_checkpoint_carries_slung_infos(run):
    saved = torch.load(run["out"] / "model_1.pt", weights_only=False)
    infos = saved["infos"]["slung"]
    assert saved["iter"] == 1 and infos["iterations"] == 2
    assert (infos["obs_dim"], infos["act_dim"]) == (18, 4)
    # The normalizer was trained (so the comparison below exercises it).
    assert int(saved["actor_state_dict"]["obs_normalizer.count"]) > 0


def test_onnx_file(run):
    path = run["onnx"]
    assert path.is_file()
    assert not path.with_name(path.name + ".data").exists()
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # one file, no leftovers
    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    assert all(t.data_location != onnx.TensorProto.EXTERNAL for t in model.graph.initializer)
    (inp,), (out,) = model.graph.input, model.graph.output
    assert (inp.name, out.name) == ("obs", "actions")
    for value, width in ((inp, 18), (out, 4)):
        tt = value.type.tensor_type
        assert tt.elem_type == onnx.TensorProto.FLOAT
        batch, feat = tt.shape.dim
        assert batch.dim_param and not batch.HasField("dim_value"), "batch must be symbolic"
        assert feat.dim_value == width
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["slung.task"] == SlungVecEnv("hover1", num_envs=1).task_spec
    assert meta["slung.task_name"] == "hover1"
    assert (meta["slung.obs_dim"], meta["slung.act_dim"], meta["slung.iterations"]) == ("18", "4", "2")
    assert "slung_train.train" in meta["slung.train_command"] and "--iterations 2" in meta["slung.train_command"]


def test_torch_matches_onnx_reference(run):
    obs = observations()
    want = torch_actions(run["out"] / "model_1.pt", obs)
    got = ReferenceEvaluator(str(run["onnx"])).run(None, {"obs": obs})[0]
    assert got.shape == (obs.shape[0], 4)
    assert np.max(np.abs(got - want)) <= TOL
    # Batch 1 works too (the batch is symbolic).
    one = ReferenceEvaluator(str(run["onnx"])).run(None, {"obs": obs[:1]})[0]
    assert np.max(np.abs(one - want[:1])) <= TOL


def test_torch_matches_rust_runtime(run, tmp_path):
    obs = observations()
    want = torch_actions(run["out"] / "model_1.pt", obs)
    obs_path = tmp_path / "obs.npy"
    np.save(obs_path, obs)
    got = rust_actions(run["onnx"], obs_path)
    assert got.shape == want.shape
    err = float(np.max(np.abs(got - want)))
    assert err <= TOL, f"Rust runtime differs from torch by {err}"


def test_export_checkpoint_alone(run, tmp_path):
    path = tmp_path / "again.onnx"
    assert slung_export.main([str(run["out"] / "model_1.pt"), "--out", str(path)]) == 0
    obs = observations(16)
    a = ReferenceEvaluator(str(path)).run(None, {"obs": obs})[0]
    b = ReferenceEvaluator(str(run["onnx"])).run(None, {"obs": obs})[0]
    np.testing.assert_array_equal(a, b)
    assert slung_export.summarize(path)["slung.iterations"] == "2"


def test_resume(run, tmp_path):
    ckpt = run["out"] / "model_1.pt"
    out = tmp_path / "resumed"
    summary = resume(ckpt, out, "--no-random-ep-len")
    assert summary["first_iteration"] == 2 and summary["iterations"] == 1 and summary["total_iterations"] == 3
    assert (out / "model_2.pt").is_file()
    saved = torch.load(out / "model_2.pt", weights_only=False)
    before = torch.load(ckpt, weights_only=False)
    assert saved["iter"] == 2
    # Training continued from the checkpoint: the normalizer kept counting.
    assert int(saved["actor_state_dict"]["obs_normalizer.count"]) > int(
        before["actor_state_dict"]["obs_normalizer.count"]
    )
    assert slung_export.summarize(out / "policy.onnx")["slung.iterations"] == "3"
    # The task came from the checkpoint.
    assert (out / "task.toml").read_text() == before["infos"]["slung"]["task_spec"]
    # The env's step counter (the race curriculum's clock) went on from the checkpoint's:
    # 2 iterations of 16 steps, then one more.
    assert before["infos"]["slung"]["env_steps_taken"] == 32
    assert saved["infos"]["slung"]["env_steps_taken"] == 48


def test_resume_of_an_older_checkpoint_restores_the_step_counter(run, tmp_path):
    # Checkpoints written before `env_steps_taken` existed: iterations run × rollout length.
    old = torch.load(run["out"] / "model_1.pt", weights_only=False)
    del old["infos"]["slung"]["env_steps_taken"]
    ckpt = tmp_path / "model_1.pt"
    torch.save(old, ckpt)
    resume(ckpt, tmp_path / "r", "--no-random-ep-len", "--no-export")
    saved = torch.load(tmp_path / "r" / "model_2.pt", weights_only=False)
    assert saved["infos"]["slung"]["env_steps_taken"] == 48


def test_resume_refuses_a_mismatched_task(run, tmp_path):
    with pytest.raises(SystemExit, match="obs/act sizes"):
        slung_train.main(
            [
                "--resume",
                str(run["out"] / "model_1.pt"),
                "--task",
                "hover3",
                "--iterations",
                "1",
                "--out",
                str(tmp_path / "x"),
                "--envs",
                "2",
                "--threads",
                "1",
            ]
        )


def test_std_bound_and_reset(run, tmp_path):
    """--reset-std sets the loaded actor's noise; --max-std bounds it, also on resume."""
    ckpt = run["out"] / "model_1.pt"
    out = tmp_path / "std"
    resume(ckpt, out, "--no-export", "--reset-std", "0.05", "--max-std", "0.08", "--gamma", "0.995")
    saved = torch.load(out / "model_2.pt", weights_only=False)
    std = saved["actor_state_dict"]["distribution.std_param"]
    before = torch.load(ckpt, weights_only=False)["actor_state_dict"]["distribution.std_param"]
    assert torch.all((before - 0.5).abs() < 0.1), before  # init std 0.5, two iterations
    assert torch.all((std - 0.05).abs() < 0.03), std
    actor_cfg = saved["infos"]["slung"]["train_cfg"]["actor"]
    assert actor_cfg["distribution_cfg"]["std_range"] == [1e-6, 0.08]
    assert saved["infos"]["slung"]["train_cfg"]["algorithm"]["gamma"] == 0.995
    actor, _ = slung_export.load_checkpoint(out / "model_2.pt")
    assert actor.distribution.std_range[1] == 0.08
    with pytest.raises(SystemExit, match="--reset-std needs"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "x"), "--reset-std", "0.1"])
    # One value per action dimension (hover1: roll, pitch, yaw rate, thrust), set before training.
    per_dim = tmp_path / "std_per_dim"
    resume(ckpt, per_dim, "--no-export", "--reset-std", "0.02,0.04,0.06,0.3", "--schedule", "fixed", "--lr", "1e-9")
    std = torch.load(per_dim / "model_2.pt", weights_only=False)["actor_state_dict"]["distribution.std_param"]
    assert torch.allclose(std, torch.tensor([0.02, 0.04, 0.06, 0.3]), atol=1e-4), std
    with pytest.raises(SystemExit, match="--reset-std has 2 values; the policy has 4 action dimensions"):
        resume(ckpt, tmp_path / "v", "--no-export", "--reset-std", "0.1,0.2")
    assert slung_train.parse_std("0.1,0.2") == [0.1, 0.2]
    for bad in ("0.1,x", "0.1,-1", "nan", ""):
        with pytest.raises(argparse.ArgumentTypeError, match="entry"):
            slung_train.parse_std(bad)
    with pytest.raises(SystemExit, match="--gamma must be in"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "z"), "--gamma", "1.5"])
    with pytest.raises(SystemExit, match="--max-std must be positive"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "y"), "--max-std", "0"])
    with pytest.raises(SystemExit, match="must be below --max-std"):
        slung_train.main(
            [*ARGS, "--iterations", "1", "--out", str(tmp_path / "w"), "--min-std", "0.1", "--max-std", "0.1"]
        )


def test_std_floor_holds_and_is_kept_on_resume(run, tmp_path):
    """--min-std floors the noise the actor samples with, even where the learnt std is below it, and a
    resume without the flag keeps the checkpoint's floor."""
    ckpt = run["out"] / "model_1.pt"
    out = tmp_path / "floor"
    resume(ckpt, out, "--no-export", "--reset-std", "0.01", "--min-std", "0.04", "--max-std", "0.08")
    saved = torch.load(out / "model_2.pt", weights_only=False)
    assert saved["infos"]["slung"]["train_cfg"]["actor"]["distribution_cfg"]["std_range"] == [0.04, 0.08]
    actor, _ = slung_export.load_checkpoint(out / "model_2.pt")
    assert actor.distribution.std_range == [0.04, 0.08]
    assert torch.all(actor.distribution.std_param < 0.04), "the reset put the learnt std below the floor"
    actor.distribution.update(torch.zeros(1, actor.distribution.std_param.numel()))
    assert torch.allclose(actor.distribution._distribution.stddev, torch.tensor(0.04)), "sampled below the floor"
    again = tmp_path / "floor2"
    resume(out / "model_2.pt", again, "--no-export")
    kept = torch.load(again / "model_3.pt", weights_only=False)
    assert kept["infos"]["slung"]["train_cfg"]["actor"]["distribution_cfg"]["std_range"] == [0.04, 0.08]


def test_fixed_schedule_keeps_the_given_rate_on_resume(run, tmp_path):
    """--schedule fixed --lr R: the resumed optimizer steps at R (not the loaded rate) and keeps it;
    the adaptive rule would have moved it by a factor 1.5 at every mini-batch."""
    ckpt = run["out"] / "model_1.pt"
    loaded = torch.load(ckpt, weights_only=False)["optimizer_state_dict"]["param_groups"][0]["lr"]
    out = tmp_path / "fixed"
    summary = resume(ckpt, out, "--no-export", "--schedule", "fixed", "--lr", "3e-6", iterations=2)
    assert loaded != 3e-6
    saved = torch.load(out / "model_3.pt", weights_only=False)
    assert [g["lr"] for g in saved["optimizer_state_dict"]["param_groups"]] == [3e-6]
    assert summary["final_learning_rate"] == 3e-6
    algo = saved["infos"]["slung"]["train_cfg"]["algorithm"]
    assert algo["schedule"] == "fixed" and algo["learning_rate"] == 3e-6
    with pytest.raises(SystemExit, match="--schedule fixed needs --lr"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "x"), "--schedule", "fixed"])
    with pytest.raises(SystemExit, match="--desired-kl must be positive"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "y"), "--desired-kl", "0"])


def test_scan_evaluates_and_reuses_reports(run, capsys):
    from conftest import slung_bin
    from slung_train import scan

    results = scan.main([str(run["out"]), "--every", "1", "--episodes", "2", "--slung", str(slung_bin()), "--best"])
    assert [it for it, _ in results] == [0, 1]
    assert all(rep["episodes"] == 2 and rep["task"] == "hover1" for _, rep in results)
    reports = sorted((run["out"] / "scan").glob("model_*.json"))
    assert len(reports) == 2
    stamp = [r.stat().st_mtime_ns for r in reports]
    again = scan.main([str(run["out"]), "--every", "1", "--episodes", "2", "--slung", str(slung_bin())])
    assert [r.stat().st_mtime_ns for r in reports] == stamp  # reused, not re-run
    assert [rep for _, rep in again] == [rep for _, rep in results]
    assert "best: " in capsys.readouterr().out
    with pytest.raises(SystemExit, match="no model_N.pt"):
        scan.main([str(run["out"]), "--from", "99"])
    # A failing eval (here: a task file that is not there) stops the scan with eval's own error.
    with pytest.raises(SystemExit, match=r"failed \(exit 1\):\n.*no_such_task.toml"):
        scan.main(
            [
                str(run["out"]),
                "--every",
                "1",
                "--episodes",
                "2",
                "--slung",
                str(slung_bin()),
                "--task",
                str(run["out"] / "no_such_task.toml"),
            ]
        )


def test_epochs_set_the_number_of_updates_per_iteration(run, tmp_path):
    """--epochs E --mini-batches B: each iteration takes E x B optimizer steps (Adam's step count)."""
    ckpt = run["out"] / "model_1.pt"
    before = torch.load(ckpt, weights_only=False)["optimizer_state_dict"]["state"][0]["step"]
    out = tmp_path / "epochs"
    resume(ckpt, out, "--no-export", "--epochs", "3", "--mini-batches", "2")
    saved = torch.load(out / "model_2.pt", weights_only=False)
    assert float(saved["optimizer_state_dict"]["state"][0]["step"]) - float(before) == 3 * 2
    assert saved["infos"]["slung"]["train_cfg"]["algorithm"]["num_learning_epochs"] == 3
    with pytest.raises(SystemExit, match="--epochs must be at least 1"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "x"), "--epochs", "0"])


def test_demo_starts_from_a_point_mass_file(tmp_path, capsys):
    """--demo loads a point-mass trajectory as training starts (race tasks only), records it in
    the checkpoint's command, and refuses a bad fraction, a hover task and a file without one."""
    samples = [
        {
            "time_s": 0.1 * k,
            "position_m": [-3.0 + k, 4.0, 1.5],
            "velocity_mps": [5.0, 0.0, 0.0],
            "thrust_acc_mps2": [3.0, 0.0, 12.0],
            "next_gate": 0,
        }
        for k in range(4)
    ]
    demo = tmp_path / "pm.json"
    demo.write_text(json.dumps({"laps": {"first": {"trajectory": samples}, "flying": {"trajectory": samples[:2]}}}))
    out = tmp_path / "demo"
    slung_train.main(
        [
            "--task",
            "race1",
            "--iterations",
            "1",
            "--envs",
            "8",
            "--steps-per-env",
            "16",
            "--threads",
            "1",
            "--out",
            str(out),
            "--no-export",
            "--demo",
            str(demo),
            "--demo-fraction",
            "0.5",
        ]
    )
    assert f"demo starts: 6 samples of {demo} (first, flying), 0.5 of the training resets" in capsys.readouterr().out
    infos = torch.load(out / "model_0.pt", map_location="cpu", weights_only=False)["infos"]["slung"]
    assert "--demo" in infos["train_command"]
    common = ["--iterations", "1", "--envs", "2", "--threads", "1", "--no-export", "--demo", str(demo)]
    with pytest.raises(SystemExit, match="--demo-fraction must be in"):
        slung_train.main(["--task", "race1", "--out", str(tmp_path / "a"), *common, "--demo-fraction", "1.5"])
    with pytest.raises(SystemExit, match="not a race task"):
        slung_train.main(["--task", "hover1", "--out", str(tmp_path / "b"), *common])
    slung_train.main(["--task", "race1", "--out", str(tmp_path / "g"), *common, "--demo-gates", "1"])
    assert f"demo starts: 6 samples of {demo} (first, flying, toward gates 1)" in capsys.readouterr().out
    with pytest.raises(SystemExit, match=r"no sample flies toward gates \[2\]"):
        slung_train.main(["--task", "race1", "--out", str(tmp_path / "h"), *common, "--demo-gates", "2"])
    with pytest.raises(SystemExit, match="cannot read it"):
        slung_train.main(["--task", "race1", "--out", str(tmp_path / "c"), *common[:-1], str(tmp_path / "none.json")])
