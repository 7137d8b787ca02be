"""The Dask dashboard a sweep prints answers, and a real headless browser (Chromium) shows
what a person would see there: Dask's page with its navigation, and the running sweep's two
workers in its workers table. (The status page's live plots are Bokeh documents drawn over a
websocket into shadow DOM; this test does not judge them.)"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium (.ci/run installs "
                                "Debian's chromium; apt-get install chromium)")


def browse(url: str) -> str:
    """The page's DOM after its scripts ran, as headless Chromium renders it."""
    out = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                          "--virtual-time-budget=8000", "--dump-dom", url],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


@pytest.mark.slow
def test_the_dashboard_link_of_a_running_sweep_shows_its_workers(built_fmus, tmp_path):
    built_fmus["msd_plant"], built_fmus["pid"]
    text = (ROOT / "scenarios/examples/msd_pid.yaml").read_text()
    slow = tmp_path / "slow.yaml"
    slow.write_text(text.replace("stop_time: 5.0", "stop_time: 4000.0"))  # about 1.5 s a run
    sweep = subprocess.Popen([sys.executable, "-m", "cosim.cli", "sweep", str(slow), "--grid",
                              "ctrl.kp=" + ",".join(str(100 + 10 * i) for i in range(12)),
                              "--workers", "2", "--out", str(tmp_path / "out"),
                              "--no-recordings"], cwd=ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        link, deadline = None, time.monotonic() + 60
        while link is None and time.monotonic() < deadline:
            line = sweep.stderr.readline()
            m = re.search(r"dashboard: (http://\S+/status)", line)
            link = m.group(1) if m else None
        assert link, "the sweep printed no dashboard link"
        status = browse(link)
        # Dask's page template's title, or the one its Bokeh document sets once its websocket
        # has connected (which happens within the browser's time budget or not)
        assert re.search(r"<title>(Dask Diagnostic UI|Dask: Status)</title>", status), status[:500]
        for tab in ("Status", "Workers", "Tasks", "System"):  # the navigation a person uses
            assert f">{tab}</a>" in status
        base = link.rsplit("/status", 1)[0]
        rows, deadline = [], time.monotonic() + 60
        while len(set(rows)) < 2 and time.monotonic() < deadline:  # workers join, we reload
            workers = browse(f"{base}/info/main/workers.html")
            rows = re.findall(r'<td><a href="../worker/[^"]+">(tcp://127\.0\.0\.1:\d+)</a>'
                              r'</td>', workers)
        assert len(set(rows)) == 2, rows  # the sweep's two worker processes
    finally:
        sweep.kill()
        sweep.wait(timeout=30)
