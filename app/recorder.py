"""Recording a reference move from the live stream, for the coach page.

The web process sees every fused frame on its way to the hub; while a recording runs they
are kept here (at most :data:`MAX_SECONDS`), and ``stop`` hands back the take as a kinefit15
skeleton sequence (DESIGN.md's JSON), which the API stores and the coach trims and saves.
"""

from __future__ import annotations

import threading

import numpy as np

from pipeline.errors import KinefitError
from pipeline.io import sequence_to_dict
from pipeline.sequence import SkeletonSequence

MAX_SECONDS = 60.0


class RecordingError(KinefitError, ValueError):
    """A recording request that does not fit the recorder's state."""


class Recorder:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._frames: list[tuple[np.ndarray, np.ndarray]] | None = None
        self._times: list[float] = []

    @property
    def active(self) -> bool:
        return self._frames is not None

    @property
    def n_frames(self) -> int:
        with self._lock:
            return len(self._frames or ())

    def start(self) -> None:
        """RecordingError while a take is under way: another page's (or a second click's)
        start threw that take away without a word."""
        with self._lock:
            if self._frames is not None:
                raise RecordingError(
                    f"a take is being recorded ({len(self._frames)} frames so far): stop it first"
                )
            self._frames, self._times = [], []

    def offer(self, frame: dict) -> None:
        """Called for every live frame; keeps it while recording."""
        with self._lock:
            if self._frames is None or len(self._times) >= MAX_SECONDS * 30:
                return
            self._frames.append((frame["positions"], frame["confidence"]))
            self._times.append(frame["timestamp"])

    def stop(self) -> dict:
        """The take as a sequence dict; RecordingError if nothing (or too little) came."""
        with self._lock:
            frames, times, self._frames = self._frames, self._times, None
        if frames is None:
            raise RecordingError("no recording is running (start one first)")
        if len(frames) < 2:
            raise RecordingError("the recording holds fewer than 2 frames: is a source running?")
        span = times[-1] - times[0]
        fps = (len(times) - 1) / span if span > 0 else 30.0
        seq = SkeletonSequence(
            round(fps, 3),
            "kinefit15",
            np.stack([p for p, _ in frames]).astype(np.float64),
            np.stack([c for _, c in frames]).astype(np.float64),
            {"source": "live recording"},
        )
        return sequence_to_dict(seq)
