"""Do two threads change a PPO run? Trains each stage kind of the race3 recipe for a few
iterations from scratch with `--threads 1 --torch-threads 1` and with 2 and 2, and compares every
tensor of the final checkpoints (actor, critic, Adam state) and the seconds per iteration.

Run from the repository root, nothing else running: `python experiments/results/threads/check.py`
(output: `check.txt`)."""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

RECIPES = Path("policies/recipes/race3")
ITERATIONS = 20
#: The race3 recipe's stage kinds: (name, task, options).
KINDS = [
    ("open: race3, 100 envs x 64 steps, 10 epochs of 4", "race3",
     ["--envs", "100", "--steps-per-env", "64", "--epochs", "10", "--mini-batches", "4"]),
    ("cont: 200 envs x 32 steps, 4 epochs of 4", str(RECIPES / "scratch_cont.toml"),
     ["--envs", "200", "--steps-per-env", "32", "--epochs", "4", "--mini-batches", "4"]),
    ("low: 200 envs x 32 steps, 2 epochs of 8", str(RECIPES / "scratch_fine.toml"),
     ["--envs", "200", "--steps-per-env", "32", "--epochs", "2", "--mini-batches", "8"]),
]


def train(task: str, options: list[str], threads: int, out: Path) -> dict:
    cmd = [sys.executable, "-m", "slung_train.train", "--task", task, "--iterations", str(ITERATIONS),
           "--seed", "0", "--set", "task.race.observe_gates=2", "--threads", str(threads),
           "--torch-threads", str(threads), "--no-export", "--quiet", "--out", str(out), *options]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "train_summary.json").read_text())


def tensors(out: Path) -> list[tuple[str, torch.Tensor]]:
    saved = torch.load(out / f"model_{ITERATIONS - 1}.pt", map_location="cpu", weights_only=False)
    found = []
    for key in ("actor_state_dict", "critic_state_dict"):
        found += [(f"{key}.{k}", v) for k, v in saved[key].items()]
    for i, st in saved["optimizer_state_dict"]["state"].items():
        found += [(f"adam.{i}.{k}", v) for k, v in st.items() if torch.is_tensor(v)]
    return found


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name, task, options in KINDS:
            runs = {}
            for threads in (1, 2):
                out = Path(tmp) / f"{len(runs)}-{threads}-{time.monotonic_ns()}"
                summary = train(task, options, threads, out)
                runs[threads] = (summary, tensors(out))
            (s1, t1), (s2, t2) = runs[1], runs[2]
            same = len(t1) == len(t2) and all(ka == kb and torch.equal(a, b) for (ka, a), (kb, b) in zip(t1, t2))
            print(f"{name}: {ITERATIONS} iterations, {len(t1)} tensors {'identical' if same else 'DIFFER'}; "
                  f"s/iteration {s1['iteration_time_s']:.3f} (1 thread) / {s2['iteration_time_s']:.3f} (2); "
                  f"update {s1['learn_time_s'] / ITERATIONS:.3f} / {s2['learn_time_s'] / ITERATIONS:.3f} s", flush=True)


if __name__ == "__main__":
    main()
