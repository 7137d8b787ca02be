"""The README's promises: its first lines are the two set-up commands, its Python example runs
as written, and every file or folder it points to exists."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_the_first_lines_are_the_two_commands():
    block = README.split("```bash\n", 1)[1].split("```", 1)[0].splitlines()
    assert block[0].startswith("python3 -m pip install -e . && cosim run ")
    assert block[1].startswith('python3 -m pip install -e ".[test]" && python3 -m pytest -q')


def test_the_python_example_runs_as_written(built_fmus, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert blocks, "the README has a Python example"
    cwd = os.getcwd()
    os.chdir(ROOT)  # the example names files relative to the repository, as a user runs it
    try:
        for code in blocks:
            exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    settle, peak = capsys.readouterr().out.split()
    assert 0.0 < float(settle) < 5.0 and 0.1 < float(peak) < 0.2


def test_every_path_it_names_exists():
    named = set(re.findall(r"`((?:docs|scenarios|hardware|cosim|fmus|controllers|bench|tests)"
                           r"/[\w./-]*)`", README))
    missing = [p for p in sorted(named) if "<" not in p and not (ROOT / p).exists()]
    assert not missing, missing
