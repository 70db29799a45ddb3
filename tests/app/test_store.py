"""SQLite store: schema on start, sessions and reps, the templates' mirror, nothing lost."""

import queue
import sqlite3

import numpy as np

from app.hub import Hub
from app.live import Live
from app.sources import SourceSpec
from app.store import MIGRATIONS, Store

REP = {
    "start_frame": 0, "end_frame": 60, "exercise": "deep_squat", "template": "deep_squat-0001",
    "distance": 0.01, "score": 81.5, "standard": True, "cues": ["fine"], "tempo_s": 2.0,
    "rom_deg": {"right_knee": 110.0}, "side": "as_template",
}  # fmt: skip


def test_sessions_and_reps_survive_a_restart(tmp_path):
    store = Store(tmp_path / "db.sqlite3")
    session = store.start_session({"kind": "sim", "label": "simulator: deep_squat"})
    store.add_rep(session, REP)
    store.add_rep(session, {**REP, "score": 60.0})
    store.add_rep(session, {**REP, "exercise": "unknown", "score": 0.0})
    store.close()  # a crash: the session was never ended

    again = Store(tmp_path / "db.sqlite3")
    (listed,) = again.sessions()
    assert listed["n_reps"] == 2 and listed["mean_score"] == 70.8  # unknown reps not counted
    assert listed["ended_at"] is not None  # closed on start, not left "running"
    reps = again.reps(session)
    assert [r["number"] for r in reps] == [1, 2, 3] and reps[0]["cues"] == ["fine"]
    assert again.session(999) is None


def test_a_rep_not_judged_counts_as_done_but_not_in_the_mean_score(tmp_path):
    store = Store(tmp_path / "db.sqlite3")
    session = store.start_session({"kind": "sim"})
    store.add_rep(session, REP)
    store.add_rep(session, {**REP, "score": 1.0, "standard": False, "judged": False})
    assert store.session(session)["n_reps"] == 2
    assert store.session(session)["mean_score"] == 81.5  # the blind rep's 1 is no judgement
    assert [r.get("judged", True) for r in store.reps(session)] == [True, False]
    store.add_rep(store.start_session({"kind": "sim"}), {**REP, "judged": False})
    assert store.sessions()[0]["mean_score"] is None  # nothing judged: no mean


def test_schema_is_versioned_and_uses_wal(tmp_path):
    Store(tmp_path / "db.sqlite3").close()
    db = sqlite3.connect(tmp_path / "db.sqlite3")
    assert db.execute("PRAGMA user_version").fetchone()[0] == len(MIGRATIONS)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_templates_mirror_follows_the_library_index(tmp_path):
    store = Store(tmp_path / "db.sqlite3")
    entry = {"id": "squat-0000", "exercise": "squat", "correct": True, "error": None,
             "n_frames": 50, "fps": 30.0, "source": "x", "group": "p1"}  # fmt: skip
    store.sync_templates([entry, {**entry, "id": "squat-0001", "correct": False, "error": "bad"}])
    assert [t["id"] for t in store.templates("squat")] == ["squat-0000", "squat-0001"]
    store.sync_templates([entry])
    assert store.template("squat-0001") is None and store.template("squat-0000") == entry


def test_recordings_round_trip(tmp_path):
    store = Store(tmp_path / "db.sqlite3")
    take = {"fps": 30.0, "layout": "kinefit15", "frames": [[[0.0, 1.0, 2.0]] * 15] * 3}
    assert store.recording(store.add_recording(take)) == take


def test_a_withdrawn_rep_is_deleted_and_the_later_ones_numbered_on(tmp_path):
    """The live coach takes a rep back when the next one shows it was that rep's set-up."""
    store = Store(tmp_path / "db.sqlite3")
    session = store.start_session({"kind": "sim"})
    store.add_rep(session, {**REP, "exercise": "deadlift", "start_frame": 52, "end_frame": 126})
    store.add_rep(session, {**REP, "exercise": "unknown", "start_frame": 60, "end_frame": 100})
    assert store.withdraw_rep(session, 52, 126)
    assert not store.withdraw_rep(session, 52, 126)  # gone; nothing else is touched
    assert not store.withdraw_rep(session + 1, 60, 100)  # another session's frames
    store.add_rep(session, {**REP, "exercise": "sit_to_stand", "start_frame": 90, "end_frame": 177})
    reps = store.reps(session)
    assert [(r["number"], r["exercise"]) for r in reps] == [(1, "unknown"), (2, "sit_to_stand")]
    assert store.session(session)["n_reps"] == 1


