"""Train a slung task with rsl-rl's PPO (`OnPolicyRunner`) on the Rust vectorized env.

    python -m slung_train.train --task hover1 --iterations 300 --envs 100 --seed 0 \\
        --out runs/hover1 --threads 1 --export policies/hover1.onnx
    python -m slung_train.train --resume runs/hover1/model_299.pt --iterations 200

Writes into `--out`: TensorBoard event files (rsl-rl's logger), checkpoints `model_<it>.pt`
(atomically: a temporary file then `os.replace`), `task.toml` (the full task), `train_cfg.json`
(the rsl-rl configuration), `train_summary.json` (timings, final reward) and, unless
`--export` names another path, `policy.onnx` (see `slung_train.export`).

Checkpoints are rsl-rl checkpoints with `infos["slung"]` added (task TOML, sizes, the rsl-rl
configuration, the command line), enough to rebuild and export the actor alone.

The package: `cli` (the options, their checks, `main`), `runner` (the env, the rsl-rl
configuration, `SlungRunner`, the run and its summary), `finetune` (`--resume`, `--init-from`,
`--grow-obs`, the std options, the critic warm-up and rate, the anchor), `progress` (a tqdm bar
on a terminal, rsl-rl's per-iteration block otherwise, nothing under `--quiet`), `distributed`
(torchrun ranks, `--nproc`'s launch) and `distributed_runner` (`SlungDistributedRunner`: rsl-rl's
multi-process mode on gloo).
"""

from slung_train.train.cli import main, parse_args, parse_std, validate
from slung_train.train.finetune import (
    AnchorToStart,
    WarmStart,
    anchor_to_start,
    critic_warmup,
    fit_new_normalizer_entries,
    grow_observation,
    set_action_std,
    split_critic_rate,
)
from slung_train.train.runner import SlungLogger, SlungPPO, SlungRunner, make_train_cfg, train

__all__ = [
    "AnchorToStart",
    "SlungLogger",
    "SlungPPO",
    "SlungRunner",
    "WarmStart",
    "anchor_to_start",
    "critic_warmup",
    "fit_new_normalizer_entries",
    "grow_observation",
    "main",
    "make_train_cfg",
    "parse_args",
    "parse_std",
    "set_action_std",
    "split_critic_rate",
    "train",
    "validate",
]
