"""slung_train: PPO training (rsl-rl) of slung tasks on the Rust vectorized env.

Modules: `slung_train.env` (the rsl-rl `VecEnv` adapter), `slung_train.train` (the training
script, ``python -m slung_train.train``), `slung_train.export` (ONNX export of a policy or a
checkpoint, ``python -m slung_train.export``).
"""

__all__ = ["SlungVecEnv"]


def __getattr__(name: str):
    # Lazy: importing the package does not import torch.
    if name == "SlungVecEnv":
        from slung_train.env import SlungVecEnv

        return SlungVecEnv
    raise AttributeError(name)
