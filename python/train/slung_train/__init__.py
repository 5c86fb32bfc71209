"""slung_train: PPO training (rsl-rl) of slung tasks on the Rust vectorized env.

Modules: `slung_train.env` (the rsl-rl `VecEnv` adapter), `slung_train.train` (the training
script, ``python -m slung_train.train``: `cli`, `runner`, `finetune`), `slung_train.checkpoint`
(training checkpoints), `slung_train.export` (ONNX export of a policy or a checkpoint,
``python -m slung_train.export``), `slung_train.policy` (the evaluator of an exported
policy, on `slung.ExactMlp`), `slung_train.onnx_import` (an exported policy back into a checkpoint),
`slung_train.demo` (demonstration starts), `slung_train.binary` (the `slung` binary's lookup),
the recipes (`recipe`, `recipe_file`) and the tools `scan`, `flight`, `es` (python/README.md).
The research tools (`mppi`, `distill`, `reference`, the retired point-mass solver) are in
`experiments/tools/`.
"""

__all__ = ["SlungVecEnv"]


def __getattr__(name: str):
    # Lazy: importing the package does not import torch.
    if name == "SlungVecEnv":
        from slung_train.env import SlungVecEnv

        return SlungVecEnv
    raise AttributeError(name)
