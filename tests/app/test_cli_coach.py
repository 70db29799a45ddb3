"""``kinefit enroll`` / ``kinefit score`` contract and errors, on simulator files."""

import json

from app.cli import main


def _sim(tmp_path, name, **options):
    path = tmp_path / f"{name}.json"
    args = ["simulate", "--out", str(path), "--reps", "3", "--no-depth"]
    for key, value in options.items():
        args += [f"--{key.replace('_', '-')}", str(value)]
    assert main(args) == 0
    return str(path)


def test_enroll_then_score_json_contract(tmp_path, capsys):
    lib = str(tmp_path / "lib")
    squats = [_sim(tmp_path, f"sq{s}", exercise="deep_squat", seed=s) for s in (1, 2)]
    raises = [_sim(tmp_path, f"lr{s}", exercise="lateral_raise", seed=s) for s in (1, 2)]
    capsys.readouterr()
    assert main(["enroll", *squats, "--exercise", "deep_squat", "--templates", lib]) == 0
    assert main(["enroll", *raises, "--exercise", "lateral_raise", "--templates", lib]) == 0
    assert "enrolled 6 references of deep_squat" in capsys.readouterr().out.splitlines()[0]
    test = _sim(tmp_path, "test", exercise="deep_squat", seed=5)
    capsys.readouterr()
    assert main(["score", test, "--templates", lib, "--json"]) == 0
    line = json.loads(capsys.readouterr().out)
    assert line["file"] == test and len(line["reps"]) == 3
    for rep in line["reps"]:
        assert rep["exercise"] == "deep_squat"
        assert {
            "start_frame",
            "end_frame",
            "template",
            "distance",
            "score",
            "standard",
            "cues",
        } <= set(rep)
        assert isinstance(rep["standard"], bool) and isinstance(rep["cues"], list)
    assert main(["score", test, "--templates", lib, "--whole", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["reps"]) == 1


def test_bad_input(tmp_path, capsys):
    lib = str(tmp_path / "lib")
    good = _sim(tmp_path, "good", exercise="deep_squat", seed=1)
    assert main(["score", good, "--templates", str(tmp_path / "nowhere"), "--json"]) == 1
    assert "nowhere: no such folder (no template library)" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["score", good, "--templates", str(tmp_path / "empty"), "--json"]) == 1
    assert "empty: not a template library (no index.json)" in capsys.readouterr().err
    assert main(["enroll", good, "--exercise", "../squat", "--templates", lib]) == 1
    assert "must be 1-64 letters" in capsys.readouterr().err
    empty = tmp_path / "empty.json"
    empty.write_text("")
    assert main(["enroll", str(empty), "--exercise", "deep_squat", "--templates", lib]) == 1
    assert "empty.json: empty file" in capsys.readouterr().err
    assert not (tmp_path / "lib").exists()  # nothing half-written
    assert (
        main(["enroll", good, "--exercise", "deep_squat", "--templates", lib, "--error", "x"]) == 1
    )
    assert "--error needs --incorrect" in capsys.readouterr().err
    assert main(["enroll", good, "--exercise", "deep_squat", "--templates", lib]) == 0
    capsys.readouterr()
    assert main(["score", good, str(empty), "--templates", lib, "--json"]) == 1
    captured = capsys.readouterr()
    assert len(captured.out.splitlines()) == 1 and "empty.json" in captured.err
    missing = str(tmp_path / "absent.json")
    assert main(["score", missing, good, "--templates", lib, "--json"]) == 1
    captured = capsys.readouterr()
    assert len(captured.out.splitlines()) == 1  # the good file is still scored
    assert "absent.json: no such file" in captured.err  # as every command says it


def test_enroll_person_names_the_group(tmp_path, capsys):
    """--person makes all the files one person's (λ is calibrated across persons); without
    it each simulator file, which names no subject, is a group of its own."""
    lib = tmp_path / "lib"
    files = [_sim(tmp_path, f"sq{s}", exercise="deep_squat", seed=s) for s in (1, 2)]
    args = ["enroll", *files, "--exercise", "deep_squat", "--templates", str(lib)]
    assert main([*args, "--person", "Ana 2"]) == 0
    assert main([*args[:-1], str(tmp_path / "lib2")]) == 0
    groups = [
        {t["group"] for t in json.loads((folder / "index.json").read_text())["templates"]}
        for folder in (lib, tmp_path / "lib2")
    ]
    assert groups == [{"person-Ana 2"}, set(files)]
    capsys.readouterr()
    assert main([*args, "--person", "../x"]) == 1
    assert "person name '../x' must be 1-64 letters" in capsys.readouterr().err
    assert main([*args, "--person", ""]) == 1  # was taken for no name at all
    assert "person name '' must be 1-64 letters" in capsys.readouterr().err


