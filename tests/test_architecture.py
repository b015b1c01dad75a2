"""The import graph of mrafsc: no cycles, and no module importing a layer above its own.

Every ``.py`` file under ``src/mrafsc`` is parsed with :mod:`ast` (nothing is imported). An
edge A -> B is an import of mrafsc module B anywhere in A: at module level, inside functions
or classes, ``import mrafsc.x``, ``from .x import name``, ``from .. import x`` (an edge to the
submodule x when x is a module, else to the package whose name it is) and
``importlib.import_module("mrafsc.x")`` with a literal name. Relative imports are resolved
against the importing module (a package's ``__init__`` is the package itself). Importing
``a.b.c`` is an edge to ``a.b.c`` only, not to its parent packages: a package re-exporting
its submodules is no cycle.

Layers, lowest first. A module may import modules of its own layer or of lower layers:

0. foundation: the package root ``mrafsc`` (``__version__``), ``errors``, ``_validation``, ``specs``
   (the declared parameter specs), ``samples`` (the values the layers hand each other), ``_jit``,
   ``io``, ``metrics``, ``interrupts`` (Ctrl-C and SIGTERM), ``locks`` (an output folder held by one
   command);
1. equations: ``fuzzy``, ``reference``, ``adaptation``, ``theory`` (and ``theory._cli``, the
   argparse layer of ``mrafsc certify``, which needs nothing but the theory);
2. components: ``plants``, ``controllers``, ``trajectories``, ``feasibility``, ``faults``;
3. the sampled-data loop: ``simulation`` (both engines, the Python and the compiled one);
4. scenarios: ``config`` (builds a Scenario from TOML and runs it with the loop);
5. the runtime: ``runtime`` (a scenario on a robot: hardware protocol, safety, real-time loop);
6. presentation: ``viz``;
7. studies: ``experiments``, ``sweep``, ``tune``, ``cluster`` (the Dask cluster they run on);
8. the command line: ``cli``.

The development tools of ``tools/`` (the fuzzer, the model-file generators) are not in the package.

A layer entry names a top-level module or package; a package's submodules share its layer.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "mrafsc"

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "foundation",
        (PACKAGE, "errors", "_validation", "specs", "samples", "_jit", "io", "metrics", "interrupts", "locks"),
    ),
    ("equations", ("fuzzy", "reference", "adaptation", "theory")),
    ("components", ("plants", "controllers", "trajectories", "feasibility", "faults")),
    ("simulation", ("simulation",)),
    ("scenarios", ("config",)),
    ("runtime", ("runtime",)),
    ("presentation", ("viz",)),
    ("studies", ("experiments", "sweep", "tune", "cluster")),
    ("command line", ("cli",)),
)

Graph = dict[str, set[str]]


# --------------------------------------------------------------------------------------
# the checker
# --------------------------------------------------------------------------------------


def discover(src: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """Module name -> (file, is a package ``__init__``) for every ``.py`` file of ``src/package``."""
    out: dict[str, tuple[Path, bool]] = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts.pop()
        out[".".join(parts)] = (path, is_pkg)
    return out


def _resolve_relative(module: str | None, level: int, importer: str, is_pkg: bool) -> str:
    """The absolute name of ``from <level dots><module> import ...`` written in ``importer``."""
    if level == 0:
        return module or ""
    base = importer.split(".") if is_pkg else importer.split(".")[:-1]
    if level - 1 > len(base) - 1:
        raise ValueError(f"{importer}: relative import beyond the top-level package (level {level}).")
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, module] if module else base)


def _inside(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def _known(name: str, modules: Mapping[str, object]) -> str:
    """``name`` if it is a module, else its longest prefix that is one (``mrafsc.io.x`` -> ``mrafsc.io``)."""
    parts = name.split(".")
    while parts and ".".join(parts) not in modules:
        parts.pop()
    return ".".join(parts)


def imports_of(tree: ast.AST, importer: str, is_pkg: bool, modules: Mapping[str, object], package: str) -> set[str]:
    """Every module of ``package`` that ``tree`` (the source of ``importer``) imports, at any depth."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if _inside(alias.name, package):
                    out.add(_known(alias.name, modules))
        elif isinstance(node, ast.ImportFrom):
            base = _resolve_relative(node.module, node.level, importer, is_pkg)
            if not _inside(base, package):
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                out.add(sub if sub in modules else _known(base, modules))
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute | ast.Name)
            and (node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and _inside(node.args[0].value, package)
        ):
            out.add(_known(node.args[0].value, modules))
    out.discard("")
    return out


