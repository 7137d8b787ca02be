"""The C loop's plan layout, declared once: rendered as ctypes Structures for c_loop.py and as
the C header ``c_loop_plan.h`` that c_loop.c includes (generated next to the built library and
part of its build hash, so a change here rebuilds the C loop).

Fields are written in C spelling; the ctypes type follows from it. The header also carries a
table of every struct's ``sizeof`` and every field's ``offsetof`` as the C compiler sees them,
which the C loop exports (``cosim_c_loop_layout``) so that a test can check ctypes agrees.
"""

from __future__ import annotations

import ctypes
from ctypes import (POINTER, Structure, c_double, c_int, c_long, c_longlong, c_size_t, c_uint,
                    c_void_p)
from dataclasses import dataclass

# the FMI 2.0 entry points the loop calls (fmi2Status and fmi2Boolean are int)
FUNCTION_TYPES = {
    "SetRealFn": "int (*SetRealFn)(void *, const unsigned *, size_t, const double *)",
    "GetRealFn": "int (*GetRealFn)(void *, const unsigned *, size_t, double *)",
    "DoStepFn": "int (*DoStepFn)(void *, double, double, int)",
    "SetIntFn": "int (*SetIntFn)(void *, const unsigned *, size_t, const int *)",
    "GetIntFn": "int (*GetIntFn)(void *, const unsigned *, size_t, int *)",
}
_SCALARS = {"int": c_int, "unsigned": c_uint, "long": c_long, "long long": c_longlong,
            "size_t": c_size_t, "double": c_double}


@dataclass(frozen=True)
class Field:
    c_type: str  # C spelling: "double", "const unsigned *", "KRun *", "SetRealFn"
    name: str
    comment: str = ""


@dataclass(frozen=True)
class StructDecl:
    name: str
    comment: str
    fields: tuple[Field, ...]


STRUCTS = (
    StructDecl("KComp", "one component: its FMU instance and entry points, its outputs", (
        Field("void *", "instance"),
        Field("SetRealFn", "set_real"),
        Field("GetRealFn", "get_real"),
        Field("DoStepFn", "do_step"),
        Field("double", "h", "communication step, s"),
        Field("const unsigned *", "out_vr"),
        Field("size_t", "n_out"),
        Field("double *", "out", "its slots in the signal vector"),
        Field("SetIntFn", "set_integer"),
        Field("SetIntFn", "set_boolean"),
        Field("GetIntFn", "get_integer"),
        Field("GetIntFn", "get_boolean"),
        Field("const unsigned *", "int_vr", "Integer outputs"),
        Field("size_t", "n_int"),
        Field("const unsigned *", "bool_vr", "Boolean outputs"),
        Field("size_t", "n_bool"),
        Field("int *", "discrete", "its Integer then Boolean slots in the discrete vector"),
        Field("double *", "copies", "their Real copies in the signal vector"),
    )),
    StructDecl("KRun", "one fmi2Set<kind>: n inputs read from consecutive slots", (
        Field("int", "comp"),
        Field("const unsigned *", "vr"),
        Field("size_t", "n"),
        Field("const double *", "src", "Real: slots of the signal vector"),
        Field("int", "kind", "0 Real, 1 Integer, 2 Boolean"),
        Field("const int *", "isrc", "Integer, Boolean: slots of the discrete vector"),
    )),
    StructDecl("KOp", "a component's input runs, then (pass 1) its outputs", (
        Field("int", "comp"),
        Field("int", "run0", "Real runs [run0, run1)"),
        Field("int", "run1"),
        Field("int", "run2", "Integer and Boolean runs [run1, run2)"),
        Field("int", "discrete", "pass 1: it has Integer or Boolean outputs"),
    )),
    StructDecl("KPlan", "the whole schedule of one run, and where a failure happened", (
        Field("int", "n_comps"),
        Field("KComp *", "comps"),
        Field("KRun *", "runs"),
        Field("int", "L", "phases in the multirate cycle"),
        Field("const int *", "p1_start", "pass-1 ops of phase ph: p1[p1_start[ph] .. "
                                         "p1_start[ph + 1])"),
        Field("const KOp *", "p1"),
        Field("const int *", "p2_start"),
        Field("const KOp *", "p2"),
        Field("const int *", "do_start"),
        Field("const int *", "do_comp"),
        Field("double", "base", "base step, s"),
        Field("long", "every", "record every `every` base steps"),
        Field("const double *", "signals"),
        Field("const long *", "rec_idx", "recorded signal slots"),
        Field("long", "n_rec"),
        Field("double *", "rec_data", "rows of (1 + n_rec) doubles: t, then the recorded slots"),
        Field("long", "rec_cap"),
        Field("long", "rec_row", "in/out: next row"),
        Field("long long *", "acc_ns", "per component"),
        Field("long", "fail_k", "out: where it failed"),
        Field("int", "fail_comp"),
        Field("int", "fail_call", "index in CALLS (c_loop_layout.py)"),
        Field("int", "fail_status"),
    )),
)
# fail_call's values; the header names each as CALL_<name without fmi2> (CALL_SetReal, ...)
CALLS = ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep", "fmi2SetInteger", "fmi2SetBoolean",
         "fmi2GetInteger", "fmi2GetBoolean")


