"""Warm starts: `--init-from` another task's checkpoint (and a grown observation), an exported
ONNX policy read back and trained from (the critic first, at its own rate), and the KL anchor
to the start."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import SLUNG_MISSING

pytest.importorskip("slung", reason=SLUNG_MISSING)
torch = pytest.importorskip("torch")
onnx = pytest.importorskip("onnx")
from tensordict import TensorDict  # noqa: E402

from slung_train import export as slung_export  # noqa: E402
from slung_train import train as slung_train  # noqa: E402
from training_support import ARGS, TOL, observations, resume, run, torch_actions  # noqa: E402, F401


def test_init_from_warm_starts_another_task(run, tmp_path):
    """Progressive training: weights (and normalizer) come from the checkpoint, the iteration
    count and optimizer start fresh, the task is the new one."""
    ckpt = run["out"] / "model_1.pt"
    repo = Path(__file__).resolve().parents[2]
    task = repo / "policies" / "recipes" / "hover1" / "precise.toml"  # an overlay of hover1
    out = tmp_path / "warm"
    summary = slung_train.main(
        [
            "--init-from",
            str(ckpt),
            "--task",
            str(task),
            "--iterations",
            "1",
            "--out",
            str(out),
            "--envs",
            "8",
            "--steps-per-env",
            "16",
            "--threads",
            "1",
            "--no-export",
            "--set",
            "sim.substeps=4",
        ]
    )
    assert summary["first_iteration"] == 0 and summary["total_iterations"] == 1
    # --set is applied to the resolved task, which the run directory and the checkpoint carry.
    assert "substeps = 4" in (out / "task.toml").read_text()
    saved = torch.load(out / "model_0.pt", weights_only=False)
    before = torch.load(ckpt, weights_only=False)
    assert int(saved["actor_state_dict"]["obs_normalizer.count"]) > int(
        before["actor_state_dict"]["obs_normalizer.count"]
    )
    assert saved["infos"]["slung"]["init_from"] == str(ckpt)
    assert "position = 2.0" in saved["infos"]["slung"]["task_spec"]
    with pytest.raises(SystemExit, match="obs/act sizes"):
        slung_train.main(
            [
                "--init-from",
                str(ckpt),
                "--task",
                "hover3",
                "--iterations",
                "1",
                "--out",
                str(tmp_path / "y"),
                "--envs",
                "2",
                "--threads",
                "1",
            ]
        )


def test_init_from_grows_the_observation(tmp_path):
    """--grow-obs warm-starts a task whose observation appends entries (race `observe_gates`):
    the grown actor acts exactly as the old one, whatever the new entries hold, and the new
    entries' normalizer statistics come from the loaded policy's own rollouts."""
    base = tmp_path / "one"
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
            str(base),
            "--no-export",
        ]
    )
    ckpt = base / "model_0.pt"
    repo = Path(__file__).resolve().parents[2]
    text = (repo / "crates" / "tasks" / "configs" / "race1.toml").read_text()
    task = tmp_path / "race1_two_gates.toml"
    task.write_text(text.replace("proximity_m = 0.4", "proximity_m = 0.4\nobserve_gates = 2"))
    out = tmp_path / "grown"
    with pytest.raises(SystemExit, match="obs/act sizes"):
        slung_train.main(
            [
                "--init-from",
                str(ckpt),
                "--task",
                str(task),
                "--iterations",
                "1",
                "--out",
                str(tmp_path / "x"),
                "--envs",
                "2",
                "--threads",
                "1",
                "--no-export",
            ]
        )
    with pytest.raises(SystemExit, match="--grow-obs needs --init-from"):
        slung_train.main(["--task", str(task), "--iterations", "1", "--out", str(tmp_path / "y"), "--grow-obs"])
    with pytest.raises(SystemExit, match="needs more observations"):
        slung_train.main(
            [
                "--init-from",
                str(ckpt),
                "--task",
                "race1",
                "--iterations",
                "1",
                "--out",
                str(tmp_path / "z"),
                "--envs",
                "2",
                "--threads",
                "1",
                "--no-export",
                "--grow-obs",
            ]
        )
    slung_train.main(
        [
            "--init-from",
            str(ckpt),
            "--task",
            str(task),
            "--iterations",
            "1",
            "--out",
            str(out),
            "--envs",
            "8",
            "--steps-per-env",
            "16",
            "--threads",
            "1",
            "--no-export",
            "--grow-obs",
        ]
    )
    old_actor, _ = slung_export.load_checkpoint(ckpt)
    grown_actor, _ = slung_export.load_checkpoint(out / "init_grown.pt")
    gen = torch.Generator().manual_seed(1)
    obs = torch.randn(16, 42, generator=gen) * 3.0
    with torch.no_grad():
        a_old = old_actor(TensorDict({"policy": obs[:, :30]}, batch_size=[16]))
        a_new = grown_actor(TensorDict({"policy": obs}, batch_size=[16]))
    assert torch.allclose(a_old, a_new, atol=1e-6)
    saved = torch.load(out / "model_0.pt", weights_only=False)
    assert saved["infos"]["slung"]["obs_dim"] == 42 and saved["infos"]["slung"]["init_from"] == str(ckpt)
    std = saved["actor_state_dict"]["obs_normalizer._std"].flatten()
    assert std.shape == (42,)
    # Corners of the gate after next, metres away: measured, not the placeholder std of 1.
    assert torch.all(std[30:] > 0.0) and not torch.allclose(std[30:], torch.ones(12))
    # The optimizer carries over: the first layers' Adam moments keep the old columns and start
    # the new ones at zero (a fresh Adam would move every weight by about the learning rate).
    parent = torch.load(ckpt, weights_only=False)["optimizer_state_dict"]
    init = torch.load(out / "init_grown.pt", weights_only=False)["optimizer_state_dict"]
    firsts = [k for k, v in init["state"].items() if v["exp_avg"].dim() == 2 and v["exp_avg"].shape[1] == 42]
    assert len(firsts) == 2
    for k in firsts:
        for m in ("exp_avg", "exp_avg_sq"):
            assert torch.equal(init["state"][k][m][:, :30], parent["state"][k][m])
            assert torch.count_nonzero(init["state"][k][m][:, 30:]) == 0
        assert init["state"][k]["step"] == parent["state"][k]["step"]
    assert init["param_groups"][0]["lr"] == parent["param_groups"][0]["lr"]


def test_onnx_import_gives_back_the_exported_actor(run, tmp_path):
    """An exported policy read back (`onnx_import`) computes what the checkpoint's actor did, to
    float precision, and carries its task; malformed files are refused by name."""
    from slung_train import onnx_import

    obs = observations()
    ckpt = onnx_import.checkpoint_from_onnx(run["onnx"], std=0.07)
    path = tmp_path / "from_onnx.pt"
    torch.save(ckpt, path)
    got = torch_actions(path, obs)
    want = torch_actions(run["out"] / "model_1.pt", obs)
    assert np.max(np.abs(got - want)) < TOL
    sd = ckpt["actor_state_dict"]
    assert torch.allclose(sd["distribution.std_param"], torch.full_like(sd["distribution.std_param"], 0.07))
    assert int(sd["obs_normalizer.count"]) == onnx_import.NORMALIZER_COUNT
    # The critic is fresh but normalizes the observation as the actor does.
    assert torch.equal(ckpt["critic_state_dict"]["obs_normalizer._mean"], sd["obs_normalizer._mean"])
    infos = ckpt["infos"]["slung"]
    assert infos["task_name"] == "hover1" and infos["obs_dim"] == obs.shape[1]
    bad = onnx.load(str(run["onnx"]))
    del bad.metadata_props[:]
    onnx.save(bad, str(tmp_path / "bare.onnx"))
    with pytest.raises(ValueError, match="metadata 'slung.task' missing"):
        onnx_import.checkpoint_from_onnx(tmp_path / "bare.onnx", std=0.1)
    with pytest.raises(ValueError, match="std must be finite and positive"):
        onnx_import.checkpoint_from_onnx(run["onnx"], std=0.0)
    # An exported file does not store the std: it can be given per action dimension.
    per_dim = onnx_import.checkpoint_from_onnx(run["onnx"], std=[0.01, 0.02, 0.03, 0.04])
    assert torch.allclose(per_dim["actor_state_dict"]["distribution.std_param"], torch.tensor([0.01, 0.02, 0.03, 0.04]))
    with pytest.raises(ValueError, match="2 action std values for a policy with 4 action dimensions"):
        onnx_import.checkpoint_from_onnx(run["onnx"], std=[0.1, 0.2])


def test_init_from_onnx_trains_the_critic_first(run, tmp_path):
    """`--init-from POLICY.onnx`: the first --critic-warmup iterations leave the actor exactly as
    exported and fit the critic; the iterations after them train both."""
    out = tmp_path / "onnx_warm"
    obs = observations()
    want = torch_actions(run["out"] / "model_1.pt", obs)
    summary = slung_train.main(
        [
            "--init-from",
            str(run["onnx"]),
            "--iterations",
            "3",
            "--critic-warmup",
            "2",
            "--out",
            str(out),
            "--envs",
            "8",
            "--steps-per-env",
            "16",
            "--threads",
            "1",
            "--save-interval",
            "1",
            "--no-export",
            "--reset-std",
            "0.2",
        ]
    )
    assert summary["first_iteration"] == 0 and summary["total_iterations"] == 3
    assert np.max(np.abs(torch_actions(out / "model_1.pt", obs) - want)) < 1e-3  # normalizer drift only
    warm = torch.load(out / "model_1.pt", weights_only=False)
    init = torch.load(out / "init_from_onnx.pt", weights_only=False)
    assert torch.equal(warm["actor_state_dict"]["mlp.0.weight"], init["actor_state_dict"]["mlp.0.weight"])
    assert torch.equal(
        warm["actor_state_dict"]["distribution.std_param"], init["actor_state_dict"]["distribution.std_param"]
    )
    assert not torch.equal(warm["critic_state_dict"]["mlp.0.weight"], init["critic_state_dict"]["mlp.0.weight"])
    # The actor's Adam moments were measured during the warm-up (rate 0), and the checkpoint
    # stores the optimizer as the one group rsl-rl builds, so that it resumes.
    opt = warm["optimizer_state_dict"]
    assert len(opt["param_groups"]) == 1 and opt["param_groups"][0]["lr"] == pytest.approx(1e-3)
    assert float(opt["state"][0]["exp_avg_sq"].sum()) > 0.0
    resume(out / "model_1.pt", tmp_path / "resumed", "--no-export")
    last = torch.load(out / "model_2.pt", weights_only=False)
    assert not torch.equal(last["actor_state_dict"]["mlp.0.weight"], init["actor_state_dict"]["mlp.0.weight"])
    assert last["infos"]["slung"]["init_from"] == str(run["onnx"])
    with pytest.raises(SystemExit, match="--critic-warmup .* must be below --iterations"):
        slung_train.main(
            [
                "--init-from",
                str(run["onnx"]),
                "--iterations",
                "2",
                "--critic-warmup",
                "2",
                "--out",
                str(tmp_path / "x"),
                "--envs",
                "2",
                "--threads",
                "1",
            ]
        )
    with pytest.raises(SystemExit, match="--critic-warmup needs --init-from"):
        slung_train.main([*ARGS, "--iterations", "2", "--critic-warmup", "1", "--out", str(tmp_path / "y")])


def test_critic_lr_trains_the_critic_at_its_own_rate(run, tmp_path):
    """`--critic-lr`: after the warm-up the actor steps at --lr and the critic at its own rate;
    checkpoints store one group at the actor's rate, and --resume --critic-lr splits it again."""
    out = tmp_path / "critic_lr"
    common = ["--envs", "8", "--steps-per-env", "16", "--threads", "1", "--no-export", "--schedule", "fixed"]
    slung_train.main(
        [
            "--init-from",
            str(run["onnx"]),
            "--iterations",
            "4",
            "--critic-warmup",
            "2",
            "--out",
            str(out),
            "--save-interval",
            "1",
            "--reset-std",
            "0.2",
            "--lr",
            "1e-9",
            "--critic-lr",
            "1e-3",
            *common,
        ]
    )
    init = torch.load(out / "init_from_onnx.pt", weights_only=False)
    warm, last = (torch.load(out / f"model_{i}.pt", weights_only=False) for i in (1, 3))
    for ckpt in (warm, last):
        groups = ckpt["optimizer_state_dict"]["param_groups"]
        assert len(groups) == 1 and groups[0]["lr"] == pytest.approx(1e-9)
    # At 1e-9 the actor stays within float noise of the export; the critic moved at 1e-3 after the warm-up.
    a0, a3 = init["actor_state_dict"]["mlp.0.weight"], last["actor_state_dict"]["mlp.0.weight"]
    assert float((a3 - a0).abs().max()) < 1e-6
    c1, c3 = warm["critic_state_dict"]["mlp.0.weight"], last["critic_state_dict"]["mlp.0.weight"]
    assert float((c3 - c1).abs().max()) > 1e-4
    resumed = tmp_path / "critic_lr_resumed"
    slung_train.main(
        [
            "--resume",
            str(out / "model_3.pt"),
            "--iterations",
            "1",
            "--out",
            str(resumed),
            "--lr",
            "1e-9",
            "--critic-lr",
            "1e-3",
            *common,
        ]
    )
    again = torch.load(resumed / "model_4.pt", weights_only=False)
    assert float((again["actor_state_dict"]["mlp.0.weight"] - a3).abs().max()) < 1e-6
    assert float((again["critic_state_dict"]["mlp.0.weight"] - c3).abs().max()) > 1e-4
    with pytest.raises(SystemExit, match="--critic-lr needs --schedule fixed"):
        slung_train.main([*ARGS, "--iterations", "2", "--critic-lr", "1e-3", "--out", str(tmp_path / "z")])


