"""The house: the pipeline's stages import one way, no import cycle, no module over 500 lines, no function over 80.

Imports are read with :mod:`ast` from every module of ``ntgdsl/`` and ``cli/``: at module level, inside
functions and methods (a lazy import still ties two modules together) and under ``if TYPE_CHECKING:`` (a type
that only a checker sees is still a dependency). ``from a.b import c`` counts as importing ``a.b.c`` when that is
a module, else ``a.b``; importing ``a.b.c`` also runs the packages ``a`` and ``a.b`` (their ``__init__``), so it
counts as importing them too, unless the importer lies inside them (a package is always set up before its
modules).

``python tests/test_layering.py`` prints the stages, the sizes over the limits and the cycles.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("ntgdsl", "cli")
MAX_LINES = 500
MAX_FUNCTION_LINES = 80
MAX_TOP_ENTRIES = 16

STAGES: tuple[tuple[str, ...], ...] = (
    ("ntgdsl.errors",),
    ("ntgdsl.batch",),
    ("ntgdsl.sqp",),
    ("ntgdsl.mission",),
    ("ntgdsl.temporal",),
    ("ntgdsl.transcription",),
    ("ntgdsl.solution",),
    ("ntgdsl.verify",),
    ("ntgdsl.distributed",),
    ("ntgdsl.solve",),
    ("ntgdsl.replanning",),
    ("ntgdsl.model",),
    ("ntgdsl.io",),
    ("ntgdsl.plot",),
    ("ntgdsl.report",),
    ("ntgdsl", "cli"),
)
"""The pipeline, from the bottom up: a module may import its own stage's modules and earlier stages' only.

Two stages know nothing of missions and sit at the bottom: ``ntgdsl.batch`` (running tasks in processes or on a
cluster), which distributed planning and the reports both use, and ``ntgdsl.sqp`` (the trust-region SQP on its
small problem interface, and the QP backends), which a mission's transcription states its NLP for. The package's
face (``ntgdsl/__init__.py``) and the command line sit on top."""


def module_files() -> dict[str, Path]:
    """Module name -> file, for every module of :data:`PACKAGES`."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            parts = list(path.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement: at module level, in functions and classes, under ``TYPE_CHECKING`` too."""
    return [node for node in ast.walk(tree) if isinstance(node, (ast.Import, ast.ImportFrom))]


