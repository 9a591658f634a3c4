"""The documentation site (mkdocs.yml) builds with warnings as errors: the docs/ pages, the API reference from
the docstrings, the README as its home page and the examples a page names run as it builds."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_documentation_site_builds_with_warnings_as_errors(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    site = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(site)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Quick start" in (site / "index.html").read_text()  # the README, as the home page
    api = (site / "api" / "envs" / "index.html").read_text()
    assert "CompiledTask" in api and "REWARD_SIGNATURE" in api  # rendered from the docstrings
    # examples/env_task.py, run as the site built: its Python and compiled tasks pay alike, and end on tilt
    import html
    import re

    envs = html.unescape((site / "envs" / "index.html").read_text())
    assert "Output of" in envs
    lines = {(kind, policy): rest for kind, policy, rest in
             re.findall(r"(Python|compiled) task\s+wrench mode, (zero|random) action\s*: ([^\n]*)", envs)}
    assert len(lines) == 4, lines
    for policy in ("zero", "random"):
        assert lines[("Python", policy)] == lines[("compiled", policy)], lines
    assert "(ended_by_task)" in lines[("Python", "random")]
    assert "'tilt'" in envs
