import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

from pipeline.coach.templates import (
    DuplicateTemplate,
    NewTemplate,
    TemplateError,
    TemplateLibrary,
    check_name,
)
from pipeline.sequence import SkeletonSequence


def _seq(n=20):
    return SkeletonSequence(30.0, "kinefit15", np.random.default_rng(n).normal(size=(n, 15, 3)))


def test_add_list_remove_and_reload_without_restart(tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    a = lib.add(_seq(), "deep_squat", source="a.json")
    b = lib.add(_seq(25), "deep_squat", correct=False, error="knees_caving")
    other = TemplateLibrary(tmp_path / "lib")  # e.g. the web server's copy
    assert [t.id for t in other.templates("deep_squat")] == [a.id, b.id]
    assert b.error == "knees_caving" and not b.correct
    np.testing.assert_array_equal(other.sequence(a).positions, _seq().positions)
    lib.remove(a.id)
    assert [t.id for t in other.templates()] == [b.id]
    assert not (tmp_path / "lib" / "templates" / f"{a.id}.json").exists()


def test_a_library_made_not_to_refresh_reads_the_index_only_when_asked(tmp_path):
    """The live worker's: one frame sees one version of the library."""
    writer = TemplateLibrary(tmp_path / "lib", create=True)
    a = writer.add(_seq(), "deep_squat")
    held = TemplateLibrary(tmp_path / "lib", auto_refresh=False)
    assert held.templates() == [] and held.version is None  # not read yet
    assert held.refresh()
    version = held.version
    writer.add(_seq(25), "deep_squat")
    assert held.templates() == [a] and held.version == version
    assert held.refresh() and len(held.templates()) == 2 and held.version != version


def test_names_are_checked_and_folders_must_exist(tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    for bad in ("../etc", "..", "", "a/b", " squat", "squat ", "<b>", "x" * 65, "a\\b"):
        with pytest.raises(TemplateError, match="must be 1-64 letters"):
            lib.add(_seq(), bad)
    named = [lib.add(_seq(), name) for name in ("Deep Squat", "Exercise1", "a.b-c")]
    assert [t.exercise for t in named] == ["Deep Squat", "Exercise1", "a.b-c"]
    assert [t.id for t in named] == ["deep_squat-0000", "exercise1-0001", "a_b_c-0002"]
    names = TemplateLibrary(tmp_path / "lib").exercises()
    assert names == ["Deep Squat", "Exercise1", "a.b-c"]
    with pytest.raises(TemplateError, match="missing: no such folder"):
        TemplateLibrary(tmp_path / "missing")
    with pytest.raises(TemplateError, match="no template"):
        lib.remove("deep_squat-9999")
    with pytest.raises(TemplateError, match="at least 2 frames"):
        lib.add(_seq(1), "deep_squat")


def test_a_recording_in_which_no_one_is_seen_is_no_template(tmp_path):
    """A file of empty frames (the sensor saw no one) was stored as a template with no
    body; now it is refused, naming the file, and nothing is stored."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    empty = SkeletonSequence(30.0, "kinefit15", np.full((40, 15, 3), np.nan))
    with pytest.raises(TemplateError, match=r"empty\.json:0-39: no joint is seen"):
        lib.add(empty, "deep_squat", source="empty.json:0-39")
    positions = _seq().positions.copy()
    positions[1:] = np.nan  # one frame with a body is no movement either
    with pytest.raises(TemplateError, match="no joint is seen in more than one frame"):
        lib.add(SkeletonSequence(30.0, "kinefit15", positions), "deep_squat")
    assert lib.templates() == []


def test_a_corrupt_index_is_a_clear_error(tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    (tmp_path / "lib" / "index.json").write_text("{not json")
    with pytest.raises(TemplateError, match="corrupt index"):
        lib.templates()
    (tmp_path / "lib" / "index.json").write_bytes(b"\xa5\x00\xff binary")  # was a traceback
    with pytest.raises(TemplateError, match="corrupt index"):
        TemplateLibrary(tmp_path / "lib").templates()


def test_a_file_named_as_the_folder_is_a_clear_error(tmp_path):
    (tmp_path / "take.csv").write_text("x")  # was NotADirectoryError with a traceback
    with pytest.raises(TemplateError, match=r"take\.csv: not a folder"):
        TemplateLibrary(tmp_path / "take.csv", create=True)


def test_a_template_emptied_on_disk_is_an_error_not_a_reference(tmp_path):
    """Every joint missing (a file damaged or edited by hand): before, it was compared
    with every rep and moved their scores (76.7 → 89.2 for one UI-PRMD squat)."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    template = lib.add(_seq(), "deep_squat")
    path = tmp_path / "lib" / "templates" / f"{template.id}.json"
    data = json.loads(path.read_text())
    data["frames"] = [[None] * 15 for _ in data["frames"]]
    path.write_text(json.dumps(data))
    with pytest.raises(TemplateError, match=rf"{template.id}\.json: no joint is seen"):
        TemplateLibrary(tmp_path / "lib").sequence(template)


def test_a_removed_templates_id_is_never_given_again(tmp_path):
    """Stored reps name the template they matched: a new template taking a removed one's
    id made old sessions point at another move."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    first = lib.add(_seq(), "deep_squat")
    last = lib.add(_seq(25), "deep_squat")
    lib.remove(last.id)
    again = TemplateLibrary(tmp_path / "lib").add(_seq(30), "deep_squat")  # another process
    assert again.id not in {first.id, last.id}


def test_a_persons_name_may_be_in_any_script_but_never_a_path_or_markup():
    """Zoë, Müller or José could not be named as the person behind a reference."""
    for name in ("Zoë Ñúñez 李", "José", "Ana 2"):
        assert check_name("person", name) == name
    for bad in ("<b>anna</b>", "../x", "a/b", "", "_x", "anna\n", "x" * 65):
        with pytest.raises(TemplateError, match=r"person name .* must be 1-64 letters of any"):
            check_name("person", bad)
    with pytest.raises(TemplateError, match="exercise name"):
        check_name("exercise", "squat\n")  # a trailing newline passed the old match


def test_a_reference_lasts_a_rep_and_the_body_moves(tmp_path):
    """Three frames, or a person standing still, were enrolled and then matched any still
    take at 99. Both are refused when added, naming the take; a library holding such a
    template from before still reads."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    moving = _seq(40)
    with pytest.raises(TemplateError, match=r"take:0-2: 3 frames \(0\.10 s\) is too short"):
        lib.add(moving.slice(0, 3), "deep_squat", source="take:0-2")
    rng = np.random.default_rng(0)
    standing = np.repeat(moving.positions[:1], 90, axis=0)
    jitter = SkeletonSequence(30.0, "kinefit15", standing + rng.normal(0, 0.003, standing.shape))
    with pytest.raises(TemplateError, match=r"still: the body hardly moves \(no part of it turns"):
        lib.add(jitter, "deep_squat", source="still")
    assert lib.templates() == []
    old = lib.add(moving, "deep_squat")
    (tmp_path / "lib" / "templates" / f"{old.id}.json").write_text(
        json.dumps({"fps": 30.0, "layout": "kinefit15", "frames": standing[:3].tolist()})
    )  # as an older Kinefit stored it, its index saying so
    index = json.loads((tmp_path / "lib" / "index.json").read_text())
    index["templates"][0]["n_frames"] = 3
    (tmp_path / "lib" / "index.json").write_text(json.dumps(index))
    assert TemplateLibrary(tmp_path / "lib").sequence(replace(old, n_frames=3)).n_frames == 3


def test_the_same_rep_is_not_enrolled_twice(tmp_path):
    """The same file enrolled twice took two of the five nearest templates' votes. The
    library names the template that holds it; another exercise's
    template of the same frames, or a rep that differs in one joint, is no duplicate."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    first = lib.add(_seq(), "deep_squat", source="a.json")
    with pytest.raises(
        DuplicateTemplate, match=r"b\.json: .* deep_squat-0000, a reference, from a"
    ):
        lib.add(_seq(), "deep_squat", correct=False, source="b.json")
    assert TemplateLibrary(tmp_path / "lib").same_as(_seq(), "deep_squat") == first
    assert lib.add(_seq(), "lunge").exercise == "lunge"
    nudged = _seq().positions.copy()
    nudged[5, 3] += 0.001
    lib.add(SkeletonSequence(30.0, "kinefit15", nudged), "deep_squat")
    assert len(lib.templates("deep_squat")) == 2


def test_several_reps_are_added_all_or_none(tmp_path):
    """``add_many`` (the default enrolment's 132 reps, one index write): a duplicate or a
    bad rep among them leaves the library, its files and its next id as they were."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    kept = lib.add(_seq(), "deep_squat")
    batch = [
        NewTemplate(_seq(21), "deep_squat"),
        NewTemplate(_seq(22), "deep_squat", error="shallow"),
    ]
    with pytest.raises(DuplicateTemplate, match="deep_squat-0000"):
        lib.add_many([*batch, NewTemplate(_seq(), "deep_squat")])
    assert [t.id for t in TemplateLibrary(tmp_path / "lib").templates()] == [kept.id]
    assert sorted(p.name for p in (tmp_path / "lib" / "templates").iterdir()) == [f"{kept.id}.json"]
    with pytest.raises(TemplateError, match="exercise"):
        lib.add_many([*batch, NewTemplate(_seq(23), "no/such")])  # checked before any write
    added = lib.add_many(batch)
    assert [t.id for t in added] == ["deep_squat-0001", "deep_squat-0002"]  # none used up
    assert added[1].error == "shallow" and not added[1].correct
    assert [t.id for t in TemplateLibrary(tmp_path / "lib").templates()] == [
        kept.id, *(t.id for t in added),
    ]  # fmt: skip
    np.testing.assert_array_equal(lib.sequence(added[0]).positions, _seq(21).positions)


def test_another_spelling_of_an_enrolled_name_is_refused(tmp_path):
    """Two spellings, "Deep Squat" beside "deep_squat", were two exercises (the Coach
    page's form and the CLI take names as their users type them), each with part of the
    squat's templates, so a squat's nearest templates voted for both; likewise two
    spellings of one mistake."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    lib.add(_seq(21), "deep_squat")
    lib.add(_seq(22), "deep_squat", error="knees caving")
    for exercise, error, enrolled in (
        ("Deep Squat", None, "exercise 'Deep Squat' is enrolled already as 'deep_squat'"),
        ("deep-squat", None, "exercise 'deep-squat' is enrolled already as 'deep_squat'"),
        (
            "deep_squat",
            "Knees_Caving",
            "error 'Knees_Caving' is enrolled already as 'knees caving'",
        ),
    ):
        with pytest.raises(TemplateError, match=enrolled):
            lib.add(_seq(23), exercise, error=error)
    assert len(lib.templates()) == 2  # nothing written
    assert lib.add(_seq(23), "lunge", error="Knees_Caving").error == "Knees_Caving"  # its own
    assert lib.add(_seq(24), "deep_squat_jump").exercise == "deep_squat_jump"  # another name


def _add_when_all_are_ready(root, barrier, n):
    library = TemplateLibrary(root)
    barrier.wait()
    return library.add(_seq(n), "deep_squat", source=f"writer {n}").id


def test_writers_at_once_lose_nothing(tmp_path):
    """Six ``kinefit enroll`` at once each wrote the index as it had read it: three of
    their templates were lost, and one template file held another writer's rep."""
    TemplateLibrary(tmp_path / "lib", create=True)
    writers = 6
    with multiprocessing.Manager() as manager, ProcessPoolExecutor(writers) as pool:
        barrier = manager.Barrier(writers)
        ids = list(pool.map(_add_when_all_are_ready, [tmp_path / "lib"] * writers,
                            [barrier] * writers, range(20, 20 + writers)))  # fmt: skip
    library = TemplateLibrary(tmp_path / "lib")
    assert sorted(t.id for t in library.templates()) == sorted(ids) and len(set(ids)) == writers
    for template in library.templates():
        n = int(template.source.split()[-1])
        np.testing.assert_array_equal(library.sequence(template).positions, _seq(n).positions)


def test_a_library_where_none_can_be_made_is_a_clear_error(tmp_path):
    (tmp_path / "afile").write_text("x")  # was NotADirectoryError with a traceback
    with pytest.raises(TemplateError, match=r"afile/sub: cannot make a template library here"):
        TemplateLibrary(tmp_path / "afile" / "sub", create=True)
    (tmp_path / "lib" / "index.json").mkdir(parents=True)  # was IsADirectoryError
    with pytest.raises(TemplateError, match=r"lib: cannot make a template library here"):
        TemplateLibrary(tmp_path / "lib", create=True)


def test_a_template_file_damaged_into_one_point_or_cut_short_is_an_error_when_read(tmp_path):
    """Both read without error before: a body of one point (every joint at the same
    place) made every score of its exercise NaN, and the live store refused those reps;
    a file of 2 frames where the index says 64 weighed as a reference."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    point, short = lib.add(_seq(30), "lunge"), lib.add(_seq(31), "lunge")
    folder = tmp_path / "lib" / "templates"
    frames = [[[0.0, 0.0, 2.0]] * 15] * 30
    (folder / f"{point.id}.json").write_text(
        json.dumps({"fps": 30.0, "layout": "kinefit15", "frames": frames})
    )
    (folder / f"{short.id}.json").write_text(
        json.dumps({"fps": 30.0, "layout": "kinefit15", "frames": _seq(2).positions.tolist()})
    )
    again = TemplateLibrary(tmp_path / "lib")
    with pytest.raises(TemplateError, match="no body: in every frame its joints lie within 5 cm"):
        again.sequence(point)
    with pytest.raises(TemplateError, match="holds 2 frames where the index says 31"):
        again.sequence(short)