def _resolve(name: str, modules: set[str]) -> str | None:
    """The longest prefix of a dotted name that is a project module."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        candidate = ".".join(parts[:k])
        if candidate in modules:
            return candidate
    return None


def _with_packages(target: str, importer: str, modules: set[str]) -> set[str]:
    """``target`` and the packages that importing it runs, less those that contain ``importer``."""
    parts = target.split(".")
    out = {target}
    for k in range(1, len(parts)):
        pkg = ".".join(parts[:k])
        if pkg in modules and not (importer == pkg or importer.startswith(pkg + ".")):
            out.add(pkg)
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (anywhere in its code), with the packages that runs."""
    files = module_files()
    modules = set(files)
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(up + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for t in targets:
                r = _resolve(t, modules)
                if r is not None:
                    graph[mod] |= _with_packages(r, mod, modules) - {mod}
    return graph


def line_counts() -> dict[str, int]:
    """Module -> number of lines."""
    return {m: len(p.read_text(encoding="utf-8").splitlines()) for m, p in module_files().items()}


def long_functions(limit: int = MAX_FUNCTION_LINES) -> dict[str, int]:
    """``module:function`` -> its lines (decorators, docstring and body), for every function over ``limit``."""
    out = {}
    for mod, path in module_files().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                first = min([node.lineno] + [d.lineno for d in node.decorator_list])
                n = (node.end_lineno or node.lineno) - first + 1
                if n > limit:
                    out[f"{mod}:{node.name} (line {node.lineno})"] = n
    return out


def stage_of(module: str) -> int:
    """The index in :data:`STAGES` of the stage a module belongs to (the longest matching prefix)."""
    best, where = -1, -1
    for i, stage in enumerate(STAGES):
        for prefix in stage:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, where = len(prefix), i
    return where


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """Strongly connected components with more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[frozenset[str]] = []
    counter = [0]

    def connect(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return out


def _cycle_text(comp: frozenset[str], graph: dict[str, set[str]]) -> str:
    edges = sorted(f"{a} -> {b}" for a in comp for b in graph[a] if b in comp)
    return "{" + ", ".join(sorted(comp)) + "}: " + "; ".join(edges)


def backward_imports(graph: dict[str, set[str]]) -> list[str]:
    """``a -> b`` for every import of a later stage's module ``b`` by ``a``."""
    return sorted(f"{a} -> {b}" for a in graph for b in graph[a] if stage_of(b) > stage_of(a))


# --------------------------------------------------------------------------- tests


@pytest.mark.slow
def test_the_scan_sees_lazy_and_type_checking_imports_and_the_packages_they_run():
    """A function-level import, one under TYPE_CHECKING and the packages an import runs are all edges."""
    tree = ast.parse("def f():\n    import a.b\nif TYPE_CHECKING:\n    from c import d\n")
    assert {n.lineno for n in _imports(tree)} == {2, 4}
    modules = {"ntgdsl", "ntgdsl.x", "ntgdsl.x.y", "ntgdsl.z"}
    assert _with_packages("ntgdsl.x.y", "ntgdsl.z", modules) == {"ntgdsl.x", "ntgdsl.x.y"}
    assert _with_packages("ntgdsl.x.y", "cli.main", modules) == {"ntgdsl", "ntgdsl.x", "ntgdsl.x.y"}
    assert _with_packages("ntgdsl.x.y", "ntgdsl.x.w", modules) == {"ntgdsl.x.y"}
    graph = import_graph()
    assert "ntgdsl.errors" in graph["ntgdsl.mission.checks"]
    assert {"ntgdsl", "cli.main", "cli.compare"} <= set(graph)


def test_every_module_has_a_stage():
    """Every module of ntgdsl/ and cli/ belongs to one stage of the pipeline."""
    assert not [m for m in module_files() if stage_of(m) < 0]


@pytest.mark.slow
def test_stages_import_only_earlier_stages():
    """No module imports a module of a later stage of the pipeline (mission -> ... -> report -> cli)."""
    bad = backward_imports(import_graph())
    assert not bad, "imports against the pipeline:\n" + "\n".join(bad)


@pytest.mark.slow
def test_no_import_cycle():
    """No import cycle among the project's modules, counting lazy and TYPE_CHECKING imports and packages run."""
    graph = import_graph()
    found = cycles(graph)
    assert not found, "import cycles (strongly connected components):\n" + "\n".join(
        _cycle_text(c, graph) for c in found
    )


def test_no_module_over_500_lines():
    """Every module of ntgdsl/ and cli/ has at most 500 lines."""
    over = {m: n for m, n in line_counts().items() if n > MAX_LINES}
    assert not over, f"modules over {MAX_LINES} lines (split them by concept): {over}"


@pytest.mark.slow
def test_no_function_over_80_lines():
    """Every function of ntgdsl/ and cli/ has at most 80 lines, docstring included."""
    over = long_functions()
    assert not over, f"functions over {MAX_FUNCTION_LINES} lines: {over}"


def test_the_top_of_the_package_is_short():
    """The top of ntgdsl/ holds at most 16 modules and subpackages (``__init__.py`` and ``py.typed`` aside)."""
    top = [
        p.name
        for p in (REPO / "ntgdsl").iterdir()
        if (p.suffix == ".py" and p.name != "__init__.py") or (p / "__init__.py").exists()
    ]
    assert len(top) <= MAX_TOP_ENTRIES, sorted(top)


@pytest.mark.slow
def test_terms_do_not_import_models_and_models_do_not_import_terms():
    """Constraint terms and dynamics models are apart: models declare their bounds as data, the terms' package
    (:func:`ntgdsl.transcription.terms.build_terms`) reads them."""
    graph = import_graph()
    models = {m for m in graph if m.startswith("ntgdsl.transcription.dynamics")}
    terms = {m for m in graph if m.startswith("ntgdsl.transcription.terms")}
    assert not {m: graph[m] & terms for m in models if graph[m] & terms}


@pytest.mark.slow
def test_the_sqp_needs_no_mission():
    """The SQP loop, its QP model and its backends reach nothing of the mission or its transcription: they work
    on the small problem interface of :mod:`ntgdsl.sqp.problem`."""
    graph = import_graph()
    reached, todo = set(), [m for m in graph if m.startswith("ntgdsl.sqp")]
    while todo:
        for m in graph[todo.pop()] - reached:
            reached.add(m)
            todo.append(m)
    assert not {m for m in reached if m.startswith(("ntgdsl.mission", "ntgdsl.transcription", "ntgdsl.temporal"))}


if __name__ == "__main__":
    g = import_graph()
    n = line_counts()
    for i, stage in enumerate(STAGES):
        print(f"stage {i}: {', '.join(stage)}")
    print(f"modules over {MAX_LINES} lines:")
    for m, k in sorted(n.items(), key=lambda x: -x[1]):
        if k > MAX_LINES:
            print(f"  {m}: {k}")
    print(f"functions over {MAX_FUNCTION_LINES} lines:")
    for f, k in sorted(long_functions().items(), key=lambda x: -x[1]):
        print(f"  {f}: {k}")
    print("imports against the pipeline:")
    for line in backward_imports(g):
        print("  " + line)
    print("import cycles:")
    for c in cycles(g):
        print("  " + _cycle_text(c, g))
    if "-v" in sys.argv:
        for m in sorted(g):
            print(f"{m} ({n[m]} lines) -> {', '.join(sorted(g[m]))}")
