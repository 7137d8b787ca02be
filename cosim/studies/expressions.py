"""Small arithmetic expressions over named values: objectives and constraints over metrics
(``settle_time_s + 0.05 * peak_force_N``, ``contact_losses == 0``) and stop conditions over
recorded signals (``plant.contact_normal_force > 50``; ``time`` is the record instant).

Python syntax, read with :mod:`ast` and evaluated by walking the tree (never ``eval``): numbers,
names (dotted, with an index: ``plant.F_contact_B[3]``), ``+ - * / ** %``, comparisons, ``and``
``or`` ``not``, and the functions ``abs min max sqrt exp log``. Evaluated on numbers or on numpy
arrays alike (a signal is an array of recorded samples).
"""

from __future__ import annotations

import ast
import operator

import numpy as np

from .errors import InputError

_BIN = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.Mod: operator.mod}
_CMP = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
        ast.Eq: operator.eq, ast.NotEq: operator.ne}
_FUN = {"abs": np.abs, "sqrt": np.sqrt, "exp": np.exp, "log": np.log,
        "min": lambda *a: np.minimum.reduce(a) if len(a) > 1 else np.min(a[0]),
        "max": lambda *a: np.maximum.reduce(a) if len(a) > 1 else np.max(a[0])}


def _dotted(node) -> str | None:
    """The name a Name / Attribute / Subscript chain spells (``a.b[3]``), else None."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else f"{base}.{node.attr}"
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) \
            and isinstance(node.slice.value, int):
        base = _dotted(node.value)
        return None if base is None else f"{base}[{node.slice.value}]"
    return None


class Expression:
    """An expression, checked when made: ``Expression("a + 2 * b").evaluate({"a": 1, "b": 2})``."""

    def __init__(self, text: str, where: str = "expression"):
        self.text = str(text).strip()
        self.where = where
        try:
            self.tree = ast.parse(self.text, mode="eval").body
        except SyntaxError as e:
            raise InputError(f"{where}: cannot read {self.text!r}: {e.msg}") from None
        self.names: list[str] = []
        self._check(self.tree)

    def _check(self, node) -> None:
        name = _dotted(node)
        if name is not None:
            if name not in self.names:
                self.names.append(name)
            return
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return
        if isinstance(node, ast.BinOp) and type(node.op) in _BIN:
            self._check(node.left), self._check(node.right)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd, ast.Not)):
            self._check(node.operand)
        elif isinstance(node, ast.Compare) and all(type(o) in _CMP for o in node.ops):
            for n in [node.left, *node.comparators]:
                self._check(n)
        elif isinstance(node, ast.BoolOp):
            for n in node.values:
                self._check(n)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in _FUN and not node.keywords:
            for n in node.args:
                self._check(n)
        else:
            raise InputError(f"{self.where}: {self.text!r}: {ast.unparse(node)!r} is not allowed "
                             "(numbers, names, + - * / ** %, comparisons, and/or/not, "
                             "abs min max sqrt exp log)")

    def evaluate(self, env):
        """The value, with every name looked up in ``env`` (a mapping)."""
        return self._eval(self.tree, env)

    def _eval(self, node, env):
        name = _dotted(node)
        if name is not None:
            return env[name]
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.BinOp):
            return _BIN[type(node.op)](self._eval(node.left, env), self._eval(node.right, env))
        if isinstance(node, ast.UnaryOp):
            v = self._eval(node.operand, env)
            if isinstance(node.op, ast.Not):
                return np.logical_not(v)
            return -v if isinstance(node.op, ast.USub) else +v
        if isinstance(node, ast.Compare):
            left, out = self._eval(node.left, env), True
            for op, right_node in zip(node.ops, node.comparators):
                right = self._eval(right_node, env)
                out = np.logical_and(out, _CMP[type(op)](left, right))
                left = right
            return out
        if isinstance(node, ast.BoolOp):
            vals = [self._eval(n, env) for n in node.values]
            f = np.logical_and if isinstance(node.op, ast.And) else np.logical_or
            return f.reduce(vals) if len(vals) > 1 else vals[0]
        return _FUN[node.func.id](*[self._eval(n, env) for n in node.args])

    def violation(self, env) -> float:
        """For a constraint: 0 when it holds, else by how much it fails (for Optuna's
        'feasible when <= 0'): ``a <= b`` gives max(0, a - b), ``a == b`` gives |a - b|; any
        other expression 0 when true, 1 when false."""
        node = self.tree
        if isinstance(node, ast.Compare) and len(node.ops) == 1:
            a, b = float(self._eval(node.left, env)), float(self._eval(node.comparators[0], env))
            op = type(node.ops[0])
            if op in (ast.Lt, ast.LtE):
                return max(0.0, a - b)
            if op in (ast.Gt, ast.GtE):
                return max(0.0, b - a)
            if op is ast.Eq:
                return abs(a - b)
        return 0.0 if bool(self.evaluate(env)) else 1.0

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"
