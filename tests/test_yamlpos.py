"""The position-keeping YAML reader of scenario, study and identification files."""

from __future__ import annotations

import pytest

from cosim.scenario.yamlpos import YamlError, load


def test_a_merge_key_takes_in_the_anchored_mapping_and_own_keys_win(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("a: &x {p: 1, q: 2}\nb:\n  <<: *x\n  q: 3\nc:\n  <<: [*x, {r: 4}]\n")
    d = load(f)
    assert d["b"] == {"p": 1, "q": 3} and d["c"] == {"p": 1, "q": 2, "r": 4}
    assert str(d["b"].key_pos("p")) == f"{f}:1:8"  # where the merged key was written
    assert str(d["b"].key_pos("q")) == f"{f}:4:3"


def test_a_merge_of_a_scalar_and_a_duplicate_key_are_one_line_errors(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("a: &x 3\nb:\n  <<: *x\n")
    with pytest.raises(YamlError, match=r"s.yaml:1:4: '<<' merges mappings only"):
        load(f)
    f.write_text("b: {p: 1, p: 2}\n")
    with pytest.raises(YamlError, match=r"s.yaml:1:11: duplicate key 'p'"):
        load(f)