def import_graph(src: Path, package: str) -> Graph:
    """Module -> the modules of ``package`` it imports (a module importing itself has a self-edge)."""
    modules = discover(src, package)
    graph: Graph = {}
    for name, (path, is_pkg) in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        graph[name] = imports_of(tree, name, is_pkg, modules, package)
    return graph


def without(graph: Graph, edges: Iterable[tuple[str, str]]) -> Graph:
    drop = set(edges)
    return {a: {b for b in targets if (a, b) not in drop} for a, targets in graph.items()}


def restricted(graph: Graph, nodes: Iterable[str]) -> Graph:
    keep = set(nodes)
    return {a: targets & keep for a, targets in graph.items() if a in keep}


def strongly_connected_components(graph: Graph) -> list[list[str]]:
    """Tarjan's algorithm, iterative; each component sorted, components in discovery order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        comp.append(top)
                        if top == node:
                            break
                    out.append(sorted(comp))
    return out


def cycles(graph: Graph) -> list[list[str]]:
    """The import cycles: components of more than one module, and modules importing themselves."""
    return [c for c in strongly_connected_components(graph) if len(c) > 1 or c[0] in graph.get(c[0], ())]


def describe_cycle(component: list[str], graph: Graph) -> str:
    """``a -> b -> a`` through the component's edges (one closed walk), for the failure message."""
    members = set(component)
    start = component[0]
    if start in graph.get(start, ()):
        return f"{start} -> {start}"
    # shortest path back to start, breadth first inside the component
    prev: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for node in frontier:
            for child in sorted(graph.get(node, ()) & members):
                if child == start:
                    path = [start]
                    while node != start:
                        path.append(node)
                        node = prev[node]
                    return " -> ".join([start, *reversed(path[1:]), start])
                if child not in prev:
                    prev[child] = node
                    nxt.append(child)
        frontier = nxt
    return " <-> ".join(component)  # pragma: no cover - a component always has a closed walk


def layer_of(module: str, package: str = PACKAGE) -> int | None:
    """Index in LAYERS of ``module`` (by its top-level name under ``package``), None if unassigned."""
    top = package if module == package else module.split(".")[1]
    for i, (_, names) in enumerate(LAYERS):
        if top in names:
            return i
    return None


def layer_violations(graph: Graph) -> list[str]:
    """``importer (layer) -> imported (higher layer)`` for every import against the layering."""
    out = []
    for a in sorted(graph):
        for b in sorted(graph[a]):
            la, lb = layer_of(a), layer_of(b)
            if la is not None and lb is not None and lb > la:
                out.append(f"{a} ({LAYERS[la][0]}) imports {b} ({LAYERS[lb][0]})")
    return out


def _cycle_report(graph: Graph) -> str:
    """Each cycle's modules, and one closed walk through them."""
    return "; ".join(f"{{{', '.join(c)}}} (e.g. {describe_cycle(c, graph)})" for c in cycles(graph))


# --------------------------------------------------------------------------------------
# the tree
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def graph() -> Graph:
    return import_graph(SRC, PACKAGE)


def test_the_graph_sees_known_edges(graph):
    """Edges of each kind the parser resolves, read off the source by hand (the synthetic packages
    below cover the rest: importlib, ``..`` in subpackages, self-imports)."""
    assert "mrafsc._validation" in graph["mrafsc.fuzzy"]  # from ._validation import ... (module level)
    assert "mrafsc.experiments.runner" in graph["mrafsc.cli"]  # from .experiments.runner import (in a function)
    assert "mrafsc.theory._cli" in graph["mrafsc.cli"]  # from .theory import _cli (a submodule)
    assert PACKAGE in graph["mrafsc.cli"]  # from . import __version__ (a name of the package root)
    assert "mrafsc.theory.kyp" in graph["mrafsc.theory"]  # a package __init__: "." is the package itself
    assert "mrafsc.plants.puma560" in graph["mrafsc.plants"]  # from . import puma560, rigid_body
    assert graph["mrafsc._validation"] == {"mrafsc.errors"}  # from .errors import InputError, InputTypeError
    assert graph["mrafsc.errors"] == set()


