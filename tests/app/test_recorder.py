"""The coach page's recorder of the live source: a take under way is never thrown away by
a second start (another page's, a second click); it is stopped first."""

import numpy as np
import pytest

from app.recorder import Recorder, RecordingError


def _frame(t: float) -> dict:
    return {"positions": np.zeros((15, 3)), "confidence": np.ones(15), "timestamp": t}


def test_a_second_start_is_refused_and_the_take_under_way_kept():
    recorder = Recorder()
    recorder.start()
    for i in range(40):
        recorder.offer(_frame(i / 30))
    with pytest.raises(RecordingError, match=r"being recorded \(40 frames so far\): stop it"):
        recorder.start()
    recorder.offer(_frame(40 / 30))
    take = recorder.stop()
    assert len(take["frames"]) == 41 and not recorder.active
    with pytest.raises(RecordingError, match="no recording is running"):
        recorder.stop()
    recorder.start()  # once stopped, a new take
    assert recorder.active and recorder.n_frames == 0
