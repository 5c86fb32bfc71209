"""What a training run shows while it runs: a tqdm bar over the PPO iterations when stderr is a
terminal, rsl-rl's per-iteration block on stdout otherwise, nothing under `--quiet`.

`SlungLogger` (`slung_train.train.runner`) asks `IterationProgress` whether to let rsl-rl print
its block (`print_block`) and reports each iteration to it (`iteration`). The bar goes to stderr,
so stdout keeps what a script reads (the summary JSON at the end). When stdout is a file and
stderr a terminal, both show: the file gets rsl-rl's blocks, the terminal the bar.
"""

from __future__ import annotations

import sys
from typing import IO

from tqdm import tqdm


def _is_terminal(stream: IO[str]) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


class IterationProgress:
    """The progress display of one process's training (see the module doc)."""

    def __init__(self, quiet: bool, stdout: IO[str] | None = None, stderr: IO[str] | None = None) -> None:
        stdout = sys.stdout if stdout is None else stdout
        #: Where the bar is drawn.
        self.stderr = sys.stderr if stderr is None else stderr
        #: Whether a bar is drawn: stderr is a terminal and the run is not `--quiet`.
        self.show_bar = not quiet and _is_terminal(self.stderr)
        #: Whether rsl-rl prints its per-iteration block (and slung its lines beside it) on
        #: stdout: not `--quiet`, and stdout is not the terminal the bar is drawn on.
        self.print_block = not quiet and not (self.show_bar and _is_terminal(stdout))
        self._bar: tqdm | None = None
        self._span: tuple[int, int] | None = None

    def iteration(
        self,
        it: int,
        start_it: int,
        total_it: int,
        iteration_time: float,
        mean_reward: float | None,
        extra: dict[str, str] | None = None,
    ) -> None:
        """Iteration `it` of `runner.learn`'s `[start_it, total_it)` is done, in
        `iteration_time` [s], with the mean episode return `mean_reward` (None before the first
        episode ends); `extra` adds entries to the bar's postfix. Each `learn` call (a critic
        warm-up, then the main run) gets its own bar, closed after its last iteration."""
        if not self.show_bar:
            return
        if self._bar is None or self._span != (start_it, total_it):
            self.close()
            self._bar = tqdm(
                total=total_it - start_it,
                initial=it - start_it,
                desc=f"PPO iterations {start_it}-{total_it - 1}",
                unit="it",
                file=self.stderr,
                dynamic_ncols=True,
            )
            self._span = (start_it, total_it)
        postfix = {
            "reward": "-" if mean_reward is None else f"{mean_reward:.2f}",
            "it_time": f"{iteration_time:.2f}s",
            **(extra or {}),
        }
        self._bar.set_postfix(postfix, refresh=False)
        self._bar.update(1)
        if it + 1 >= total_it:
            self.close()

    def close(self) -> None:
        """Closes the bar, if one is open (it stays on the terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
            self._span = None
