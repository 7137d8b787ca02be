"""Fuzzing the DCP codec and slave state machine with random and mutated datagrams: nothing
reads or writes outside its buffers (run under AddressSanitizer/UBSan when the compiler has
them), every decoded datagram re-encodes to itself, every rejected one is counted."""

from __future__ import annotations

import json
import random
import subprocess

import pytest

from hardware import build
from hardware import protocol as P

from test_dcp_codec import CAPTURED, LAYOUTS, _layout_bytes


def _seed_file(tmp_path):
    seeds = [raw for raw, _ in CAPTURED] + [_layout_bytes(name)[1] for name in LAYOUTS]
    path = tmp_path / "seeds.txt"
    path.write_text("\n".join(raw.hex() for raw in seeds) + "\n")
    return path


@pytest.mark.hil
def test_fuzz_codec_and_state_machine_in_c(tmp_path):
    sanitize = build.sanitizers_available()
    exe = build.fuzzer(sanitize=sanitize)
    proc = subprocess.run([str(exe), "20240611", "3", str(_seed_file(tmp_path))],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    counts = json.loads(proc.stdout)
    assert counts["iterations"] > 10_000
    assert counts["handled"] == counts["iterations"]
    # every kind of rejection was exercised, and plenty of datagrams were valid PDUs
    for key in ("decoded", "empty", "unknown_type", "truncated", "bad_length", "too_big",
                "slave_dropped", "slave_data", "out_of_window"):
        assert counts[key] > 0, key
    # the authenticated mode: sealed datagrams reached the state machine behind the MAC,
    # damaged and unsealed ones were rejected, replays caught
    assert counts["keyed_handled"] == counts["iterations"]
    for key in ("auth_rejected", "auth_replayed", "keyed_taken"):
        assert counts[key] > 0, key
    assert counts["decoded"] + sum(counts[k] for k in ("empty", "unknown_type", "truncated",
                                                       "bad_length", "too_big")) == counts["iterations"]


def test_random_datagrams_through_ctypes_are_all_accounted_for():
    rng = random.Random(7)
    slave = P.Slave(bytes(16), [(1, "input", "float64"), (10, "output", "float64")])
    register = P.encode({"type_id": "STC_register", "seq": 0, "node": 1, "slave_uuid": bytes(16),
                         "op_mode": 2, "major_version": 1})
    assert slave.feed(register) == "ok"
    seeds = [raw for raw, _ in CAPTURED]
    tally: dict[str, int] = {}
    for i in range(3000):
        if i % 3:
            raw = bytearray(rng.choice(seeds))
            for _ in range(rng.randrange(1, 4)):
                if raw and rng.random() < 0.5:
                    raw[rng.randrange(len(raw))] = rng.randrange(256)
                else:
                    raw = raw[:rng.randrange(len(raw) + 1)]
            raw = bytes(raw)
        else:
            raw = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
        result = slave.feed(raw)
        tally[result] = tally.get(result, 0) + 1
        slave.outbox()
    c = slave.counters()
    assert c["rx"] == 3001
    assert tally.get("drop_short", 0) == c["dropped_short"]
    assert tally.get("drop_type", 0) == c["dropped_type"]
    assert tally.get("drop_receiver", 0) == c["dropped_receiver"]
    assert tally.get("drop_not_for_slave", 0) == c["dropped_not_for_slave"]
    assert tally.get("nack", 0) == c["nacks"]
    assert tally["drop_type"] > 0 and tally["nack"] > 0 and tally["drop_receiver"] > 0
