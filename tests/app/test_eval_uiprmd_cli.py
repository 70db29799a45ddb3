"""``kinefit eval uiprmd``: the JSON the README and the report read, on a small UI-PRMD folder."""

import json
import shutil

import pytest

from app.cli import main

KEYS = {
    "recognition_correct",
    "recognition_all",
    "correct_vs_incorrect",
    "recognition_all_with_errors",
    "correct_vs_incorrect_with_errors",
    "rep_count_exact",
    "rep_count_max_off",
    "paper_recognition_correct",
    "paper_recognition_all",
    "paper_correct_vs_incorrect",
    "by_exercise",
    "subjects_named",
    "folds",
    "reps",
}


@pytest.fixture(scope="module")
def small_uiprmd(uiprmd_dir, tmp_path_factory):
    """Deep squats and shoulder abductions, reps 1-5 of subjects 1-3, both kinds."""
    folder = tmp_path_factory.mktemp("uiprmd")
    for kind in ("correct", "incorrect"):
        for part in ("Positions", "Angles"):
            (folder / kind / part).mkdir(parents=True)
            for movement in ("m01", "m07"):
                for path in (uiprmd_dir / kind / part).glob(f"{movement}_s0[1-3]_e0[1-5]_*"):
                    shutil.copy(path, folder / kind / part / path.name)
    return folder


def test_eval_json_holds_every_figure_and_the_baseline(small_uiprmd, capsys):
    assert main(["eval", "uiprmd", str(small_uiprmd), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) == KEYS
    assert result["folds"] == 3 and result["reps"] == 60 and result["subjects_named"] is True
    assert set(result["by_exercise"]) == {"deep_squat", "standing_shoulder_abduction"}
    assert result["recognition_correct"] == 1.0  # a squat and an arm raise are not alike
    assert 0.5 < result["correct_vs_incorrect"] <= 1.0


def test_unnamed_enrols_each_file_as_its_own_group(small_uiprmd, capsys):
    assert main(["eval", "uiprmd", str(small_uiprmd), "--json", "--no-baseline", "--unnamed"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["subjects_named"] is False
    assert not any(key.startswith("paper_") for key in result)


def test_a_folder_without_uiprmd_files_is_an_error(tmp_path, capsys):
    assert main(["eval", "uiprmd", str(tmp_path)]) == 1
    assert "no UI-PRMD Positions files" in capsys.readouterr().err