def test_every_module_has_a_layer(graph):
    names = [n for _, layer in LAYERS for n in layer]
    assert len(names) == len(set(names)), "a name is in two layers"
    unassigned = sorted(m for m in graph if layer_of(m) is None)
    assert not unassigned, f"modules in no layer of LAYERS (add them): {unassigned}"


def test_no_import_cycles(graph):
    found = cycles(graph)
    assert not found, f"import cycles: {_cycle_report(graph)}"


def test_no_import_against_the_layering(graph):
    bad = layer_violations(graph)
    assert not bad, "imports of a higher layer:\n" + "\n".join(bad)


# --------------------------------------------------------------------------------------
# the checker on synthetic packages
# --------------------------------------------------------------------------------------


def _package(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / "fakepkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


def test_checker_finds_a_cycle_through_a_function_level_import(tmp_path):
    src = _package(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "from .b import g\n\ndef f():\n    return g()\n",
            "b.py": "def g():\n    from . import c\n    return c.h()\n",
            "c.py": "import fakepkg.a\n\ndef h():\n    return 1\n",
            "d.py": "from .a import f\n",  # imports into the cycle, is not part of it
        },
    )
    g = import_graph(src, "fakepkg")
    assert g["fakepkg.a"] == {"fakepkg.b"}
    assert g["fakepkg.b"] == {"fakepkg.c"}  # from . import c: the submodule, not the package
    assert g["fakepkg.c"] == {"fakepkg.a"}
    assert cycles(g) == [["fakepkg.a", "fakepkg.b", "fakepkg.c"]]
    assert describe_cycle(cycles(g)[0], g) == "fakepkg.a -> fakepkg.b -> fakepkg.c -> fakepkg.a"
    assert cycles(without(g, {("fakepkg.c", "fakepkg.a")})) == []


def test_checker_relative_imports_in_subpackages_and_self_imports(tmp_path):
    src = _package(
        tmp_path,
        {
            "__init__.py": "VERSION = 1\n",
            "sub/__init__.py": "from . import x\nfrom .y import Y\n",
            "sub/x.py": "from .. import VERSION\nfrom ..sub import y\n",
            "sub/y.py": "from .y import Y as _Y\nY = 1\n",
            "top.py": "from .sub.x import VERSION\nimport importlib\nm = importlib.import_module('fakepkg.sub')\n",
        },
    )
    g = import_graph(src, "fakepkg")
    assert g["fakepkg.sub"] == {"fakepkg.sub.x", "fakepkg.sub.y"}
    assert g["fakepkg.sub.x"] == {"fakepkg", "fakepkg.sub.y"}
    assert g["fakepkg.top"] == {"fakepkg.sub.x", "fakepkg.sub"}
    assert cycles(g) == [["fakepkg.sub.y"]]  # the self-import, and nothing else
    assert describe_cycle(["fakepkg.sub.y"], g) == "fakepkg.sub.y -> fakepkg.sub.y"


def test_checker_reports_a_cycle_between_two_modules_by_name(tmp_path):
    src = _package(
        tmp_path,
        {"__init__.py": "", "p.py": "from .q import b\na = 1\n", "q.py": "b = 2\n\ndef f():\n    from .p import a\n"},
    )
    g = import_graph(src, "fakepkg")
    with pytest.raises(
        AssertionError, match=r"\{fakepkg\.p, fakepkg\.q\} \(e\.g\. fakepkg\.p -> fakepkg\.q -> fakepkg\.p\)"
    ):
        assert not cycles(g), f"import cycles: {_cycle_report(g)}"


def test_layering_catches_an_upward_import():
    g = {"mrafsc.fuzzy": {"mrafsc._validation", "mrafsc.simulation"}, "mrafsc.cli": {"mrafsc.fuzzy"}}
    assert layer_violations(g) == ["mrafsc.fuzzy (equations) imports mrafsc.simulation (simulation)"]
    assert layer_of("mrafsc") == 0 and layer_of("mrafsc.theory.kyp") == layer_of("mrafsc.theory") == 1
    assert layer_of("mrafsc.nonexistent") is None
