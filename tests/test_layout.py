"""The package layers, read from the source: no import of a higher layer from a lower one, no
import cycle among modules, a workbench core that knows no project module, and no module that
reaches its own package's ``__init__``. The layout itself is described in docs/architecture.md.

Layers, lowest first:
  fmus         FMU toolchain, hand-written FMUs, the plant's model data
  controllers  CasADi blocks; may use the fmus toolchain and the plant model
  hardware     the HIL FMU and its support, beside controllers; may use fmus
  cosim        the workbench (master, scenarios, registry, CLI, ...)
  cosim.apps   applications of the workbench
A module may import its own package and lower layers; two packages of one layer may not import
each other. Every import counts for the layers, also one inside a function; for cycles only the
imports that run when a module is imported (module level, outside ``if TYPE_CHECKING``).

The core (``cosim`` without ``cosim.apps``) imports no project module: no controller, nothing of
``hardware``, no project FMU (a subpackage of ``fmus``; the toolchain modules directly in
``fmus/`` are the workbench's). What the project adds reaches the core through the applications
registered as entry points (cosim/applications.py).

A module does not import its own package, or a package above it, at module level
(``from . import x``, ``from .. import y``, ``import cosim``): that runs the package's
``__init__``, which imports the module again (a cycle through the ``__init__``). It names the
submodule instead (``from .x import f``, ``import cosim.scenario.x as x``).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: package -> layer (the longest matching prefix decides)
# the command line is the entry point above everything: it dispatches to the applications
LAYERS = {"fmus": 0, "controllers": 1, "hardware": 1, "cosim": 2, "cosim.apps": 3,
          "cosim.cli": 4, "cosim.__main__": 5}


@dataclass(frozen=True)
class Import:
    source: str       # importing module
    target: str       # imported project module
    line: int
    module_level: bool


def _package_of(name: str) -> str | None:
    """The LAYERS key a module belongs to (longest prefix)."""
    best = None
    for pkg in LAYERS:
        if (name == pkg or name.startswith(pkg + ".")) and (best is None or len(pkg) > len(best)):
            best = pkg
    return best


def _modules(root: Path) -> dict[str, Path]:
    """Dotted name -> file of every module under the layered packages."""
    out = {}
    for top in {p.split(".")[0] for p in LAYERS}:
        for f in sorted((root / top).rglob("*.py")) if (root / top).is_dir() else []:
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = f
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(name: str, path: Path, known: set[str]) -> list[Import]:
    """The project modules ``name`` imports, resolved (relative, ``from pkg import mod``)."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    found: list[Import] = []

    def project(target: str) -> str | None:
        # the longest known module that target names (``import a.b.c`` of function c -> a.b)
        while target and target not in known:
            target = target.rpartition(".")[0]
        return target or None

    def visit(node: ast.AST, module_level: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                visit(child, False)
                continue
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                visit(child, False)
                continue
            targets: list[str] = []
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")[: len(package.split(".")) - child.level + 1]
                    base_name = ".".join(base)
                    mod = f"{base_name}.{child.module}" if child.module else base_name
                else:
                    mod = child.module or ""
                # ``from pkg import mod``: the submodules named, else the module itself
                targets = [f"{mod}.{a.name}" for a in child.names
                           if f"{mod}.{a.name}" in known] or [mod]
            for t in targets:
                resolved = project(t)
                if resolved and resolved != name:
                    found.append(Import(name, resolved, child.lineno, module_level))
            visit(child, module_level)

    visit(ast.parse(path.read_text(), str(path)), True)
    return found


def layer_violations(root: Path) -> list[str]:
    mods = _modules(root)
    problems = []
    for name, path in mods.items():
        src_pkg = _package_of(name)
        for imp in _imports(name, path, set(mods)):
            dst_pkg = _package_of(imp.target)
            if src_pkg is None or dst_pkg is None or dst_pkg == src_pkg:
                continue
            if LAYERS[dst_pkg] >= LAYERS[src_pkg]:
                problems.append(f"{path.relative_to(root)}:{imp.line}: {name} ({src_pkg}) "
                                f"imports {imp.target} ({dst_pkg}), not a lower layer")
    return problems


def import_cycles(root: Path) -> list[list[str]]:
    """Strongly connected groups (more than one module) of the module-level import graph."""
    mods = _modules(root)
    graph = {n: sorted({i.target for i in _imports(n, p, set(mods)) if i.module_level})
             for n, p in mods.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def connect(v: str) -> None:  # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for v in graph:
        if v not in index:
            connect(v)
    return groups


def test_no_package_imports_a_higher_layer():
    assert layer_violations(ROOT) == []


def test_no_module_level_import_cycle():
    assert import_cycles(ROOT) == []


def test_the_registry_names_only_modules_below_the_workbench():
    # registry rows are imported by name when an FMU is built, invisible to the ast check above
    from cosim.registry import FMUS

    assert FMUS, "no FMU registered: the entry points of pyproject.toml are not read"
    for name, entry in FMUS.items():
        assert LAYERS[_package_of(entry.module)] < LAYERS["cosim"], (name, entry.module)


def test_every_registered_application_is_an_application_of_the_workbench():
    # entry points name their module as a string, invisible to the ast check above
    from cosim.applications import _declared

    declared = _declared()
    assert declared
    for name, target in declared:
        assert _package_of(target.partition(":")[0]) == "cosim.apps", (name, target)


#: the core's names for the project: controllers, hardware, and fmus' FMU subpackages
def _is_project_module(name: str, root: Path) -> bool:
    top, _, rest = name.partition(".")
    if top in ("controllers", "hardware"):
        return True
    return top == "fmus" and bool(rest) and (root / "fmus" / rest.split(".")[0]).is_dir()


def _is_core(name: str) -> bool:
    return name.startswith("cosim") and _package_of(name) != "cosim.apps"


def core_project_imports(root: Path) -> list[str]:
    mods = _modules(root)
    return [f"{path.relative_to(root)}:{imp.line}: {name} (the workbench core) imports "
            f"{imp.target}, a project module"
            for name, path in mods.items() if _is_core(name)
            for imp in _imports(name, path, set(mods)) if _is_project_module(imp.target, root)]


def own_package_imports(root: Path) -> list[str]:
    """Module-level imports of a module's own package or an ancestor of it (its ``__init__``)."""
    mods = _modules(root)
    problems = []
    for name, path in mods.items():
        if path.name == "__main__.py":  # run as a script of its package, which is imported
            continue
        is_package = path.name == "__init__.py"
        parts = name.split(".")
        # a package's __init__ may import its own submodules; its ancestors it may not
        ancestors = {".".join(parts[:i]) for i in range(1, len(parts))}
        for node in _module_level_imports(ast.parse(path.read_text(), str(path))):
            named = _named_package(node, name, is_package)
            if named in ancestors:
                problems.append(f"{path.relative_to(root)}:{node.lineno}: {name} imports its "
                                f"package {named} (its __init__); import the submodule itself")
    return problems


def _module_level_imports(tree: ast.Module):
    for node in tree.body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, ast.Try):
            yield from (n for n in node.body if isinstance(n, (ast.Import, ast.ImportFrom)))


def _named_package(node, name: str, is_package: bool) -> str | None:
    """The module an import statement runs the ``__init__`` of as its own target: the ``X`` of
    ``from X import a`` or ``import X`` (a dotted ``import X.y`` names y, not X)."""
    if isinstance(node, ast.Import):
        plain = [a.name for a in node.names if "." not in a.name]
        return plain[0] if plain else None
    if node.level:
        package = name if is_package else name.rpartition(".")[0]
        base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
        return f"{base}.{node.module}" if node.module else base
    return node.module


def test_the_workbench_core_imports_no_project_module():
    assert core_project_imports(ROOT) == []


def test_the_controllers_reach_the_plant_through_one_module():
    # the controllers are designed for the plant (its MJCF, tool, hydrodynamics): one door
    mods = _modules(ROOT)
    found = [f"{mods[n].relative_to(ROOT)}:{i.line}: {n} imports {i.target}"
             for n in mods if n.startswith("controllers.") and n != "controllers.plant_data"
             for i in _imports(n, mods[n], set(mods)) if i.target.startswith("fmus.plant")]
    assert found == []


def test_no_module_imports_its_own_package():
    assert own_package_imports(ROOT) == []


def test_the_core_check_allows_the_toolchain_and_the_applications(tmp_path):
    _write(tmp_path, {"cosim/a.py": "from fmus.paths import build_dir\n", "fmus/paths.py": "",
                      "fmus/plant/__init__.py": "",
                      "cosim/apps/b.py": "from controllers import c\nimport fmus.plant\n",
                      "controllers/c.py": ""})
    assert core_project_imports(tmp_path) == []


def test_the_own_package_check_finds_an_import_through_the_init(tmp_path):
    _write(tmp_path, {"cosim/__init__.py": "", "cosim/s/__init__.py": "from .p import f\n",
                      "cosim/s/p.py": "from . import y\nfrom .y import g\n", "cosim/s/y.py": "",
                      "cosim/s/q.py": "from .. import e\ndef f():\n    from . import y\n",
                      "cosim/e.py": "", "cosim/t.py": "import cosim\nimport cosim.e as e\n"})
    assert own_package_imports(tmp_path) == [
        "cosim/s/p.py:1: cosim.s.p imports its package cosim.s (its __init__); import the "
        "submodule itself",
        "cosim/s/q.py:1: cosim.s.q imports its package cosim (its __init__); import the "
        "submodule itself",
        "cosim/t.py:1: cosim.t imports its package cosim (its __init__); import the submodule "
        "itself"]


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        f = root / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)


