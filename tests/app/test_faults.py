"""Fault injection into the worker's source (app/faults.py): it raises, returns NaN, stalls,
vanishes and comes back, drops frames, changes resolution — and the worker reports each and
recovers, with no restart (through the real server: tests/e2e/test_resilience.py)."""

import itertools

import pytest

from app import faults, worker
from app.faults import FaultSpec
from app.sources import SourceSpec
from tests.app.running import collected, kinds
from tests.conftest import library_of


@pytest.fixture(scope="module")
def templates(tmp_path_factory, default_templates) -> str:
    """The default enrolment's deep squats, the simulator's exercise: these tests are about
    frames and states, and each worker's first fit of all 132 templates took ~4 s of CPU."""
    return str(library_of(default_templates, tmp_path_factory.mktemp("templates"), {"deep_squat"}))


@pytest.fixture(autouse=True)
def fresh_devices():
    faults.forget()


def _frames_after(messages, check) -> int:
    """Frames delivered after the first message that passes ``check``."""
    index = next((i for i, m in enumerate(messages) if check(m)), None)
    return 0 if index is None else len(kinds(messages[index:], "frame"))


def _status(state, text=""):
    return lambda m: m["type"] == "status" and m["state"] == state and text in m.get("error", "")


CASES = {
    "raise": (FaultSpec(kind="raise", after=5), _status("error", "the source raised")),
    "vanish": (
        FaultSpec(kind="vanish", after=5, seconds=1.0),
        _status("error", "unplugged"),  # reopening fails while it is away
    ),
    "stall": (FaultSpec(kind="stall", after=5, seconds=1.6), _status("stalled")),
    "nan": (
        FaultSpec(kind="nan", after=5, frames=50),
        lambda m: m["type"] == "status" and m["state"] == "running" and m["person"] is False,
    ),
    "resize": (
        FaultSpec(kind="resize", after=5),
        lambda m: m["type"] == "status" and m.get("resized", 0) > 0,
    ),
}


@pytest.mark.parametrize("kind", CASES)
def test_the_worker_reports_a_fault_and_recovers(templates, kind):
    fault, seen = CASES[kind]
    spec = SourceSpec(kind="sim", fault=fault)
    messages = collected(templates, spec, lambda ms: _frames_after(ms, seen) >= 25, timeout=40)
    assert any(seen(m) for m in messages)
    after = messages[next(i for i, m in enumerate(messages) if seen(m)) :]
    frames = kinds(after, "frame")
    assert len(frames) >= 25  # it goes on (or comes back) by itself
    if kind == "nan":
        status = kinds(after, "status")
        assert any(s["person"] for s in status[1:]) or frames[-1]["positions"].any()
    if kind == "resize":
        assert kinds(after, "status")[-1]["skipped"] < 5


def test_dropped_frames_leave_gaps_and_the_stream_goes_on(templates):
    spec = SourceSpec(kind="sim", fault=FaultSpec(kind="drop", after=10, frames=40))
    messages = collected(templates, spec, lambda ms: len(kinds(ms, "frame")) >= 60, timeout=40)
    indices = [m["index"] for m in kinds(messages, "frame")]
    gaps = sum(b - a > 1 for a, b in itertools.pairwise(indices))
    assert gaps >= 5 and indices[-1] > 50


def test_a_source_slow_to_give_its_first_frame_is_starting_not_stalled(templates):
    """A camera opening or the simulator's process starting takes a second or two before
    the first frame: that is no stall, and the pages said "source stalled" at every
    switch. The same wait after frames came is one."""
    slow = FaultSpec(kind="stall", after=0, seconds=2.5)
    spec = SourceSpec(kind="sim", fault=slow)
    messages = collected(templates, spec, lambda ms: len(kinds(ms, "frame")) >= 5, timeout=40)
    before = messages[: next(i for i, m in enumerate(messages) if m["type"] == "frame")]
    waiting = [m for m in kinds(before, "status") if m.get("waited_s") is not None]
    assert waiting, "the wait for the first frame was not reported"
    assert all(m["state"] == "starting" and "first frame" in m["doing"] for m in waiting)
    assert not [m for m in kinds(before, "status") if m["state"] == "stalled"]


def test_a_stalled_stream_is_reopened_and_a_source_yet_to_start_is_waited_for_longer(
    templates, monkeypatch
):
    """A stream that stops is reopened after ``STALL_GIVE_UP_S``. A source that has not
    given its first frame yet is waited for ``OPEN_GIVE_UP_S``: in a loaded CI run the
    simulator's process, still starting after 15 s, was killed and started again from
    nothing, and the test's 30 s ran out on the second (session 46)."""
    monkeypatch.setattr(worker, "STALL_GIVE_UP_S", 1.0)  # the starting source waits 2 s more
    reopened = _status("error", "no frame for")
    late = SourceSpec(kind="sim", fault=FaultSpec(kind="stall", after=0, seconds=2.0))
    messages = collected(templates, late, lambda ms: len(kinds(ms, "frame")) >= 5, timeout=40)
    assert not any(reopened(m) for m in messages)
    stuck = SourceSpec(kind="sim", fault=FaultSpec(kind="stall", after=10, seconds=2.0))
    messages = collected(templates, stuck, lambda ms: _frames_after(ms, reopened) >= 5, timeout=40)
    assert (
        len(kinds(messages[: next(i for i, m in enumerate(messages) if reopened(m))], "frame"))
        >= 10
    )
