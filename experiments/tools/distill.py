"""Distils planned flights into a policy: supervised fitting of an exported actor to the actions
that `mppi` (experiments/tools) executed.

The planner flies faster than the policy it plans around, but needs hundreds of rollouts per
control step; the shipped artifact must be a policy (one ONNX file, run by `slung eval`). This
fits the policy's MLP to the planner's actions at the observations the planner visited
(behaviour cloning; with DAgger-style rounds when the datasets come from flights around the
previous distilled policy):

- the actor starts from `INIT.onnx` (read back exactly, `onnx_import`); its observation
  normalizer stays fixed, so the inputs keep the scale the actor was trained with;
- the loss is the mean squared difference of the actions *as the env applies them*, clipped to
  [-1, 1] (a saturated thrust command is not an error);
- steps of episodes that crashed are left out, or only their last `--crash-cut` seconds
  (`--keep-crashed`); a held-out share of the episodes (`--val`) gives the validation loss,
  printed for the initial actor as well, so the fit's gain can be read off;
- with `--previous-action`, the actor also observes the previous control step's action (the
  task's `[observation] previous_action`): the init is grown with zero weights for those inputs
  (it computes what it did), its task gets the term, and datasets recorded without it get it
  appended from the flown actions (`flown_action`, else the planned ones: valid only where
  every step flew the planned action), zeros at each episode's first step, as the env does;
- writes `OUT.onnx` (`slung_train.export`, with the task of `INIT.onnx`) and, beside it,
  `OUT.pt`, a trainable checkpoint (the fitted actor; the critic of `--critic` if given, else a
  fresh one) for `python -m slung_train.train --resume`.

    python -m distill policies/race3.onnx runs/mppi/d0_*.npz --out runs/mppi/bc0.onnx
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import torch

from slung_train.export import INFOS_KEY, DeterministicPolicy, build_actor, export_onnx
from slung_train.onnx_import import checkpoint_from_onnx, model_cfgs
from slung_train.policy import read_policy


def load_datasets(paths: list[str], keep_crashed: bool = False, crash_cut_s: float = 1.0,
                  label_scale: float = 1.0, danger_only: bool = False,
                  append_previous_action_to: int = 0) -> dict[str, np.ndarray]:
    """The steps of the `mppi` datasets at `paths`, concatenated, with a global `episode` index.
    Crashed episodes are dropped, or with `keep_crashed` only their last `crash_cut_s` seconds.
    The `action` targets are `policy_action + label_scale × (planned − policy_action)`: 1 is the
    planner's action, 0 the planned-around policy's own, between them part of the way. With
    `danger_only` the target is the policy's own action wherever the planner's unperturbed sample
    did not crash (`nominal_crashed` 0): only the corrections that avoid a crash are fitted, not
    the sampling noise elsewhere. Datasets whose observations are `append_previous_action_to`
    wide (a task without the `previous_action` term) get the previous flown action appended
    (`previous_actions`), so that they can be mixed with datasets recorded with the term."""
    if not math.isfinite(label_scale):
        raise ValueError(f"label scale must be finite, got {label_scale}")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "action", "flown", "episode")}
    offset = 0
    for p in paths:
        with np.load(p) as d:
            missing = {"obs", "action", "policy_action", "episode", "crashed", "time"} - set(d.files)
            if missing:
                raise ValueError(f"{p}: not an mppi dataset (missing {sorted(missing)})")
            if danger_only and "nominal_crashed" not in d.files:
                raise ValueError(f"{p}: has no nominal_crashed (planned before it was recorded); "
                                 "--danger-only needs it")
            ep, crashed, t = d["episode"], d["crashed"].astype(bool), d["time"]
            keep = ~crashed
            if keep_crashed:
                for e in np.unique(ep[crashed]):
                    m = ep == e
                    keep |= m & (t < t[m].max() - crash_cut_s)
            obs = d["obs"][keep].astype(np.float32)
            base = d["policy_action"][keep].astype(np.float32)
            scale = np.full((int(keep.sum()), 1), label_scale, np.float32)
            if danger_only:
                scale *= d["nominal_crashed"][keep].astype(np.float32)[:, None]
            parts["action"].append(base + scale * (d["action"][keep].astype(np.float32) - base))
            flown = (d["flown_action"] if "flown_action" in d.files else d["action"])[keep].astype(np.float32)
            if append_previous_action_to and obs.shape[1] == append_previous_action_to:
                obs = np.concatenate([obs, previous_actions({"flown": flown, "episode": ep[keep]})], axis=1)
            if parts["obs"] and obs.shape[1] != parts["obs"][0].shape[1]:
                raise ValueError(f"{p}: observations {obs.shape[1]} wide, the datasets before it "
                                 f"{parts['obs'][0].shape[1]}")
            parts["obs"].append(obs)
            parts["flown"].append(flown)
            parts["episode"].append(ep[keep] + offset)
            offset += int(ep.max()) + 1 if len(ep) else 0
    out = {k: np.concatenate(v) if v else np.zeros((0,)) for k, v in parts.items()}
    if len(out["obs"]) == 0:
        raise ValueError(f"no usable steps in {paths}")
    return out


PREVIOUS_ACTION_TOML = "\n[observation]\nprevious_action = true\n"


def previous_actions(data: dict[str, np.ndarray]) -> np.ndarray:
    """Per step, the action flown at the step before in the same episode, clipped to [-1, 1]
    as the env applies it; zeros at an episode's first step (the env's `previous_action`).
    The flown action is `flown` where the dataset has it, else the planned `action`."""
    flown = np.clip(data["flown"] if "flown" in data else data["action"], -1.0, 1.0).astype(np.float32)
    prev = np.zeros_like(flown)
    ep = data["episode"]
    same = np.r_[False, ep[1:] == ep[:-1]]
    prev[same] = flown[np.flatnonzero(same) - 1]
    return prev


def observe_previous_action(ckpt: dict, prev: np.ndarray) -> dict:
    """`ckpt` grown to observe the previous action after its own observation: zero first-layer
    weights for the new inputs (the actor computes what it did), normalizer statistics of
    those inputs from `prev`, and the task TOML with `[observation] previous_action = true`."""
    from slung_train.train import grow_observation

    infos = ckpt["infos"][INFOS_KEY]
    if "previous_action" in infos["task_spec"]:
        raise ValueError("the init policy's task already sets previous_action; drop --previous-action")
    own, act = int(infos["obs_dim"]), int(infos["act_dim"])
    grown = grow_observation(ckpt, own + act)
    mean = torch.from_numpy(prev.mean(0))
    var = torch.from_numpy(prev.var(0)).clamp_min(1e-4)
    for key in ("actor_state_dict", "critic_state_dict"):
        sd = grown[key]
        sd["obs_normalizer._mean"][..., own:] = mean
        sd["obs_normalizer._var"][..., own:] = var
        sd["obs_normalizer._std"][..., own:] = var.sqrt()
    grown["infos"][INFOS_KEY]["task_spec"] = infos["task_spec"].rstrip("\n") + "\n" + PREVIOUS_ACTION_TOML
    return grown


def fit(init_onnx: str, data: dict[str, np.ndarray], *, epochs: int, lr: float, batch: int, val: float,
        seed: int, hidden: list[int] | None = None, previous_action: bool = False,
        previous_action_noise: float = 0.0, log=print) -> tuple[torch.nn.Module, dict, dict]:
    """Fits the actor of `init_onnx` to `data` (or, with `hidden`, a fresh MLP of those hidden
    sizes with the init's normalizer); returns the actor, the checkpoint dict it came from (for
    its infos and critic) and the fit's figures. The learning rate decays linearly to a tenth.
    With `previous_action` the init is grown to observe the previous action
    (`observe_previous_action`), and observations of the init's own size get it appended
    (`previous_actions`). `previous_action_noise` adds Gaussian noise of that std to those
    inputs in training (not in the reported losses), so that the fit cannot lean on copying
    the last action alone."""
    if not (math.isfinite(previous_action_noise) and previous_action_noise >= 0):
        raise ValueError(f"previous action noise must be finite and >= 0, got {previous_action_noise}")
    if previous_action_noise > 0 and not previous_action:
        raise ValueError("previous action noise needs previous_action")
    if epochs < 1 or batch < 1 or not (lr > 0 and math.isfinite(lr)) or not (0 <= val < 1):
        raise ValueError(f"bad fit settings: epochs {epochs}, batch {batch}, lr {lr}, val {val}")
    if hidden is not None and (not hidden or min(hidden) < 1):
        raise ValueError(f"hidden sizes must be >= 1, got {hidden}")
    ckpt = checkpoint_from_onnx(init_onnx, 0.05)
    if previous_action:
        own = ckpt["infos"][INFOS_KEY]["obs_dim"]
        if data["obs"].shape[1] == own:
            data = {**data, "obs": np.concatenate([data["obs"], previous_actions(data)], axis=1)}
        ckpt = observe_previous_action(ckpt, data["obs"][:, own:])
    infos = ckpt["infos"][INFOS_KEY]
    if hidden is not None:
        torch.manual_seed(seed)
        cfgs = model_cfgs(list(hidden), infos["train_cfg"]["actor"]["activation"], 0.05)
        actor = build_actor(infos["obs_dim"], infos["act_dim"], cfgs["actor"])
        sd = actor.state_dict()
        for k, v in ckpt["actor_state_dict"].items():
            if k.startswith("obs_normalizer."):
                sd[k] = v
        actor.load_state_dict(sd)
        critic = build_actor(infos["obs_dim"], 1, cfgs["critic"])
        csd = critic.state_dict()
        for k, v in ckpt["critic_state_dict"].items():
            if k.startswith("obs_normalizer."):
                csd[k] = v
        ckpt["critic_state_dict"] = csd
        infos["train_cfg"] = {"actor": cfgs["actor"], "critic": cfgs["critic"]}
    else:
        actor = build_actor(infos["obs_dim"], infos["act_dim"], infos["train_cfg"]["actor"])
        actor.load_state_dict(ckpt["actor_state_dict"])
    if data["obs"].shape[1] != infos["obs_dim"] or data["action"].shape[1] != infos["act_dim"]:
        raise ValueError(
            f"dataset sizes (obs {data['obs'].shape[1]}, actions {data['action'].shape[1]}) do not match "
            f"{init_onnx} ({infos['obs_dim']}, {infos['act_dim']})"
        )
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    episodes = np.unique(data["episode"])
    n_val = int(round(val * len(episodes)))
    val_eps = rng.choice(episodes, size=n_val, replace=False) if n_val else np.array([], int)
    is_val = np.isin(data["episode"], val_eps)
    obs = torch.from_numpy(data["obs"])
    target = torch.from_numpy(np.clip(data["action"], -1.0, 1.0))
    tr, va = np.flatnonzero(~is_val), np.flatnonzero(is_val)
    policy = DeterministicPolicy(actor)
    params = list(policy.mlp.parameters())
    for p in params:
        p.requires_grad_(True)
    opt = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda e: 1.0 - 0.9 * e / max(1, epochs - 1))

    def loss_on(idx: np.ndarray) -> float:
        if len(idx) == 0:
            return float("nan")
        with torch.no_grad():
            pred = policy(obs[idx]).clamp(-1.0, 1.0)
            return float(((pred - target[idx]) ** 2).mean())

    figures = {"steps": len(tr), "val_steps": len(va), "episodes": len(episodes), "val_episodes": n_val,
               "train_loss_initial": loss_on(tr), "val_loss_initial": loss_on(va)}
    log(f"fit: {len(tr)} steps ({len(episodes) - n_val} episodes), validation {len(va)} steps ({n_val}); "
        f"initial loss {figures['train_loss_initial']:.5f} / {figures['val_loss_initial']:.5f}")
    t0 = time.time()
    for epoch in range(epochs):
        perm = rng.permutation(tr)
        for i in range(0, len(perm), batch):
            idx = perm[i:i + batch]
            x = obs[idx]
            if previous_action_noise > 0:
                x = x.clone()
                x[:, -infos["act_dim"]:] += previous_action_noise * torch.randn(len(idx), infos["act_dim"])
            pred = policy(x).clamp(-1.0, 1.0)
            loss = ((pred - target[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        sched.step()
        if epoch == epochs - 1 or (epoch + 1) % max(1, epochs // 10) == 0:
            log(f"  epoch {epoch + 1}/{epochs}: loss {loss_on(tr):.5f} / {loss_on(va):.5f}")
    figures.update(train_loss=loss_on(tr), val_loss=loss_on(va), wall_s=round(time.time() - t0, 1))
    actor.mlp.load_state_dict(policy.mlp.state_dict())
    return actor, ckpt, figures


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(prog="python -m distill", description=__doc__.split("\n\n")[0])
    ap.add_argument("init", help="exported ONNX policy to start from (its task goes into the output)")
    ap.add_argument("datasets", nargs="+", help="datasets written by `python -m mppi --dataset`")
    ap.add_argument("--out", required=True, help="ONNX file to write (a .pt checkpoint is written beside it)")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--batch", type=int, default=512)
    ap.add_argument("--val", type=float, default=0.1, help="share of the episodes held out")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep-crashed", action="store_true", help="keep crashed episodes but their last --crash-cut s")
    ap.add_argument("--crash-cut", type=float, default=1.0, help="seconds cut before a crash [s]")
    ap.add_argument("--label-scale", type=float, default=1.0,
                    help="targets part of the way from the policy's own action to the planned one (1: the planned)")
    ap.add_argument("--danger-only", action="store_true",
                    help="targets the policy's own action wherever the planner's unperturbed sample did not crash")
    ap.add_argument("--critic", help="checkpoint whose critic goes into OUT.pt (same hidden sizes)")
    ap.add_argument("--hidden", type=int, nargs="+", help="fit a fresh MLP of these hidden sizes (the init's normalizer)")
    ap.add_argument("--previous-action", action="store_true",
                    help="the actor also observes the previous action (task [observation] previous_action); "
                    "datasets without it get it from their flown actions")
    ap.add_argument("--previous-action-noise", type=float, default=0.0, metavar="STD",
                    help="with --previous-action: Gaussian noise of this std on that input in training")
    args = ap.parse_args(argv)
    if args.previous_action_noise and not args.previous_action:
        ap.error("--previous-action-noise needs --previous-action")
    if args.previous_action and args.critic:
        ap.error("--critic cannot go with --previous-action (the critic would need growing too); "
                 "train.py --init-from OUT.onnx fits a fresh critic")
    try:
        own = read_policy(args.init)["obs_dim"] if args.previous_action else 0
        data = load_datasets(args.datasets, args.keep_crashed, args.crash_cut, args.label_scale, args.danger_only,
                             append_previous_action_to=own)
    except ValueError as e:
        ap.error(str(e))
    actor, ckpt, figures = fit(args.init, data, epochs=args.epochs, lr=args.lr, batch=args.batch, val=args.val,
                               seed=args.seed, hidden=args.hidden, previous_action=args.previous_action,
                               previous_action_noise=args.previous_action_noise)
    infos = ckpt["infos"][INFOS_KEY]
    out = Path(args.out)
    command = "python -m distill " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    export_onnx(actor, out, task_spec=infos["task_spec"], task_name=infos["task_name"],
                iterations=int(infos.get("onnx_iterations", 0)), train_command=command)
    ckpt["actor_state_dict"] = actor.state_dict()
    if args.critic and not args.hidden:
        ckpt["critic_state_dict"] = torch.load(args.critic, map_location="cpu", weights_only=False)["critic_state_dict"]
    infos["train_command"] = command
    infos["distill"] = figures
    tmp = out.with_suffix(".pt.tmp")
    torch.save(ckpt, tmp)
    tmp.replace(out.with_suffix(".pt"))
    print(json.dumps(figures))
    return figures


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