def test_anchor_keeps_the_actor_near_its_start(run, tmp_path):
    """--anchor-coef adds a KL pull toward the policy the run starts from: the same fine-tune
    (same seed, so the same rollouts until the policies differ) moves the actor's mean less with
    it, and a negative or a start-less anchor is refused."""
    ckpt = run["out"] / "model_1.pt"
    obs = observations()[:-4]  # the rollout's kind of observations: the anchor is fitted on those
    start = torch_actions(ckpt, obs)
    drift = {}
    for coef in ("0", "100"):
        out = tmp_path / f"anchor{coef}"
        resume(
            ckpt,
            out,
            "--seed",
            "0",
            "--no-export",
            "--schedule",
            "fixed",
            "--lr",
            "3e-3",
            "--anchor-coef",
            coef,
            iterations=3,
        )
        drift[coef] = float(np.sqrt(np.mean((torch_actions(out / "model_4.pt", obs) - start) ** 2)))
    assert drift["0"] > 0.0
    assert drift["100"] < 0.5 * drift["0"], drift
    # After a critic warm-up the start is the warmed-up actor, which has run a forward pass.
    summary = slung_train.main(
        [
            "--init-from",
            str(run["onnx"]),
            "--iterations",
            "2",
            "--critic-warmup",
            "1",
            "--out",
            str(tmp_path / "anchor_onnx"),
            "--envs",
            "8",
            "--steps-per-env",
            "16",
            "--threads",
            "1",
            "--no-export",
            "--reset-std",
            "0.2",
            "--anchor-coef",
            "1",
        ]
    )
    assert summary["total_iterations"] == 2 and Path(summary["checkpoint"]).is_file()
    with pytest.raises(SystemExit, match="--anchor-coef must be finite and at least 0"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "a"), "--anchor-coef", "-1"])
    with pytest.raises(SystemExit, match="--anchor-coef needs --resume or --init-from"):
        slung_train.main([*ARGS, "--iterations", "1", "--out", str(tmp_path / "b"), "--anchor-coef", "1"])