@pytest.mark.parametrize("check, files, expected", [
    (layer_violations, {"fmus/a.py": "def f():\n    from controllers import b\n",
                        "controllers/b.py": ""},
     "fmus/a.py:2: fmus.a (fmus) imports controllers.b (controllers)"),
    (layer_violations, {"controllers/a.py": "from hardware.b import x\n", "hardware/b.py": "x = 1\n"},
     "controllers/a.py:1: controllers.a (controllers) imports hardware.b (hardware)"),
    (layer_violations, {"cosim/a.py": "from .apps import paper\n", "cosim/apps/__init__.py": "",
                        "cosim/apps/paper.py": ""},
     "cosim/a.py:1: cosim.a (cosim) imports cosim.apps.paper (cosim.apps)"),
    (core_project_imports, {"cosim/a.py": "def f():\n    from controllers import b\n",
                            "controllers/b.py": ""},
     "cosim/a.py:2: cosim.a (the workbench core) imports controllers.b"),
    (core_project_imports, {"cosim/cli/x.py": "from fmus.plant import model\n",
                            "cosim/cli/__init__.py": "", "fmus/plant/__init__.py": "",
                            "fmus/plant/model.py": ""},
     "cosim/cli/x.py:1: cosim.cli.x (the workbench core) imports fmus.plant.model"),
])
def test_the_checks_find_a_forbidden_import(tmp_path, check, files, expected):
    _write(tmp_path, files)
    problems = check(tmp_path)
    assert len(problems) == 1 and problems[0].startswith(expected)


