"""Turn a CasADi block (:mod:`controllers.block`) into an FMI 2.0 Co-Simulation FMU.

:func:`block_sources` generates the block's C with CasADi's ``CodeGenerator``, wraps it in
``fmus/c/casadi_block.c`` and returns the sources for :mod:`fmus.packing`. Direct feedthrough
in ``ModelStructure/Outputs`` is taken from the structural sparsity of ``d y / d u`` in the
CasADi graph, element by element, never written by hand.

Why this exporter lives in ``controllers/`` and not in ``fmus/``: the layers are fmus (FMU
toolchain, language-neutral: interfaces, C, packing, cache) <- controllers (CasADi) <- cosim.
The exporter needs CasADi and the :class:`~controllers.block.Block` that every controller is
written as, so it sits with its users and uses the toolchain below it; putting it in ``fmus/``
would make the toolchain depend on CasADi (building the plant needs none) and tie it to one way
of writing models. The C template it fills, ``fmus/c/casadi_block.c``, is plain FMI C and stays
with the other shared C.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from fmus.model_description import ModelInterface, ScalarVariable
from fmus.packing import FmuSources
from fmus.paths import C_DIR

from .block import Block


@dataclass
class _Layout:
    variables: list[ScalarVariable] = field(default_factory=list)
    slot_of_arg: dict[str, int] = field(default_factory=dict)  # function arg -> first r[] slot
    slot_of_res: dict[str, int] = field(default_factory=dict)  # output result -> first r[] slot
    int_slots: list[int] = field(default_factory=list)
    int_range: list[tuple[int | None, int | None]] = field(default_factory=list)  # per int slot


def _validate(block: Block) -> None:
    f = block.function
    ports = {p.name: p for p in block.ports}
    for i in range(f.n_in()):
        n = f.name_in(i)
        if n not in ports or ports[n].role not in ("state", "input", "parameter", "time",
                                                   "sample_period"):
            raise ValueError(f"{block.name}: argument {n!r} has no state/input/parameter role")
        if f.size_in(i) != (ports[n].size, 1) and f.numel_in(i) != ports[n].size:
            raise ValueError(f"{block.name}: argument {n!r} has size {f.size_in(i)}, "
                             f"port says {ports[n].size}")
    for j in range(f.n_out()):
        n = f.name_out(j)
        if n not in ports:
            raise ValueError(f"{block.name}: result {n!r} has no role")
    states = [p.name for p in block.ports if p.role == "state" and p.next_of is None]
    updated = {p.next_of for p in block.ports if p.next_of}
    if set(states) != updated:
        raise ValueError(f"{block.name}: every state needs exactly one update; "
                         f"states {sorted(states)}, updated {sorted(updated)}")
    if "T_s" not in ports:
        raise ValueError(f"{block.name}: the block needs a T_s (sample period) argument")


def _dense(f: ca.Function) -> ca.Function:
    """Same function with dense arguments and results (the C wrapper copies whole vectors)."""
    sym = f.sx_in() if f.is_a("SXFunction") else f.mx_in()
    sym = [type(s).sym(f.name_in(i), f.numel_in(i)) for i, s in enumerate(sym)]
    outs = f.call([ca.reshape(s, f.size_in(i)) for i, s in enumerate(sym)])
    outs = [ca.densify(ca.vec(o)) for o in outs]
    return ca.Function(f.name(), sym, outs, f.name_in(), f.name_out())


def dependencies(block: Block) -> dict[str, list[str]]:
    """For each scalar output, the scalar inputs it depends on directly (structural)."""
    f = _dense(block.function)
    ports = {p.name: p for p in block.ports}
    deps: dict[str, list[str]] = {}
    for j in range(f.n_out()):
        out = ports[f.name_out(j)]
        if out.role != "output":
            continue
        out_names = out.scalar_names()
        for name in out_names:
            deps[name] = []
        for i in range(f.n_in()):
            inp = ports[f.name_in(i)]
            if inp.role != "input":
                continue
            sp = f.sparsity_jac(i, j)  # rows: output elements, cols: input elements
            rows, cols = sp.get_triplet()
            in_names = inp.scalar_names()
            for r, c in zip(rows, cols):
                deps[out_names[r]].append(in_names[c])
    return {k: sorted(set(v), key=v.index) for k, v in deps.items() if v}


def _layout(block: Block) -> _Layout:
    lay = _Layout()
    order = ["sample_period", "parameter", "state", "input", "output"]
    ports = sorted((p for p in block.ports if p.next_of is None and p.role in order),
                   key=lambda p: order.index(p.role))
    slot = 0
    int_ports = []
    for p in ports:
        if p.type in ("Integer", "Enumeration"):
            int_ports.append(p)
            continue
        causality = {"sample_period": "parameter", "state": "local"}.get(p.role, p.role)
        if p.role == "sample_period":
            variability = "fixed"
        elif p.role == "parameter":
            variability = "tunable"
        elif p.role == "state":
            variability = "discrete"
        else:
            variability = "continuous"
        starts, units = p.starts(), p.units()
        for k, n in enumerate(p.scalar_names()):
            desc = p.description + (f" (element {k + 1})" if p.size > 1 else "")
            if p.role == "state":
                desc = (desc + "; discrete state").lstrip("; ")
            lay.variables.append(ScalarVariable(
                n, causality, start=None if p.role == "output" else starts[k], unit=units[k],
                description=desc, variability=variability))
        if p.role == "output":
            lay.slot_of_res[p.name] = slot
        else:
            lay.slot_of_arg[p.name] = slot
        slot += p.size
    n_real = slot
    lay.slot_of_arg["t"] = n_real  # hidden time slot
    slot = n_real + 1
    for p in int_ports:
        if p.size != 1 or p.role != "parameter":
            raise ValueError(f"{block.name}: {p.type} is only supported for scalar parameters")
        enum = p.type == "Enumeration"  # its range is its declared type's, not min/max attributes
        lay.variables.append(ScalarVariable(p.name, "parameter", type=p.type,
                                            start=int(p.starts()[0]), description=p.description,
                                            variability="tunable", min=None if enum else p.min,
                                            max=None if enum else p.max,
                                            declared_type=p.declared_type))
        lay.int_range.append((p.min, p.max))
        lay.slot_of_arg[p.name] = slot
        lay.int_slots.append(slot)
        slot += 1
    return lay


def block_interface(block: Block) -> tuple[ModelInterface, _Layout]:
    _validate(block)
    lay = _layout(block)
    interface = ModelInterface(block.name, block.description, lay.variables,
                               dependencies=dependencies(block),
                               default_step=block.sample_period)
    return interface, lay


def _c_array(ctype: str, name: str, values) -> str:
    values = [str(v) for v in values] or ["0"]
    return f"static const {ctype} {name}[{len(values)}] = {{{', '.join(values)}}};"


def block_sources(block: Block, workdir: Path) -> tuple[FmuSources, tuple[str, ...]]:
    """Generate C for ``block`` into ``workdir``; return the FMU sources and extra cache keys."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    interface, lay = block_interface(block)
    cname = f"{block.name}_block"
    fns = block_functions(block, cname)
    cg = ca.CodeGenerator("block_gen.c", {"with_header": True, "casadi_real": "double",
                                          "casadi_int": "long long int"})
    for g in fns.mains + fns.pres:
        cg.add(g)
    cg.generate(str(workdir) + "/")
    _post_process(workdir / "block_gen.c")
    f = fns.mains[0]
    n_in = f.n_in() - 1  # the arguments in r[]; then the parameter-only values
    sizes = fns.mains + fns.pres
    ports = {p.name: p for p in block.ports}
    reals = [v for v in interface.variables if v.type == "Real"]
    ints = [v for v in interface.variables if v.type in ("Integer", "Enumeration")]  # fmi2Integer
    idx = {v.name: v.value_reference for v in reals}

    def vr_range(role):
        names = [v.name for p in block.ports if p.role == role and p.next_of is None
                 and p.type == "Real" for v in reals if v.name in p.scalar_names()]
        vrs = [idx[n] for n in names]
        return (min(vrs), max(vrs) + 1) if vrs else (0, 0)

    arg_slots, res_slots, res_is_state = [], [], []
    for i in range(n_in):
        arg_slots.append(str(lay.slot_of_arg[f.name_in(i)]))
    params = [v.value_reference for v in reals if v.causality == "parameter"]
    if params != list(range(len(params))):
        raise ValueError(f"{block.name}: the Real parameters must have the first value references")
    state_begin = vr_range("state")[0]
    for j in range(f.n_out()):
        p = ports[f.name_out(j)]
        if p.role == "state":
            res_slots.append(str(lay.slot_of_arg[p.next_of] - state_begin))
            res_is_state.append("1")
        else:
            res_slots.append(str(lay.slot_of_res[p.name]))
            res_is_state.append("0")
    n_state = sum(p.size for p in block.ports if p.role == "state" and p.next_of is None)
    st, inp, out = vr_range("state"), vr_range("input"), vr_range("output")
    starts = [repr(float(v.start)) if v.start is not None else "0.0" for v in reals]
    names = ['"' + v.name.replace('"', "'") + '"' for v in reals]
    lines = [
        "/* generated by controllers/block_export.py; do not edit */",
        f'#define BLOCK_NAME "{block.name}"',
        f'#define BLOCK_GUID "{_guid(interface)}"',
        f"#define BLOCK_N_IN {n_in}",
        f"#define BLOCK_N_OUT {f.n_out()}",
        f"#define BLOCK_SZ_ARG {max(g.sz_arg() for g in sizes)}",
        f"#define BLOCK_SZ_RES {max(g.sz_res() for g in sizes)}",
        f"#define BLOCK_SZ_IW {max(g.sz_iw() for g in sizes)}",
        f"#define BLOCK_SZ_W {max(g.sz_w() for g in sizes)}",
        f"#define N_PARAM_REAL {len(params)}",
        f"#define N_PRE {max(g.nnz_out(0) for g in fns.pres)}",
        f"#define N_VARIANTS {len(fns.mains)}",
        f"#define N_REAL {len(reals)}",
        f"#define TIME_SLOT {lay.slot_of_arg['t']}",
        f"#define N_SLOTS {len(reals) + 1 + len(ints)}",
        f"#define N_STATE {n_state}",
        f"#define N_INT {len(ints)}",
        f"#define TS_VR {idx['T_s']}",
        f"#define STATE_BEGIN {st[0]}",
        f"#define STATE_END {st[1] if n_state else st[0]}",
        f"#define INPUT_BEGIN {inp[0]}",
        f"#define INPUT_END {inp[1]}",
        f"#define OUTPUT_BEGIN {out[0]}",
        f"#define OUTPUT_END {out[1]}",
        _c_array("int", "ARG_SLOT", arg_slots),
        _c_array("int", "RES_SLOT", res_slots),
        _c_array("int", "RES_IS_STATE", res_is_state),
        _c_array("double", "START", starts),
        _c_array("char *const", "NAMES", names),
        _c_array("int", "INT_SLOT", [str(s) for s in lay.int_slots]),
        _c_array("int", "INT_MIN_V", [str(lo if lo is not None else -2**31 + 1)
                                      for lo, _ in lay.int_range]),
        _c_array("int", "INT_MAX_V", [str(hi if hi is not None else 2**31 - 1)
                                      for _, hi in lay.int_range]),
        _c_array("char *const", "INT_NAMES", [f'"{v.name}"' for v in ints]),
        "",
    ]
    if ints:  # integer start values live in their hidden slots
        lines.insert(-1, "#define INT_STARTS_IN_SLOTS 1")
    lines[-1:-1] = _variant_table(fns, lay)
    (workdir / "block_config.h").write_text("\n".join(lines))
    interface.guid = _guid(interface)
    template = workdir / "casadi_block.c"
    template.write_text(_template_with_int_starts(ints, lay))
    sources = FmuSources(interface, [template, workdir / "block_gen.c"],
                         include_dirs=[workdir, C_DIR],
                         defines={"CASADI_SYMBOL_EXPORT": ""})
    return sources, (f"casadi {ca.__version__}",)


