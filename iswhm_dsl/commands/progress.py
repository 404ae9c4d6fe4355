"""A progress line on stderr for steps that can take seconds (verify, tables, campaigns, large compiles).

``Progress(name)`` rewrites one line on stderr (``iswhm verify: equivalence...``) and clears it at
the end. It is silent when stderr is not a terminal or with ``quiet=True``, so logs, pipes and
``--json``/``--quiet`` runs never see it and the outputs stay byte-identical.
"""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, name: str, quiet: bool = False, stream=None):
        self.name = name
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = not quiet and bool(isatty and isatty())
        self.t0 = time.monotonic()
        self.shown = False

    def __call__(self, step: str) -> None:
        if not self.enabled:
            return
        text = f"iswhm {self.name}: {step}... ({time.monotonic() - self.t0:.0f} s)"
        self.stream.write("\r\x1b[K" + text)
        self.stream.flush()
        self.shown = True

    def done(self) -> None:
        if self.enabled and self.shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
        self.shown = False