def _ctype(spelling: str, structs: dict[str, type]):
    words = spelling.replace("*", " * ").split()
    words = [w for w in words if w != "const"]
    stars = words.count("*")
    base = " ".join(w for w in words if w != "*")
    if base in FUNCTION_TYPES or (base == "void" and stars == 1):
        return c_void_p
    if stars > 1:
        raise ValueError(f"C loop layout: {spelling!r}: one level of pointer at most")
    target = _SCALARS.get(base) or structs.get(base)
    if target is None:
        raise ValueError(f"C loop layout: unknown C type {spelling!r} (declare structs before "
                         "their use)")
    return POINTER(target) if stars else target


def _structures() -> dict[str, type]:
    out: dict[str, type] = {}
    for decl in STRUCTS:
        fields = [(f.name, _ctype(f.c_type, out)) for f in decl.fields]
        out[decl.name] = type(decl.name, (Structure,), {"_fields_": fields,
                                                        "__doc__": decl.comment})
    return out


STRUCTURES = _structures()
KComp, KRun, KOp, KPlan = (STRUCTURES[n] for n in ("KComp", "KRun", "KOp", "KPlan"))


def layout_entries() -> list[tuple[str, str]]:
    """(name, C expression) of every struct size and field offset, in declaration order."""
    out = []
    for decl in STRUCTS:
        out.append((decl.name, f"sizeof({decl.name})"))
        out += [(f"{decl.name}.{f.name}", f"offsetof({decl.name}, {f.name})")
                for f in decl.fields]
    return out


def ctypes_layout() -> dict[str, int]:
    """The same sizes and offsets as ctypes lays the Structures out."""
    out = {}
    for decl in STRUCTS:
        s = STRUCTURES[decl.name]
        out[decl.name] = ctypes.sizeof(s)
        out.update({f"{decl.name}.{f.name}": getattr(s, f.name).offset for f in decl.fields})
    return out


def _declaration(f: Field) -> str:
    sep = "" if f.c_type.endswith("*") else " "
    line = f"    {f.c_type}{sep}{f.name};"
    return f"{line:<40}/* {f.comment} */" if f.comment else line


def header() -> str:
    """The text of c_loop_plan.h."""
    lines = ["/* c_loop_plan.h: generated by cosim/stepping/c_loop_layout.py from its",
             " * declarations; do not edit (change the declarations there). */",
             "#ifndef COSIM_C_LOOP_PLAN_H", "#define COSIM_C_LOOP_PLAN_H", "",
             "#include <stddef.h>", ""]
    lines += [f"typedef {sig};" for sig in FUNCTION_TYPES.values()]
    lines += ["", "/* KPlan.fail_call: which FMI function failed */",
              "enum { " + ", ".join(f"CALL_{c[4:]} = {i}" for i, c in enumerate(CALLS)) + " };"]
    for decl in STRUCTS:
        lines += ["", f"/* {decl.comment} */", "typedef struct {"]
        lines += [_declaration(f) for f in decl.fields]
        lines.append(f"}} {decl.name};")
    entries = layout_entries()
    lines += ["", "/* sizeof and offsetof as this compiler lays the structs out (checked against",
              " * ctypes by the tests through cosim_c_loop_layout) */",
              f"#define COSIM_PLAN_LAYOUT_N {len(entries)}",
              "static const char *const cosim_plan_layout_names[] = {"]
    lines += [f'    "{name}",' for name, _ in entries]
    lines += ["};", "static const size_t cosim_plan_layout_values[] = {"]
    lines += [f"    {expr}," for _, expr in entries]
    lines += ["};", "", "#endif", ""]
    return "\n".join(lines)