def split_parametric(sym: list, outs: list, par: list, name: str, names_in: list[str],
                     names_out: list[str]) -> tuple[ca.Function, ca.Function]:
    """Expressions ``outs`` of the arguments ``sym`` as (f, pre): ``pre`` evaluates every
    subexpression that depends on the parameters ``par`` only (CasADi's extract_parametric),
    ``f`` is the function with those values as one more, last argument. The FMU evaluates
    ``pre`` only after a parameter changed, ``f`` every sample. Each value is computed by the
    same operations as in the whole function, so the results are the same bits. (Without
    parameter-only work, or for MX, ``pre`` returns nothing.)"""
    symbols, parametric = [], []
    if par and isinstance(sym[0], ca.SX):
        outs, symbols, parametric = ca.extract_parametric(outs, ca.vertcat(*par))
    kind = type(sym[0])
    cache = ca.vertcat(*symbols) if symbols else kind.sym("parametric", 0, 1)
    values = ca.densify(ca.vertcat(*parametric)) if parametric else kind(0, 1)
    pre = ca.Function(f"{name}_pre", sym, [values], names_in, ["parametric"])
    main = ca.Function(name, sym + [cache], outs, names_in + ["parametric"], names_out)
    return main, pre


@dataclass
class BlockFunctions:
    """The functions the FMU of a block runs: for each variant (one combination of items of
    its specialised enumerations; one variant if it has none) the per-sample function and its
    parameter-only part (:func:`split_parametric`). ``selectors`` are those enumerations as
    (port name, first item value, number of items); the variant index is mixed-radix in their
    order, the last one counting fastest."""

    mains: list[ca.Function]
    pres: list[ca.Function]
    selectors: list[tuple[str, int, int]]


