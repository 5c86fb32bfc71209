"""Evolution strategies on an exported policy's weights, scored by its deterministic flights.

PPO explores with action noise drawn afresh at every control step; at the low noise that keeps
race3 reliable, it refines the line the policy flies and does not find another (docs/race.md).
The planner that did find a faster line (`mppi`, experiments/tools) perturbed whole stretches of the
flight coherently. This trainer perturbs the policy's weights instead (OpenAI-ES with antithetic
pairs): each perturbed copy flies its whole flight differently and consistently, and it is
scored exactly as it would be evaluated, deterministically, crashes included.

One generation:
- draws `starts` eval starts (eval mode, seed `start_seed + generation`: fresh starts every
  generation, never the seeds 0 and 1 that `slung eval` reports), flown against the real
  openings or, with `--openings train`, against those shrunk by the task's training margin
  (the policy's own task or `--task`, with `--set key.path=value` overrides, e.g.
  `--set task.race.train_gate_margin_m=0.05`);
- flies the current weights (member 0) and `population` perturbed copies, `θ ± σ s ε` in
  antithetic pairs, from each of those starts for `seconds` (all in one vectorized env); `s` is
  each weight tensor's RMS, so σ is relative;
- scores each member by the mean over the starts of its summed task reward (progress, lap bonus,
  the task's crash penalty) less `crash_cost` per crash, or, with `--objective first-lap`, of
  minus the first lap time (`seconds` when no lap, plus `crash_cost` for a crash);
- optionally (`--lap-weight W --lap-target T`) charges W per second that a first lap takes
  over T (a flight without a lap counts `seconds`), so that the search cannot buy safety with
  speed beyond that, and likewise (`--flying-weight W --flying-target T`) for the flight's latest
  flying lap, first gate to first gate, so that the laps after the first are aimed at a time
  as the first is;
- turns the scores into centred ranks and takes one Adam step on the normalized weights.

The normalizer is kept fixed. Every generation appends a JSON line to `OUT/log.jsonl`; the state
(weights, Adam moments, generation) is written atomically to `OUT/state.npz`, so a run resumes
where it stopped (the same command again); `--export-every N` writes `OUT/es_G.onnx`.

    python -m slung_train.es policies/race3.onnx --out runs/es/a --generations 100
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import math
import os
import shlex
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

import slung
from slung_train.policy import OnnxPolicy, members, task_file


@dataclass(frozen=True)
class EsConfig:
    """ES settings; σ and the learning rate are in units of each weight tensor's RMS."""

    population: int = 32  #: perturbed members per generation (even: antithetic pairs)
    starts: int = 8  #: eval starts each member flies per generation
    seconds: float = 8.0  #: length of each flight [s]
    sigma: float = 0.01  #: perturbation std, relative to each tensor's RMS
    lr: float = 0.002  #: Adam step, relative to each tensor's RMS
    crash_cost: float = 50.0  #: extra cost of a crash, in reward units (or seconds, first-lap objective)
    objective: str = "return"  #: "return" (task reward) or "first-lap" (minus the first lap time)
    layers: str = "all"  #: "all" or "last": which linear layers are perturbed
    start_seed: int = 10_000  #: eval seed of generation 0's starts (then +1 per generation)
    #: with `lap_weight` > 0: a first lap slower than this [s] (or none) costs `lap_weight` per second over
    lap_target: float = 0.0
    lap_weight: float = 0.0  #: cost per second of first lap over `lap_target`, in score units
    #: with `flying_weight` > 0: a flight's latest flying lap (first gate to first gate) slower
    #: than this [s] (or none) costs `flying_weight` per second over
    flying_target: float = 0.0
    flying_weight: float = 0.0  #: cost per second of flying lap over `flying_target`, in score units
    #: "eval": the flights see the real openings; "train": they fly as training episodes, so the
    #: task's `train_gate_margin_m` shrinks the openings (a near miss counts as a crash)
    openings: str = "eval"

    def validate(self) -> None:
        if self.population < 2 or self.population % 2:
            raise ValueError(f"es population must be an even number >= 2, got {self.population}")
        if self.starts < 1:
            raise ValueError(f"es starts must be >= 1, got {self.starts}")
        for name in ("seconds", "sigma", "lr"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"es {name} must be finite and > 0, got {v}")
        if not (math.isfinite(self.crash_cost) and self.crash_cost >= 0):
            raise ValueError(f"es crash_cost must be finite and >= 0, got {self.crash_cost}")
        for name in ("lap_target", "lap_weight", "flying_target", "flying_weight"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"es {name} must be finite and >= 0, got {v}")
        if self.objective not in ("return", "first-lap"):
            raise ValueError(f"es objective must be 'return' or 'first-lap', got {self.objective!r}")
        if self.openings not in ("eval", "train"):
            raise ValueError(f"es openings must be 'eval' or 'train', got {self.openings!r}")
        if self.layers not in ("all", "last"):
            raise ValueError(f"es layers must be 'all' or 'last', got {self.layers!r}")


