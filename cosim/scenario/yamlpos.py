"""Load YAML keeping where each value came from, so that errors can say 'file:line:col'.

Mappings load as :class:`PosDict` and sequences as :class:`PosList`; both remember the position
of each of their items (``pos_of(key_or_index)``) and of themselves (``pos``). Scalars load as
plain Python values. Duplicate keys are an error, as in a strict YAML reader; the merge key
``<<`` takes in an anchored mapping's items, which the mapping's own keys override.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .model import Pos


class PosDict(dict):
    pos: Pos
    item_pos: dict
    key_positions: dict

    def pos_of(self, key) -> Pos:
        return self.item_pos.get(key, self.pos)

    def key_pos(self, key) -> Pos:
        return self.key_positions.get(key, self.pos)


class PosList(list):
    pos: Pos
    item_pos: list

    def pos_of(self, index: int) -> Pos:
        return self.item_pos[index] if 0 <= index < len(self.item_pos) else self.pos


class YamlError(ValueError):
    def __init__(self, message: str):
        super().__init__(message)


def _pos(node, file: str) -> Pos:
    return Pos(file, node.start_mark.line + 1, node.start_mark.column + 1)


MERGE = "tag:yaml.org,2002:merge"


def _merged(out: "PosDict", value_node, file: str) -> None:
    """YAML's merge key (``<<: *anchor`` or ``<<: [*a, *b]``): the anchored mappings' items,
    which the mapping's own keys override."""
    nodes = value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
    for n in nodes:
        if not isinstance(n, yaml.MappingNode):
            raise YamlError(f"{_pos(n, file)}: '<<' merges mappings only")
        src = _build(n, file)
        for k, v in src.items():
            if k not in out:
                out[k] = v
                out.item_pos[k] = src.item_pos[k]
                out.key_positions[k] = src.key_positions[k]


def _build(node, file: str):
    if isinstance(node, yaml.MappingNode):
        out = PosDict()
        out.pos, out.item_pos, out.key_positions = _pos(node, file), {}, {}
        for key_node, value_node in node.value:
            if key_node.tag == MERGE:
                continue
            key = _build(key_node, file)
            if isinstance(key, (dict, list)):
                raise YamlError(f"{_pos(key_node, file)}: a mapping key must be a plain value")
            if key in out:
                raise YamlError(f"{_pos(key_node, file)}: duplicate key {key!r}")
            out[key] = _build(value_node, file)
            out.item_pos[key] = _pos(value_node, file)
            out.key_positions[key] = _pos(key_node, file)
        for key_node, value_node in node.value:
            if key_node.tag == MERGE:
                _merged(out, value_node, file)
        return out
    if isinstance(node, yaml.SequenceNode):
        out = PosList(_build(n, file) for n in node.value)
        out.pos = _pos(node, file)
        out.item_pos = [_pos(n, file) for n in node.value]
        return out
    return _scalar(node)


def _scalar(node: yaml.ScalarNode):
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_object(node, deep=True)
    finally:
        loader.dispose()


def load(path) -> object:
    """Parse the YAML file at ``path`` into PosDict/PosList/scalars."""
    text = open(path, encoding="utf-8").read()
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(e, "problem", None) or str(e)
        raise YamlError(f"{where}: invalid YAML: {problem}") from None
    if node is None:
        raise YamlError(f"{path}:1:1: the file is empty")
    return _build(node, str(path))


def load_mapping(path, what: str, error: type[Exception] = YamlError) -> PosDict:
    """The YAML file at ``path`` (a ``what`` file: "study", "identification"), which must be a
    mapping; a missing file, bad YAML or another top-level value raises ``error`` with one
    line that says where."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: {what} file not found")
    try:
        doc = load(path)
    except YamlError as e:
        raise error(str(e)) from None
    if not isinstance(doc, PosDict):
        raise error(f"{path}:1:1: expected a mapping of {what} keys")
    return doc
