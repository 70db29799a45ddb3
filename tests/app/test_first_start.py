"""A first start: the server answers while the default templates are enrolled on a thread."""

from fastapi.testclient import TestClient

from app.defaults import MARKER
from app.server import create_app
from app.settings import Settings
from pipeline.coach.templates import INDEX
from tests.conftest import copy_of_defaults


def _client(data) -> TestClient:
    return TestClient(create_app(Settings(data_dir=data, avatar=False, worker=False)))


def test_a_server_stopped_while_enrolling_the_defaults_leaves_none_and_enrols_next_time(tmp_path):
    """Before, the server answered nothing for the ~9 s of simulation (12 s to its first
    answer); stopped in between, no half of the library may stay."""
    with _client(tmp_path) as client:
        assert client.get("/api/health").json()["enrolling_defaults"]
        assert client.get("/api/templates").json() == []
        enrolment = client.app.state.defaults
    assert not enrolment.running and enrolment.problem is None
    templates = tmp_path / "templates"
    assert not (templates / MARKER).exists()
    assert not list((templates / "templates").glob("*.json"))
    with _client(tmp_path) as client:  # nothing was enrolled: the next start tries again
        assert client.get("/api/health").json()["enrolling_defaults"]


def test_a_default_enrolment_that_cannot_write_says_why_and_keeps_the_folder(tmp_path):
    """A corrupt index (a user's, to repair): the library refuses writes, and the first
    start's enrolment is a problem named in health, not a server that fails to start."""
    templates = tmp_path / "templates"
    templates.mkdir()
    (templates / INDEX).write_text("{not json")
    with _client(tmp_path) as client:
        enrolment = client.app.state.defaults
        enrolment.stop()  # its thread ends at the refused write, at once
        health = client.get("/api/health").json()
    assert not health["enrolling_defaults"]
    assert any("corrupt index" in p for p in health["template_problems"])
    assert any(p.startswith("the default templates were not enrolled: ") for p in
               health["template_problems"])  # fmt: skip
    assert (templates / INDEX).read_text() == "{not json"
    assert not (templates / MARKER).exists()


def test_a_later_start_enrols_nothing(tmp_path, default_templates):
    """The marker the first start left: a user who deleted every default keeps none."""
    copy_of_defaults(default_templates, tmp_path / "templates")
    for template in (tmp_path / "templates" / "templates").glob("*.json"):
        template.unlink()
    (tmp_path / "templates" / INDEX).write_text('{"version": 1, "next": 200, "templates": []}')
    with _client(tmp_path) as client:
        assert not client.get("/api/health").json()["enrolling_defaults"]
        assert client.app.state.defaults is None
        assert client.get("/api/templates").json() == []
