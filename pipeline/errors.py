"""Typed errors of the pipeline, so a caller can tell bad input from a bug.

The CLI prints any :class:`KinefitError` as one line on stderr and exits non-zero; the web app
turns it into a 4xx. Each carries enough context (file, line, frame) to fix the input.
"""

from __future__ import annotations

from pathlib import Path


class KinefitError(Exception):
    """Base class of every error Kinefit raises on purpose."""


class SequenceFormatError(KinefitError, ValueError):
    """A skeleton file (or body) that cannot be read: names the source and, where it applies,
    the line (text formats) or frame/joint (JSON) of the first problem."""

    def __init__(self, message: str, *, source: str | Path | None = None, line: int | None = None):
        self.message = message
        self.source = None if source is None else str(source)
        self.line = line
        where = self.source or "<input>"
        if line is not None:
            where = f"{where}:{line}"
        super().__init__(f"{where}: {message}")
