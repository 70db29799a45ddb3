"""Damaged template files (app/library.py): skipped with a warning, never a crash; a corrupt
index keeps the last good list and refuses writes until it is repaired."""

import logging
import os

import pytest

from app.library import GuardedLibrary
from pipeline.coach.coach import Coach
from pipeline.coach.reps import split_reps
from pipeline.coach.templates import TemplateError, TemplateLibrary
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession


@pytest.fixture
def library(tmp_path):
    library = GuardedLibrary(tmp_path / "templates", create=True)
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=3, seed=2))
    seq = SkeletonSequence(30.0, "kinefit15", session.truth)
    for start, end in split_reps(seq):  # three reps: a still tail is no template
        library.add(seq.slice(start, end + 1), "deep_squat", group=f"p{start}")
    return library


def test_a_corrupt_template_file_is_skipped_with_a_warning(library, caplog):
    bad = library.templates()[1]
    (library.root / "templates" / f"{bad.id}.json").write_text('{"fps": 30, "frames": [[')
    again = GuardedLibrary(library.root)
    with caplog.at_level(logging.WARNING, logger="kinefit"):
        listed = [t.id for t in again.templates()]
    assert bad.id not in listed and len(listed) == 2
    assert any(bad.id in r.getMessage() for r in caplog.records)
    assert again.problems and bad.id in again.problems[0]
    assert "deep_squat" in Coach(again).models()  # the coach builds on the rest
    again.remove(bad.id)  # and the damaged one can still be deleted
    assert not again.problems


def test_a_corrupt_index_keeps_the_last_good_list_and_refuses_writes(library):
    good = [t.id for t in library.templates()]
    (library.root / "index.json").write_text("{not json")
    assert [t.id for t in library.templates()] == good
    assert "corrupt index" in library.problems[0]
    with pytest.raises(TemplateError, match="repair or remove"):
        library.remove(good[0])
    fresh = GuardedLibrary(library.root)  # a start with a corrupt index: no templates, no crash
    assert fresh.templates() == [] and fresh.index_problem


def test_an_index_of_the_wrong_shape_says_what_an_index_holds(library):
    """It said "Template() argument after ** must be a mapping, not str"."""
    (library.root / "index.json").write_text('{"templates": ["deep_squat-0000"]}')
    with pytest.raises(TemplateError, match=r'corrupt index \(not an object whose "templates"'):
        TemplateLibrary(library.root).templates()


def test_a_repaired_index_is_known_at_once(library):
    """The server's health went on naming a repaired index, and its deletes were refused,
    until some other request re-read the folder."""
    index = library.root / "index.json"
    good = index.read_text()
    library.templates()
    index.write_text("{not json")
    assert "corrupt index" in library.problems[0]
    broken = index.stat().st_mtime_ns
    index.write_text(good)  # as a person would, seconds later: changes are told by mtime
    os.utime(index, ns=(broken + 10**9, broken + 10**9))
    assert library.problems == []  # nothing else asked in between
    library.remove(library.templates()[0].id)


def test_a_thread_listing_during_another_threads_refresh_waits_for_its_checks(library):
    """The live worker's frame loop and its coach's refit thread share one library: a
    listing taken while the other thread's refresh was still checking the new files would
    hold a damaged one the check was about to skip, and the refit would raise on it."""
    import threading

    reader = GuardedLibrary(library.root)
    assert len(reader.templates()) == 3
    seq = library.sequence(library.templates()[0])
    bad = library.add(seq.slice(1, seq.n_frames), "deep_squat", group="p-late")
    (library.root / "templates" / f"{bad.id}.json").write_text("{")  # damaged once enrolled
    checking, release, check = threading.Event(), threading.Event(), reader._check_files

    def slow_check():
        checking.set()
        assert release.wait(30)
        check()

    reader._check_files = slow_check
    refresher = threading.Thread(target=reader.refresh)
    refresher.start()
    assert checking.wait(30)
    listed: list = []
    lister = threading.Thread(target=lambda: listed.append(reader.templates()))
    lister.start()
    lister.join(0.5)
    assert lister.is_alive() and not listed  # it waits for the refresh under way
    release.set()
    refresher.join(30)
    lister.join(30)
    assert len(listed[0]) == 3 and bad.id not in {t.id for t in listed[0]}
