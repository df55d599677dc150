"""Progress of the symbolic engine's long stages on the terminal (``--no-progress``: none).

A tqdm bar per stage where tqdm is installed (the robot's extra brings it), otherwise one
line per stage; nothing when stderr is not a terminal, so pipes and logs stay clean.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO


class StageProgress:
    """``progress(stage, done, total)`` for :class:`~supervisor.engine.symbolic.SymbolicEngine`
    and :meth:`~supervisor.engine.symbolic_supervisor.SymbolicSupervisor.count_allowed`.

    Stages that finish within ``delay`` seconds of the start are not drawn, so a quick
    compile prints nothing."""

    def __init__(self, enabled: bool, stream: TextIO | None = None, *,
                 use_tqdm: bool | None = None, delay: float = 0.5) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.delay = delay
        self.start = time.perf_counter()
        self.stage = ""
        self.bar: Any = None
        self.tqdm: Any = None
        if enabled and use_tqdm is not False:
            try:
                from tqdm import tqdm
            except ImportError:
                if use_tqdm:
                    raise
            else:
                self.tqdm = tqdm

    def __call__(self, stage: str, done: int, total: int) -> None:
        if not self.enabled or time.perf_counter() - self.start < self.delay:
            return
        if stage != self.stage:
            self._end()
            self.stage = stage
            if self.tqdm is not None:
                self.bar = self.tqdm(total=total or None, desc=stage, file=self.stream,
                                     unit="step" if not total else "it", dynamic_ncols=True,
                                     leave=False)
            else:
                what = f" ({total:,})" if total else ""
                self.stream.write(f"deds: {stage}{what}\n")
                self.stream.flush()
        if self.bar is not None:
            self.bar.update(done - self.bar.n)

    def _end(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def close(self) -> None:
        """Remove the last bar (call when the command has its answer)."""
        self._end()
        self.stage = ""
