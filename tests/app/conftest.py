"""Fixtures shared by the worker tests: a template folder with the default enrolment."""

import pytest

from tests.conftest import copy_of_defaults


@pytest.fixture(scope="module")
def templates(tmp_path_factory, default_templates) -> str:
    """The default enrolment in a folder of the module's own (a test may add or delete)."""
    return str(copy_of_defaults(default_templates, tmp_path_factory.mktemp("templates")))
