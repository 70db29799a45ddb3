"""``kinefit eval sim --quick``: the report's structure (never its numbers)."""

import html
import json

import pytest

from app.cli import main
from pipeline.evaluation.plots import matplotlib_available

TABLES = (
    "goals",
    "recognition_by_exercise",
    "recognition_by_distance",
    "recognition_by_yaw",
    "skeleton_accuracy",
    "ablation",
    "speed",
    "form_errors",
    "live",
)
UIPRMD = {
    "recognition_correct": 0.99,
    "recognition_all": 0.94,
    "recognition_all_with_errors": 0.96,
    "correct_vs_incorrect": 0.70,
    "correct_vs_incorrect_with_errors": 0.81,
    "paper_recognition_correct": 0.90,
    "paper_recognition_all": 0.86,
    "paper_correct_vs_incorrect": 0.49,
    "rep_count_exact": 0.87,
    "rep_count_max_off": 5,
    "folds": 5,
    "reps": 1000,
}


def test_quick_report_structure(tmp_path, capsys):
    uiprmd = tmp_path / "uiprmd.json"
    uiprmd.write_text(json.dumps(UIPRMD))
    report = tmp_path / "report"
    # one of the five exercises: the report's structure is the same, at a fifth of the time
    # (two took ~140 s of CPU in the suite, one ~70)
    args = ["eval", "sim", "--quick", "--exercises", "deep_squat", "--json"]
    args += ["--report", str(report)]
    assert main([*args, "--uiprmd-json", str(uiprmd)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["kind"] == "kinefit-eval-sim" and result["plan"]["name"] == "quick"
    assert tuple(result["tables"]) == TABLES
    for table in result["tables"].values():
        assert table["rows"], table["title"]
        keys = {c["key"] for c in table["columns"]}
        assert all(keys <= set(row) for row in table["rows"]), table["title"]
    exercises = [r["exercise"] for r in result["tables"]["recognition_by_exercise"]["rows"]]
    assert exercises == ["deep_squat", "mean"]
    for row in result["tables"]["recognition_by_exercise"]["rows"]:
        for source in ("kinect", "lift", "paper", "kinefit"):
            assert row[source] is None or 0.0 <= row[source] <= 1.0
    assert {r["variant"] for r in result["tables"]["ablation"]["rows"]} >= {
        "LM + DTW",
        "LM only",
        "DTW only",
        "LM + Euclidean",
    }
    page = (report / "index.html").read_text()
    for table in result["tables"].values():
        assert html.escape(table["title"]) in page
    assert "Caveat." in page and "Real data: UI-PRMD" in page
    assert "96.3 %" in page and "41.7 %" in page  # the paper's numbers stand beside ours
    assert json.loads((report / "sim.json").read_text())["tables"].keys() == result["tables"].keys()
    assert json.loads((report / "uiprmd.json").read_text()) == UIPRMD
    if matplotlib_available():
        for name in ("recognition_distance", "recognition_yaw"):
            assert (report / "plots" / f"{name}.png").stat().st_size > 1000
            assert f"plots/{name}.png" in page
    else:
        assert "matplotlib is not installed" in page


@pytest.mark.parametrize("content", ["not json", '{"something": 1}'])
def test_bad_uiprmd_json_fails_before_running(tmp_path, capsys, content):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    assert main(["eval", "sim", "--quick", "--uiprmd-json", str(bad)]) == 1
    assert "bad.json" in capsys.readouterr().err


def test_report_route_serves_the_folder_only(tmp_path):
    from types import SimpleNamespace

    from fastapi import FastAPI
    from fastapi.testclient import TestClient

    from app.api.routes import report

    app = FastAPI()
    app.state.settings = SimpleNamespace(data_dir=tmp_path)
    app.include_router(report.router)
    client = TestClient(app)
    assert "kinefit eval sim --report" in client.get("/report/").json()["detail"]
    page = client.get("/report/", headers={"accept": "text/html,*/*"})  # a browser
    assert page.status_code == 404 and page.headers["content-type"].startswith("text/html")
    assert f"kinefit eval sim --report {(tmp_path / 'report').resolve()}" in page.text
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "index.html").write_text("<h1>report</h1>")
    (tmp_path / "secret.txt").write_text("no")
    assert client.get("/report").text == "<h1>report</h1>"  # redirected to /report/
    assert client.get("/report/index.html").status_code == 200
    assert client.get("/report/..%2Fsecret.txt").status_code == 404


def test_exercises_outside_the_papers_five_are_refused(capsys):
    assert main(["eval", "sim", "--quick", "--exercises", "deep_squat,hurdle_step"]) == 1
    assert "not hurdle_step" in capsys.readouterr().err