class Population:
    """The policy's MLP with one set of weights per member, in `slung.ExactMlp`'s fixed-order
    float32 arithmetic (`slung_train.policy.members`: the same bits on every CPU, and member 0
    with the file's weights computes bit for bit what `slung_train.policy.OnnxPolicy` does)."""

    def __init__(self, path: str):
        policy = OnnxPolicy(path)
        self.mean, self.denom, self.layers = policy.mean, policy.denom, policy.layers
        self.task_spec = policy.task_spec
        self.obs_dim, self.act_dim = policy.obs_dim, policy.act_dim
        tensors = [a for w, b in self.layers for a in (w, b)]
        self.shapes = [a.shape for a in tensors]
        self.sizes = [a.size for a in tensors]
        #: per-entry scale: the RMS of the tensor the entry belongs to (at least 1e-3)
        self.scale = np.concatenate(
            [
                np.full(a.size, max(float(np.sqrt(np.mean(a.astype(np.float64) ** 2))), 1e-3), np.float32)
                for a in tensors
            ]
        )
        self.theta0 = self.flat(self.layers)

    @staticmethod
    def flat(layers) -> np.ndarray:
        return np.concatenate([a.reshape(-1) for w, b in layers for a in (w, b)]).astype(np.float32)

    def mask(self, which: str) -> np.ndarray:
        """1 for the entries that `which` ("all" or "last") perturbs, else 0."""
        m = np.ones(sum(self.sizes), np.float32)
        if which == "last":
            m[: sum(self.sizes[:-2])] = 0.0
        return m

    def unflat(self, theta: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """`theta` of shape (P, n) as per-member layers [(W (P, out, in), b (P, out))]."""
        tensors, k = [], 0
        for shape, n in zip(self.shapes, self.sizes):
            tensors.append(theta[:, k : k + n].reshape(theta.shape[0], *shape))
            k += n
        return list(zip(tensors[0::2], tensors[1::2]))

    def members(self, theta: np.ndarray, threads: int = 1) -> Members:
        """The exact MLP of the P members `theta` (P, n) (`slung_train.policy.members`), split
        into `threads` groups of members evaluated at once: build once per generation, then
        `act`."""
        return Members(
            [
                members(self.mean, self.denom, self.unflat(theta[chunk]))
                for chunk in np.array_split(np.arange(theta.shape[0]), min(threads, theta.shape[0]))
            ]
        )

    @staticmethod
    def act(net: Members, obs: np.ndarray) -> np.ndarray:
        """Actions (P, K, act) of the P members of `net` (`members`) on observations (P, K, obs)."""
        return net(np.ascontiguousarray(obs, dtype=np.float32))


class Members:
    """Groups of consecutive members (`slung.ExactMlp` each), run on their own threads when
    there are several (`ExactMlp.forward` releases the GIL). Each member's arithmetic is its own,
    so the actions are the same bits for any number of groups."""

    def __init__(self, nets: list[slung.ExactMlp]):
        self.nets = nets
        self.bounds = np.cumsum([0] + [n.members for n in nets])
        self.pool = ThreadPoolExecutor(len(nets)) if len(nets) > 1 else None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.pool is None:
            return self.nets[0].forward(obs)
        parts = self.pool.map(
            lambda i: self.nets[i].forward(obs[self.bounds[i] : self.bounds[i + 1]]), range(len(self.nets))
        )
        return np.concatenate(list(parts))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


def fly(pop: Population, theta: np.ndarray, env, starts, seconds: float, threads: int = 1) -> dict[str, np.ndarray]:
    """Flies every member (rows of `theta`) from every start snapshot in `env` (P·K envs, no
    auto reset), the members' actions computed on `threads` threads; returns per member and
    start: summed reward, crashed, first lap [s, NaN if none], latest flying lap [s, NaN if
    none], laps and gates passed."""
    n_members, k = theta.shape[0], len(starts)
    for j, snap in enumerate(starts):
        env.restore(list(range(j, n_members * k, k)), snap)
    net = pop.members(theta, threads)
    steps = int(round(seconds / env.control_dt))
    ret = np.zeros(n_members * k)
    alive = np.ones(n_members * k, bool)
    crashed = np.zeros(n_members * k, bool)
    obs_view, rew_view, term_view, trunc_view = env.observations(), env.rewards(), env.terminated(), env.truncated()
    try:
        for _ in range(steps):
            obs = obs_view.reshape(n_members, k, -1)
            action = pop.act(net, obs).reshape(n_members * k, -1)
            action[~alive] = 0.0
            env.step(np.ascontiguousarray(action, dtype=np.float32))
            ret += np.where(alive, rew_view, 0.0)
            done = alive & (term_view.astype(bool) | trunc_view.astype(bool))
            crashed |= alive & term_view.astype(bool)
            alive &= ~done
            if not alive.any():
                break
    finally:
        net.close()
    snaps = [env.snapshot(i) for i in range(n_members * k)]
    shape = (n_members, k)
    return {
        "return": ret.reshape(shape),
        "crashed": crashed.reshape(shape),
        "first_lap": np.array([s.first_lap_time for s in snaps]).reshape(shape),
        "flying_lap": np.array([s.last_flying_lap for s in snaps]).reshape(shape),
        "laps": np.array([s.laps for s in snaps]).reshape(shape),
        "gates": np.array([s.gates_passed for s in snaps]).reshape(shape),
    }


def scores(cfg: EsConfig, flights: dict[str, np.ndarray]) -> np.ndarray:
    """Each member's score (higher is better): the mean over its starts."""
    lap = np.where(np.isnan(flights["first_lap"]), cfg.seconds, flights["first_lap"])
    if cfg.objective == "return":
        per = flights["return"] - cfg.crash_cost * flights["crashed"]
    else:
        per = -(lap + cfg.crash_cost * flights["crashed"])
    if cfg.lap_weight > 0:
        per = per - cfg.lap_weight * np.maximum(0.0, lap - cfg.lap_target)
    if cfg.flying_weight > 0:
        flying = np.where(np.isnan(flights["flying_lap"]), cfg.seconds, flights["flying_lap"])
        per = per - cfg.flying_weight * np.maximum(0.0, flying - cfg.flying_target)
    return per.mean(axis=1)


def centred_ranks(x: np.ndarray) -> np.ndarray:
    """Ranks of `x` mapped to [-0.5, 0.5] (ties broken by order)."""
    r = np.empty(len(x))
    r[np.argsort(x, kind="stable")] = np.arange(len(x))
    return r / max(1, len(x) - 1) - 0.5


def export(pop: Population, init: str, theta: np.ndarray, out: Path, command: str, generation: int) -> None:
    """Writes the weights `theta` (flat) as an ONNX policy with the init's normalizer and task."""
    import torch

    from slung_train.export import INFOS_KEY, build_actor, export_onnx
    from slung_train.onnx_import import checkpoint_from_onnx

    ckpt = checkpoint_from_onnx(init, 0.05)
    infos = ckpt["infos"][INFOS_KEY]
    actor = build_actor(infos["obs_dim"], infos["act_dim"], infos["train_cfg"]["actor"])
    sd = ckpt["actor_state_dict"]
    keys = sorted(
        {k.rsplit(".", 1)[0] for k in sd if k.startswith("mlp.") and k.endswith(".weight")},
        key=lambda k: int(k.split(".")[1]),
    )
    for key, (w, b) in zip(keys, pop.unflat(theta[None])):
        sd[f"{key}.weight"] = torch.from_numpy(np.ascontiguousarray(w[0]))
        sd[f"{key}.bias"] = torch.from_numpy(np.ascontiguousarray(b[0]))
    actor.load_state_dict(sd)
    export_onnx(
        actor,
        out,
        task_spec=infos["task_spec"],
        task_name=infos["task_name"],
        iterations=int(infos.get("onnx_iterations", 0)) + generation,
        train_command=command,
    )


def _power(base: float, n: int) -> float:
    """`base` ** `n` by n multiplications: each rounded exactly, unlike libm's `pow` (whose
    variants are chosen by CPU), so Adam's bias corrections are the same bits everywhere."""
    out = 1.0
    for _ in range(n):
        out *= base
    return out


def _save_state(path: Path, **arrays) -> None:
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(prog="python -m slung_train.es", description=__doc__.split("\n\n")[0])
    ap.add_argument("init", help="exported ONNX policy to start from (its task is flown unless --task)")
    ap.add_argument("--out", required=True, help="run directory (state.npz, log.jsonl, es_G.onnx)")
    ap.add_argument("--task", help="task file or built-in name to fly (default: the policy's own)")
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field of the flown task, e.g. --set task.race.train_gate_margin_m=0.05 "
        "(TOML value; repeatable; the exports keep the init's task)",
    )
    ap.add_argument("--generations", type=int, required=True, help="run until this many generations in all")
    ap.add_argument("--seed", type=int, default=0, help="seed of the perturbations")
    ap.add_argument("--export-every", type=int, default=10, help="write OUT/es_G.onnx every this many generations")
    ap.add_argument(
        "--threads",
        type=int,
        default=1,
        help="threads for the flights and the population's actions (the result is the same for any)",
    )
    for f in EsConfig.__dataclass_fields__.values():
        ap.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default)
    args = ap.parse_args(argv)
    cfg = EsConfig(**{f: getattr(args, f) for f in EsConfig.__dataclass_fields__})
    try:
        cfg.validate()
    except ValueError as e:
        ap.error(str(e))
    if args.generations < 1 or args.export_every < 1 or args.threads < 1:
        ap.error("--generations, --export-every and --threads must be >= 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m slung_train.es " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
    )
    pop = Population(args.init)
    mask = pop.mask(cfg.layers)
    n = pop.theta0.size
    state_path = out / "state.npz"
    init_digest = hashlib.sha256(pop.theta0.tobytes() + pop.mean.tobytes() + pop.denom.tobytes()).hexdigest()
    z, m1, m2, gen = np.zeros(n), np.zeros(n), np.zeros(n), 0
    if state_path.exists():
        st = np.load(state_path)
        if st["z"].shape != (n,):
            raise SystemExit(f"{state_path}: {st['z'].shape[0]} weights, {args.init} has {n}")
        if "init_sha256" in st.files and str(st["init_sha256"]) != init_digest:
            raise SystemExit(
                f"{state_path}: written from another starting policy than {args.init} (its weights' "
                f"sha256 {str(st['init_sha256'])[:12]}…, this one's {init_digest[:12]}…): "
                f"remove {out} to start over"
            )
        z, m1, m2, gen = st["z"], st["m1"], st["m2"], int(st["generation"])
        print(f"resuming {out} at generation {gen}", flush=True)
    with open(out / "config.json", "w") as fh:
        json.dump({"init": args.init, "command": command, "overrides": args.overrides, **asdict(cfg)}, fh, indent=1)
    spec = contextlib.nullcontext(args.task) if args.task else task_file(pop.task_spec)
    pairs = cfg.population // 2
    members = 1 + cfg.population
    summary: dict = {}

    def export_due() -> None:
        """Exports the current weights if this generation is due one (also on a resume that
        was killed between saving the state and exporting)."""
        path = out / f"es_{gen}.onnx"
        if gen > 0 and (gen % args.export_every == 0 or gen == args.generations) and not path.exists():
            export(pop, args.init, pop.theta0 + pop.scale * z.astype(np.float32), path, command, gen)

    export_due()
    with spec as task, open(out / "log.jsonl", "a") as log:
        try:
            env = slung.VecEnv(
                task,
                num_envs=members * cfg.starts,
                seed=0,
                threads=args.threads,
                mode="eval",
                auto_reset=False,
                overrides=args.overrides,
            )
        except ValueError as e:
            raise SystemExit(f"es: the task to fly: {e}") from None
        if (env.num_obs, env.num_actions) != (pop.obs_dim, pop.act_dim):
            raise SystemExit(
                f"{args.init} takes (obs {pop.obs_dim}, actions {pop.act_dim}), the task gives "
                f"({env.num_obs}, {env.num_actions})"
            )
        while gen < args.generations:
            t0 = time.time()
            rng = np.random.default_rng([args.seed, gen])
            eps = rng.standard_normal((pairs, n)).astype(np.float32) * mask
            starts_env = slung.VecEnv(
                task,
                num_envs=cfg.starts,
                seed=cfg.start_seed + gen,
                threads=1,
                mode="eval",
                auto_reset=False,
                overrides=args.overrides,
            )
            starts = [starts_env.snapshot(j).with_training(cfg.openings == "train") for j in range(cfg.starts)]
            centre = pop.theta0 + pop.scale * z.astype(np.float32)
            step = cfg.sigma * pop.scale * eps
            theta = np.concatenate([centre[None], centre + step, centre - step]).astype(np.float32)
            flights = fly(pop, theta, env, starts, cfg.seconds, args.threads)
            sc = scores(cfg, flights)
            ranks = centred_ranks(sc[1:])
            grad = ((ranks[:pairs] - ranks[pairs:])[:, None] * eps).sum(axis=0) / (2 * pairs * cfg.sigma)
            # Adam ascent on the normalized weights z.
            gen += 1
            z_before = z
            m1 = 0.9 * m1 + 0.1 * grad
            m2 = 0.999 * m2 + 0.001 * grad**2
            z = z + cfg.lr * (m1 / (1 - _power(0.9, gen))) / (np.sqrt(m2 / (1 - _power(0.999, gen))) + 1e-8)
            fl, fy = flights["first_lap"][0], flights["flying_lap"][0]
            summary = {
                "generation": gen,
                "score_centre": float(sc[0]),
                "score_mean": float(sc[1:].mean()),
                "score_best": float(sc[1:].max()),
                "centre_crashes": int(flights["crashed"][0].sum()),
                "centre_first_lap_best": None if np.isnan(fl).all() else float(np.nanmin(fl)),
                "centre_first_lap_mean": None if np.isnan(fl).all() else float(np.nanmean(fl)),
                "centre_flying_lap_mean": None if np.isnan(fy).all() else float(np.nanmean(fy)),
                "centre_gates_mean": float(flights["gates"][0].mean()),
                "members_crashed": float(flights["crashed"][1:].mean()),
                "step_rms": float(np.sqrt(np.mean((z - z_before) ** 2))),
                "wall_s": round(time.time() - t0, 2),
            }
            log.write(json.dumps(summary) + "\n")
            log.flush()
            print(json.dumps(summary), flush=True)
            _save_state(state_path, z=z, m1=m1, m2=m2, generation=np.array(gen), init_sha256=np.array(init_digest))
            export_due()
    return summary


if __name__ == "__main__":
    main()