def test_the_layer_check_allows_downward_imports(tmp_path):
    _write(tmp_path, {"cosim/apps/paper.py": "from cosim import master\nfrom ..scenario import S\n"
                                             "from controllers import c\n",
                      "cosim/master.py": "", "cosim/scenario.py": "S = 1\n",
                      "controllers/c.py": "import fmus.d\n", "fmus/d.py": ""})
    assert layer_violations(tmp_path) == []


def test_the_cycle_check_finds_a_module_level_cycle_only(tmp_path):
    _write(tmp_path, {"cosim/a.py": "from . import b\n", "cosim/b.py": "from .c import x\n",
                      "cosim/c.py": "from cosim.a import y\nx = 1\n",
                      "cosim/d.py": "def f():\n    from . import e\n",
                      "cosim/e.py": "from . import d\n",
                      "cosim/f.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                    "    from .g import G\n",
                      "cosim/g.py": "from .f import F\n"})
    assert import_cycles(tmp_path) == [["cosim.a", "cosim.b", "cosim.c"]]


def test_every_source_a_build_reads_ships_with_the_package():
    """An installed (not editable) package builds its FMUs, the C loop and the emulator from
    the files its wheel holds: every tracked C, header, XML and CSV file under a package folder
    must match the package data of pyproject.toml (a glob relative to its package's folder)."""
    import subprocess
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    package_data = config["tool"]["setuptools"]["package-data"]
    shipped = set()
    for package, patterns in package_data.items():
        folder = ROOT / package.replace(".", "/")
        for pattern in patterns:
            shipped |= {p.relative_to(ROOT).as_posix() for p in folder.glob(pattern)}
    tracked = subprocess.run(["git", "ls-files", "cosim", "controllers", "fmus", "hardware"],
                             capture_output=True, text=True, cwd=ROOT, check=True).stdout.split()
    sources = [t for t in tracked if t.endswith((".c", ".h", ".xml", ".csv"))]
    assert sources, "no source files found: the check would pass on nothing"
    assert [t for t in sources if t not in shipped] == []
