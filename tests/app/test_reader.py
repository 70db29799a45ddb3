"""The worker's source reader: a file waits for the worker, a camera does not."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.reader import Reader, SourceEnded
from app.sources import color_frames
from pipeline.camera import CameraRig
from pipeline.frame import Frame


def _source(n: int, done: threading.Event):
    try:
        for i in range(n):
            yield Frame(index=i, timestamp=i / 30, camera=CameraRig())
    finally:
        done.set()


def _drain(reader: Reader) -> list[int]:
    indices = []
    with pytest.raises(SourceEnded):
        while True:
            frame = reader.get(timeout=5.0)
            assert frame is not None
            indices.append(frame.index)
    return indices


def test_a_file_waits_for_the_worker_and_none_of_its_frames_is_missed():
    done = threading.Event()
    reader = Reader(_source(50, done))
    assert not done.wait(0.3)  # two frames read ahead, then the source waits
    assert _drain(reader) == list(range(50)) and reader.missed == 0


def test_a_camera_is_read_at_its_pace_and_the_worker_gets_its_newest_frames():
    done = threading.Event()
    reader = Reader(_source(200, done), keep_latest=True)
    assert done.wait(5.0)  # read to its end while nobody took a frame
    assert _drain(reader) == [198, 199] and reader.missed == 198


def test_a_cameras_frames_are_stamped_when_they_arrive_a_files_by_their_number():
    images = [np.zeros((4, 6, 3), np.uint8)] * 3
    arrivals = iter([10.0, 10.05, 10.2])
    camera = list(color_frames(iter(images), 30.0, clock=lambda: next(arrivals)))
    assert [f.timestamp for f in camera] == pytest.approx([0.0, 0.05, 0.2])
    video = list(color_frames(iter(images), 25.0))
    assert [f.timestamp for f in video] == pytest.approx([0.0, 0.04, 0.08])
    assert (video[0].color == images[0][:, ::-1]).all()
