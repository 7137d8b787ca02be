"""The C loop's plan layout: one declaration (cosim/stepping/c_loop_layout.py), two renderings that
must agree byte for byte, and a build key that follows the declaration."""

from __future__ import annotations

import dataclasses

from cosim.stepping import c_loop, c_loop_layout


def test_compiled_structs_match_the_ctypes_structures():
    lib = c_loop.library()
    assert lib is not None  # the same C compiler builds the FMUs
    compiled = c_loop.compiled_layout(lib)
    expected = c_loop_layout.ctypes_layout()
    # every struct and every field, as the C compiler laid them out in the generated header
    assert set(compiled) == {name for name, _ in c_loop_layout.layout_entries()}
    assert compiled == expected
    assert compiled["KPlan"] > compiled["KPlan.fail_status"] > compiled["KPlan.comps"] > 0


def test_a_changed_declaration_changes_the_header_and_the_build_key():
    cmd = c_loop.compile_command()
    source = c_loop.SOURCE.read_bytes()
    header = c_loop_layout.header()
    old = c_loop_layout.STRUCTS
    kop = next(s for s in old if s.name == "KOp")
    widened = dataclasses.replace(kop, fields=kop.fields + (c_loop_layout.Field("long", "x"),))
    try:
        c_loop_layout.STRUCTS = tuple(widened if s is kop else s for s in old)
        changed = c_loop_layout.header()
    finally:
        c_loop_layout.STRUCTS = old
    assert "    long x;" in changed and "offsetof(KOp, x)" in changed
    assert c_loop.build_key(source, changed, cmd) != c_loop.build_key(source, header, cmd)


def test_a_c_type_without_a_ctypes_counterpart_is_refused():
    import pytest

    with pytest.raises(ValueError, match="unknown C type 'float \\*'"):
        c_loop_layout._ctype("float *", {})
    with pytest.raises(ValueError, match="one level of pointer"):
        c_loop_layout._ctype("double **", {})