def test_the_app_takes_back_a_withdrawn_rep_from_its_count_and_history(tmp_path):
    """What the worker sends when the live coach took back its last rep (``withdraws``):
    the stored rep goes, and the session's count stays that of the reps still standing."""
    store = Store(tmp_path / "db.sqlite3")
    live = Live(store=store, hub=Hub(), templates_dir=str(tmp_path), spec=SourceSpec())
    live._new_session()
    set_up = {**REP, "exercise": "deadlift", "start_frame": 52, "end_frame": 126}
    live._handle({"type": "rep", "count": 1, **set_up})
    frames = {"start_frame": 52, "end_frame": 126}
    first = {**REP, "exercise": "sit_to_stand", "start_frame": 90, "end_frame": 177}
    live._handle({"type": "rep", "count": 1, **first, "withdraws": frames, "end_index": 180})
    assert live.count == 1 and live.last_rep["withdraws"] == frames
    assert live.last_rep["end_index"] == 180  # where the plot marks it
    assert [r["exercise"] for r in store.reps(live.session_id)] == ["sit_to_stand"]
    assert not {"withdraws", "end_index"} & set(store.reps(live.session_id)[0])


def test_a_rep_the_old_source_sent_after_a_switch_goes_to_its_own_session(tmp_path):
    """The worker takes the switch a moment after the app does: a rep it finished
    meanwhile was stored (and counted) in the new source's session (a 1-frame replay's
    session showed a deep squat)."""
    store = Store(tmp_path / "db.sqlite3")
    old = SourceSpec()
    live = Live(store=store, hub=Hub(), templates_dir=str(tmp_path), spec=old)
    live._new_session()
    live._commands = queue.Queue()  # where the worker would take the switch from
    before = live.session_id
    after = live.switch(SourceSpec(kind="sim", exercise="lateral_raise"))
    live._handle({"type": "rep", "count": 1, "source": old.model_dump(), **REP})
    assert [r["exercise"] for r in store.reps(before)] == ["deep_squat"]
    assert store.reps(after) == [] and live.count == 0 and live.last_rep is None
    new = {**REP, "exercise": "lateral_raise"}
    live._handle({"type": "rep", "count": 1, "source": live.spec.model_dump(), **new})
    assert [r["exercise"] for r in store.reps(after)] == ["lateral_raise"] and live.count == 1
    assert "source" not in store.reps(after)[0]


def test_frames_the_old_source_sent_after_a_switch_are_not_passed_on(tmp_path):
    """Frames carry the count and the pose: the old source's, still in the queue when the
    app switched, showed the old count again on a page that had just cleared it."""
    store = Store(tmp_path / "db.sqlite3")
    passed: list[dict] = []
    live = Live(store=store, hub=Hub(), templates_dir=str(tmp_path), spec=SourceSpec(),
                on_frame=passed.append)  # fmt: skip
    live._new_session()
    live._commands = queue.Queue()
    frame = {"type": "frame", "index": 7, "captured": 0.0, "count": 10,
             "positions": np.zeros((15, 3)), "confidence": np.ones(15)}  # fmt: skip
    live._handle(frame)
    new = SourceSpec(kind="sim", exercise="lateral_raise")
    live.switch(new)
    live._handle(frame)  # sent before the worker took the switch
    live._handle({"type": "status", "state": "running", "source": SourceSpec().model_dump()})
    live._handle(frame)  # the old source's last words change nothing
    assert passed == [frame]
    live._handle({"type": "status", "state": "starting", "source": new.model_dump()})
    first = {**frame, "index": 0, "count": 0}
    live._handle(first)
    assert passed == [frame, first]
