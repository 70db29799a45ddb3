"""``pipeline``'s own names load on first use, so a part of it imports alone."""

import subprocess
import sys

import pipeline


def test_every_public_name_resolves_and_dir_lists_it():
    for name in pipeline.__all__:
        assert getattr(pipeline, name).__name__ == name
        assert name in dir(pipeline)


def test_the_simulator_imports_without_the_coach_and_the_fuser():
    """The simulator's own process imports only what it uses (the coach took 1.7 s)."""
    code = (
        "import sys, pipeline.sim.session; "
        "print(sorted(m for m in ('pipeline.coach.coach', 'pipeline.fusion') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