def block_functions(block: Block, name: str) -> BlockFunctions:
    """The block's functions, specialised on each item of every enumeration declared with
    ``specialise=True``: the enumeration becomes a constant in the expressions, so CasADi drops
    what the other items compute (an ``if_else`` keeps only its taken branch). That branch
    computes the same values as in the whole function, so the results are the same numbers."""
    f = _dense(block.function)
    sym = f.sx_in() if f.is_a("SXFunction") else f.mx_in()
    outs = f.call(sym)
    ports = {p.name: p for p in block.ports}
    names_in = [f.name_in(i) for i in range(f.n_in())]
    par = [s for i, s in enumerate(sym)
           if ports[names_in[i]].role in ("parameter", "sample_period")]
    spec = [i for i, n in enumerate(names_in) if ports[n].specialise]
    if spec and not f.is_a("SXFunction"):
        raise ValueError(f"{block.name}: only SX blocks can be specialised on an enumeration")
    items = [[i.value for i in ports[names_in[i]].declared_type.items] for i in spec]
    mains, pres = [], []
    for k, combo in enumerate(itertools.product(*items)):
        expr = ca.substitute(outs, [sym[i] for i in spec], [ca.SX(v) for v in combo]) \
            if spec else outs
        main, pre = split_parametric(sym, expr, par, f"{name}_{k}" if spec else name, names_in,
                                     f.name_out())
        mains.append(main)
        pres.append(pre)
    selectors = [(names_in[i], min(v), len(v)) for i, v in zip(spec, items)]
    return BlockFunctions(mains, pres, selectors)


