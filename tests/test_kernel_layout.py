"""The C loop's plan layout: one declaration (cosim/kernel_layout.py), two renderings that
must agree byte for byte, and a build key that follows the declaration."""

from __future__ import annotations

import dataclasses

from cosim import kernel, kernel_layout


def test_compiled_structs_match_the_ctypes_structures():
    lib = kernel.library()
    assert lib is not None  # the same C compiler builds the FMUs
    compiled = kernel.compiled_layout(lib)
    expected = kernel_layout.ctypes_layout()
    # every struct and every field, as the C compiler laid them out in the generated header
    assert set(compiled) == {name for name, _ in kernel_layout.layout_entries()}
    assert compiled == expected
    assert compiled["KPlan"] > compiled["KPlan.fail_status"] > compiled["KPlan.comps"] > 0


def test_a_changed_declaration_changes_the_header_and_the_build_key():
    cmd = kernel.compile_command()
    source = kernel.SOURCE.read_bytes()
    header = kernel_layout.header()
    old = kernel_layout.STRUCTS
    kop = next(s for s in old if s.name == "KOp")
    widened = dataclasses.replace(kop, fields=kop.fields + (kernel_layout.Field("long", "x"),))
    try:
        kernel_layout.STRUCTS = tuple(widened if s is kop else s for s in old)
        changed = kernel_layout.header()
    finally:
        kernel_layout.STRUCTS = old
    assert "    long x;" in changed and "offsetof(KOp, x)" in changed
    assert kernel.build_key(source, changed, cmd) != kernel.build_key(source, header, cmd)


def test_a_c_type_without_a_ctypes_counterpart_is_refused():
    import pytest

    with pytest.raises(ValueError, match="unknown C type 'float \\*'"):
        kernel_layout._ctype("float *", {})
    with pytest.raises(ValueError, match="one level of pointer"):
        kernel_layout._ctype("double **", {})
