"""The worker's heartbeat (app/heartbeat.py): it speaks for work that outlasts a beat, and
only then."""

import itertools
import time

from app.heartbeat import Heartbeat

LOADING = {"type": "status", "state": "starting", "doing": "loading templates"}


def _timed(sent: list) -> Heartbeat:
    return Heartbeat(lambda message: sent.append((time.monotonic(), message)), every_s=0.5)


def test_long_work_is_said_every_beat_and_nothing_after_it():
    sent: list = []
    heart = _timed(sent)
    with heart.beating():
        start = time.monotonic()
        with heart.during(lambda: LOADING):
            time.sleep(2.6)
        end = time.monotonic()
        time.sleep(1.0)
    assert all(message is LOADING for _, message in sent)
    times = [t - start for t, _ in sent]
    # 0.5-0.75 s in, then every 0.5 s or a tick more (fewer if the machine starves the thread)
    assert 2 <= len(times) <= 5, times
    assert times[0] >= 0.5 and all(b - a >= 0.5 for a, b in itertools.pairwise(times))
    assert all(t <= end - start for t in times)  # none once the work was done


def test_work_shorter_than_a_beat_is_not_said():
    sent: list = []
    heart = _timed(sent)
    with heart.beating():
        for _ in range(40):  # a frame loop: each piece of work brief, together two seconds
            with heart.during(lambda: LOADING):
                time.sleep(0.05)
    assert sent == []


def test_nothing_beats_outside_beating():
    sent: list = []
    heart = _timed(sent)
    with heart.during(lambda: LOADING):
        time.sleep(1.2)
    assert sent == []
