"""Setup from nothing: the Python finder that `make setup` and `.ci/run` rely on."""

from __future__ import annotations

import subprocess

from conftest import ROOT


def test_find_python_picks_a_python_of_at_least_3_12():
    out = subprocess.run(["bash", "scripts/find_python.sh"], cwd=ROOT, capture_output=True, text=True, check=True)
    version = subprocess.run([out.stdout.strip(), "-c", "import sys; print(sys.version_info[:2] >= (3, 12))"], capture_output=True, text=True)
    assert version.stdout.strip() == "True"


def test_find_python_fails_with_one_clear_line_when_there_is_none(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "PYENV_ROOT": str(tmp_path / "none")}
    out = subprocess.run(["bash", "scripts/find_python.sh"], cwd=ROOT, capture_output=True, text=True, env=env)
    if out.returncode == 0:  # this machine has a system Python >= 3.12: nothing to prove here
        assert out.stdout.strip().startswith("/usr/")
        return
    assert out.returncode == 1 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no Python >= 3.12 found")


def test_ci_runs_the_readme_test_command_last():
    ci = (ROOT / ".ci" / "run").read_text()
    readme = (ROOT / "README.md").read_text()
    assert "make test" in readme and "make learn" in readme
    commands = [line for line in ci.splitlines() if line.strip() and not line.startswith("#")]
    assert commands[-1] == "make test"
    assert "pytest" not in ci  # the README's command, not a test runner of its own
