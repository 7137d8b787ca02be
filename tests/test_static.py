"""Every Python file of the project passes pyflakes: no undefined name (a NameError that only the
path through that line would show), no unused import or variable. Static, so it also covers
code that the other tests do not run."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from pyflakes.api import checkPath
from pyflakes.reporter import Reporter

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("cosim", "controllers", "fmus", "hardware", "scenarios", "bench", "tests")


@pytest.mark.slow
def test_pyflakes_finds_nothing():
    out = io.StringIO()
    reporter = Reporter(out, out)
    files = sorted(p for d in FOLDERS for p in (ROOT / d).rglob("*.py"))
    assert len(files) > 100  # the project's files were found
    n = sum(checkPath(str(p), reporter) for p in files)
    assert n == 0, out.getvalue()
