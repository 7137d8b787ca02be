"""The fault relay (hardware/netem.py) as a process on loopback, with plain UDP sockets as its
master and slave: it takes its master from its configuration only (never the first sender),
drops and counts everyone else, and counts per PDU kind, so that for data alone
received = forwarded + lost + cut + pending holds exactly, also after a cut."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = bytes([0xF0]) + b"data"      # DAT_input_output's type id
CONTROL = bytes([0x01]) + b"ctrl"   # an STC_* request


def udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.5)
    return s


@contextmanager
def relay(tmp: Path, slave_port: int, *args: str):
    summary = tmp / "relay.json"
    proc = subprocess.Popen([sys.executable, "-m", "hardware.netem", "--slave",
                             f"127.0.0.1:{slave_port}", "--summary", str(summary), *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    banner = ""
    while "ready" not in banner:
        line = proc.stdout.readline()
        assert line, proc.stderr.read()
        banner += line
    m = re.search(r"listen=(\d+) slave_side=(\d+)", banner)
    out = {"banner": banner, "listen": int(m.group(1)), "slave_side": int(m.group(2))}
    try:
        yield out
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    out.update(json.loads(summary.read_text()))


def received(sock: socket.socket) -> list[bytes]:
    got = []
    try:
        while True:
            got.append(sock.recv(100))
    except socket.timeout:
        return got


def test_only_the_configured_master_endpoint_is_relayed(tmp_path):
    slave, master, intruder = udp(), udp(), udp()
    port = master.getsockname()[1]
    with relay(tmp_path, slave.getsockname()[1], "--master", f"127.0.0.1:{port}") as r:
        to = ("127.0.0.1", r["listen"])
        intruder.sendto(CONTROL, to)  # first, as a hijacker would be
        intruder.sendto(DATA, to)
        for _ in range(3):
            master.sendto(DATA, to)
        master.sendto(CONTROL, to)
        assert sorted(received(slave)) == sorted([DATA] * 3 + [CONTROL])
    assert r["master"] == ["127.0.0.1", port]
    assert r["foreign"] == 2
    assert r["foreign_by"]["master_side"] == {"data": 1, "control": 1}
    assert r["up"]["data"]["forwarded"] == 3 and r["up"]["control"]["forwarded"] == 1


def test_a_local_master_is_a_socket_of_the_configured_process(tmp_path):
    """--master-pid (by default the process that started the relay: this test): a socket of
    another process on the same host is not the master, even when it sends first."""
    slave, master = udp(), udp()
    with relay(tmp_path, slave.getsockname()[1]) as r:
        to = ("127.0.0.1", r["listen"])
        other = subprocess.run([sys.executable, "-c",
                                "import socket; s = socket.socket(socket.AF_INET, "
                                f"socket.SOCK_DGRAM); s.sendto({DATA!r}, ('127.0.0.1', {to[1]}))"],
                               timeout=30)
        assert other.returncode == 0
        time.sleep(0.2)
        master.sendto(DATA, to)
        assert received(slave) == [DATA]
        # the slave's answer goes back to the master, not to the other process
        slave.sendto(CONTROL, ("127.0.0.1", r["slave_side"]))
        assert received(master) == [CONTROL]
    assert "a socket of pid" in r["banner"]
    assert r["master"] == list(master.getsockname())
    assert r["foreign_by"]["master_side"]["data"] == 1


def test_counts_per_kind_add_up_after_a_cut(tmp_path):
    slave, master = udp(), udp()
    port = master.getsockname()[1]
    with relay(tmp_path, slave.getsockname()[1], "--master", f"127.0.0.1:{port}",
               "--up", "loss=0.3,cut=0.3s", "--seed", "4") as r:
        to = ("127.0.0.1", r["listen"])
        t0 = time.monotonic()
        sent = {"data": 0, "control": 0}
        while time.monotonic() - t0 < 0.6:  # across the cut, both kinds
            master.sendto(DATA, to)
            master.sendto(CONTROL, to)
            sent["data"] += 1
            sent["control"] += 1
            time.sleep(0.002)
        got = received(slave)
    up = r["up"]
    data, control = up["data"], up["control"]
    assert data["received"] == sent["data"] and control["received"] == sent["control"]
    assert data["cut"] > 0 and control["cut"] > 0 and data["lost"] > 0
    assert control["lost"] == 0  # faults touch data only; the cut drops both
    for kind in (data, control):
        assert kind["received"] == kind["forwarded"] + kind["lost"] + kind["cut"] + kind["pending"]
    assert got.count(DATA) == data["forwarded"] and got.count(CONTROL) == control["forwarded"]
    assert up["cut"] == data["cut"] + control["cut"] and up["lost"] == data["lost"]
    # after the cut every data PDU is dropped: the receiver sees none of them as a gap
    assert up["data_lost_after_last_forwarded"] >= data["cut"]