#: CasADi's fmin/fmax wrappers call libm; written out with the results of glibc's x86-64 fmin and
#: fmax for every input (the smaller or larger number, the second one of two equal ones such as
#: -0 and +0, the other one when one is a NaN), so that the compiler emits minsd/maxsd in place
#: and keeps the values around them in registers instead of spilling them across a call
_MIN_MAX = {
    "return fmin(x, y);": "return isnan(x) ? (isnan(y) ? x + y : y) : isnan(y) ? x : (x < y ? x : y);",
    "return fmax(x, y);": "return isnan(x) ? (isnan(y) ? x + y : y) : isnan(y) ? x : (x > y ? x : y);",
}


#: CasADi's generated code tests every argument and result pointer for NULL at every element
#: (an optional argument reads as 0, an unwanted result is not written); the template passes
#: every one (block_pointers in casadi_block.c), so the tests are dropped: a branch less per
#: element, the same values
_OPTIONAL_ARG = re.compile(r"arg\[(\d+)\]\? (arg\[\1\]\[\d+\]) : 0;")
_OPTIONAL_RES = re.compile(r"if \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)")


def _post_process(path: Path) -> None:
    """The generated C as the FMU runs it: inline fmin/fmax, no NULL tests of its pointers."""
    text = path.read_text()
    for call, inline in _MIN_MAX.items():
        text = text.replace(call, inline)
    text = _OPTIONAL_ARG.sub(r"\2;", text)
    text = _OPTIONAL_RES.sub(r"\2", text)
    path.write_text(text)


def _variant_table(fns: BlockFunctions, lay: _Layout) -> list[str]:
    """C: the functions of each variant and block_variant(r), the index of the variant that the
    enumeration values in r[] select."""
    sig = "(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int)"
    index, stride = [], 1
    for port, first, count in reversed(fns.selectors):
        index.append(f"((int)lround(r[{lay.slot_of_arg[port]}]) - {first}) * {stride}")
        stride *= count
    return [
        f"static int (*const BLOCK_EVALS[N_VARIANTS]){sig} = "
        f"{{{', '.join(g.name() for g in fns.mains)}}};",
        f"static int (*const BLOCK_PRES[N_VARIANTS]){sig} = "
        f"{{{', '.join(g.name() for g in fns.pres)}}};",
        "static int block_variant(const double *r) {",
        "    (void)r;",
        f"    return {' + '.join(index) or '0'};",
        "}",
    ]


def _template_with_int_starts(ints, lay) -> str:
    """The wrapper template, with integer parameter defaults written into block_defaults()."""
    src = (C_DIR / "casadi_block.c").read_text()
    inits = "".join(f"    b->s.r[{slot}] = {int(v.start)};\n" for v, slot in zip(ints, lay.int_slots))
    marker = "    b->s.dirty = 1;\n    b->s.phase = FMU_INSTANTIATED;\n"
    return src.replace(marker, inits + marker, 1)


def _guid(interface: ModelInterface) -> str:
    import uuid

    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, interface.fingerprint())) + "}"
