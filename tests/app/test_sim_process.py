"""The simulator's frames from a process of their own: the same frames, the child gone once
they are no longer read, the next source's child started ahead and taken by a switch, and
a failure said by the worker's side."""

import os
from itertools import islice
from pathlib import Path

import numpy as np
import pytest

from app import sim_process
from app.sim_process import SPARE_AFTER_FRAMES, simulated_frames
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import stream


def _children() -> int:
    """Running processes of ``python -m app.sim_process`` started by this one (a server
    elsewhere on the machine has its own, which come and go as they like)."""
    count = 0
    for process in Path("/proc").glob("[0-9]*"):
        try:
            state, parent = (process / "stat").read_text().rsplit(")", 1)[1].split()[:2]
            ours = int(parent) == os.getpid() and state != "Z"
            count += ours and b"app.sim_process" in (process / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):  # it ended while we looked
            continue
    return count


def test_the_frames_are_the_simulators_and_the_child_ends_with_them():
    spec = SessionSpec(exercise="lateral_raise", reps=2, seed=3, distance=3.0)
    sim_process.close_spare()  # an earlier test's
    before = _children()
    frames = simulated_frames(spec)
    got = list(islice(frames, 40))
    assert _children() == before + 1
    frames.close()
    assert _children() == before
    expected = [s.frame for s in islice(stream(spec, loop=True), 40)]
    for a, b in zip(got, expected, strict=True):
        assert (a.index, a.timestamp) == (b.index, b.timestamp)
        np.testing.assert_array_equal(a.depth, b.depth)
        np.testing.assert_array_equal(a.skeleton.positions, b.skeleton.positions)
        np.testing.assert_array_equal(a.keypoints.pixels, b.keypoints.pixels)


def test_a_failing_simulator_is_an_error_on_the_workers_side():
    spec = SessionSpec(exercise="deep_squat")
    object.__setattr__(spec, "exercise", "no_such_exercise")  # past the spec's own check
    with pytest.raises(RuntimeError, match=r"the simulator failed: KeyError.*no_such_exercise"):
        next(simulated_frames(spec))


def test_a_running_source_starts_the_next_ones_child_which_a_switch_takes():
    sim_process.close_spare()
    before = _children()
    frames = simulated_frames(SessionSpec(exercise="deep_squat", seed=1))
    list(islice(frames, SPARE_AFTER_FRAMES - 1))
    assert _children() == before + 1  # not while the source starts
    next(frames)
    assert _children() == before + 2  # the spare
    frames.close()
    assert _children() == before + 1
    switched = simulated_frames(SessionSpec(exercise="lateral_raise", seed=2))
    assert next(switched).index == 0
    assert _children() == before + 1  # the spare took the new spec; none started
    switched.close()
    assert _children() == before


def test_a_spare_nobody_takes_ends_with_its_stdin_without_a_word():
    spare = sim_process._start()
    spare.stdin.close()  # as when the worker that started it is gone
    assert spare.wait(timeout=120) == 0