def test_enroll_adds_all_files_or_none(tmp_path, capsys):
    """A file whose rep is refused after the files before it were cut (one frame: no
    template) left those files' reps in the library, and enrolling again after the fix
    stored them twice."""
    lib = tmp_path / "lib"
    good = _sim(tmp_path, "good", exercise="deep_squat", seed=1)
    assert main(["enroll", good, "--exercise", "deep_squat", "--templates", str(lib)]) == 0
    index = (lib / "index.json").read_text()
    seq = json.loads((tmp_path / "good.json").read_text())
    seq["frames"], seq["confidence"] = seq["frames"][:1], seq["confidence"][:1]
    (tmp_path / "one.json").write_text(json.dumps(seq))
    again = _sim(tmp_path, "again", exercise="deep_squat", seed=2)
    capsys.readouterr()
    args = ["enroll", again, str(tmp_path / "one.json"), "--exercise", "deep_squat"]
    assert main([*args, "--templates", str(lib)]) == 1
    assert "one.json:0-0: a template needs at least 2 frames" in capsys.readouterr().err
    after = json.loads((lib / "index.json").read_text())
    assert after["templates"] == json.loads(index)["templates"]  # (ids used stay used)
    assert len(list((lib / "templates").iterdir())) == len(json.loads(index)["templates"])


def test_enrolling_a_file_again_adds_nothing_and_says_so(tmp_path, capsys):
    """It stored the file's reps twice: each took two of the five nearest templates'
    votes and weighed twice in the form model's statistics."""
    lib = str(tmp_path / "lib")
    good = _sim(tmp_path, "good", exercise="deep_squat", seed=1)
    other = _sim(tmp_path, "other", exercise="deep_squat", seed=2)
    assert main(["enroll", good, "--exercise", "deep_squat", "--templates", lib]) == 0
    capsys.readouterr()
    assert main(["enroll", good, other, "--exercise", "deep_squat", "--templates", lib]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("enrolled 3 references of deep_squat")
    assert captured.out.rstrip().endswith("(3 already there)")
    assert captured.err.count("already enrolled as deep_squat-000") == 3
    assert captured.err.count(", a reference; not enrolled again") == 3
    assert len(json.loads((tmp_path / "lib" / "index.json").read_text())["templates"]) == 6


def test_score_says_when_a_file_holds_nothing_to_score(tmp_path, capsys):
    """An all-NaN file printed no reps and exit 0, as a file without a rep in it; three
    frames taken whole scored as a good rep."""
    lib = str(tmp_path / "lib")
    good = _sim(tmp_path, "good", exercise="deep_squat", seed=1)
    assert main(["enroll", good, "--exercise", "deep_squat", "--templates", lib]) == 0
    seq = json.loads((tmp_path / "good.json").read_text())
    blank = {**seq, "frames": [[None] * len(frame) for frame in seq["frames"]]}
    (tmp_path / "blank.json").write_text(json.dumps(blank))
    short = {**seq, "frames": seq["frames"][100:103], "confidence": seq["confidence"][100:103]}
    (tmp_path / "short.json").write_text(json.dumps(short))
    capsys.readouterr()
    args = [str(tmp_path / "blank.json"), good, "--templates", lib, "--json"]
    assert main(["score", *args]) == 1
    captured = capsys.readouterr()
    assert [json.loads(line)["file"] for line in captured.out.splitlines()] == [good]
    assert "blank.json: no joint is seen in any frame" in captured.err
    assert main(["score", str(tmp_path / "short.json"), "--whole", *args[2:]]) == 1
    assert "short.json: 3 frames (0.10 s) is shorter than any rep" in capsys.readouterr().err
    glimpse = {**blank, "frames": list(blank["frames"])}  # two frames of 456 seen: scored 53
    glimpse["frames"][0], glimpse["frames"][36] = seq["frames"][0], seq["frames"][36]
    (tmp_path / "glimpse.json").write_text(json.dumps(glimpse))
    assert main(["score", str(tmp_path / "glimpse.json"), "--whole", *args[2:]]) == 1
    err = capsys.readouterr().err
    assert f"glimpse.json: a body is seen in 2 of its {len(seq['frames'])} frames (0.07 s)" in err


def test_score_goes_on_without_a_template_file_that_is_gone_and_stops_on_a_broken_index(
    tmp_path, capsys
):
    """One deleted template file made ``kinefit score`` fail for the whole library; the
    server skips such a file, and so does the CLI now, saying so. An index that cannot be
    read leaves no list to score against: an error."""
    lib = tmp_path / "lib"
    squats = [_sim(tmp_path, f"sq{s}", exercise="deep_squat", seed=s) for s in (1, 2)]
    assert main(["enroll", *squats, "--exercise", "deep_squat", "--templates", str(lib)]) == 0
    (lib / "templates" / "deep_squat-0000.json").unlink()
    test = _sim(tmp_path, "test", exercise="deep_squat", seed=5)
    capsys.readouterr()
    assert main(["score", test, "--templates", str(lib), "--json"]) == 0
    captured = capsys.readouterr()
    assert "warning: template deep_squat-0000 skipped" in captured.err
    reps = json.loads(captured.out)["reps"]
    assert reps and {rep["exercise"] for rep in reps} == {"deep_squat"}
    assert "deep_squat-0000" not in {rep["template"] for rep in reps}
    for left in (lib / "templates").glob("*.json"):  # none left: no "0 reps" per file
        left.unlink()
    assert main(["score", test, "--templates", str(lib), "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "no template that can be read to score against" in captured.err
    (lib / "index.json").write_text('{"version": 1, "templ')
    assert main(["score", test, "--templates", str(lib), "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert "index.json: corrupt index" in captured.err
