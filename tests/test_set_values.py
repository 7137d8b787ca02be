"""--set values that look like numbers are read without the YAML parser (a sweep reads
thousands): exactly as YAML 1.1 reads them, including its quirks (010 is octal, 1.5e3 a
string), or left to YAML."""

from __future__ import annotations

import random

import yaml

from cosim.scenario.parse import _plain_number


def test_the_fast_path_reads_every_number_as_yaml_does():
    rng = random.Random(4)
    parts = ["", "+", "-", "0", "1", "7", "08", "10", ".", "5", "e", "E", "e+", "e-", "3", "_"]
    texts = {"".join(rng.choice(parts) for _ in range(rng.randint(1, 6))) for _ in range(20000)}
    fast = 0
    for t in texts:
        v = _plain_number(t)
        if v is None:
            continue
        fast += 1
        y = yaml.safe_load(t)
        assert v == y and type(v) is type(y), (t, v, y)
    assert fast > 500  # the fast path is taken for the plain numbers among them
