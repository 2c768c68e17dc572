"""The import direction derivation <- capsule <- ocp <- reports, with no cycles."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["derivation", "capsule", "ocp", "reports"]


def imported_top_level_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("layer", LAYERS)
def test_layer_imports_only_lower_layers(layer: str) -> None:
    forbidden = set(LAYERS[LAYERS.index(layer) + 1 :])
    offenders = {}
    for path in sorted((ROOT / layer).rglob("*.py")):
        bad = imported_top_level_packages(path) & forbidden
        if bad:
            offenders[str(path.relative_to(ROOT))] = sorted(bad)
    assert not offenders, f"{layer} imports layers above it: {offenders}"


def test_every_layer_is_a_package() -> None:
    for layer in LAYERS:
        assert (ROOT / layer / "__init__.py").is_file()


@pytest.mark.slow
def test_every_legend_names_its_location() -> None:
    """Matplotlib warns when a default-placed legend takes over a second of wall time to
    place; with warnings as errors, a figure would then fail only on a loaded machine.
    A legend given ``loc`` (even ``"best"``) is placed the same way and never warns."""
    offenders = []
    for layer in ("capsule", "ocp", "reports", "benchmarks", "examples"):
        for path in sorted((ROOT / layer).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                called = getattr(node, "func", None)
                if (
                    isinstance(node, ast.Call)
                    and isinstance(called, ast.Attribute)
                    and called.attr == "legend"
                    and not any(keyword.arg == "loc" for keyword in node.keywords)
                    and len(node.args) < 3
                ):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


# -- no import cycles among the modules, function-level imports included ------------------
def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _module_imports(path: Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports anywhere in its body (any depth, lazily too).

    ``from a.b import c`` imports ``a.b.c`` when that is a module, else ``a.b`` (a name
    defined there); ``import a.b.c`` imports ``a.b.c``. A package's ``__init__`` that
    Python runs on the way to a submodule is not counted, nor are imports under ``if
    TYPE_CHECKING:`` (annotations only) or strings naming modules (lazy export tables,
    imports only once loaded, by the module they name).
    """
    own = _module_name(path)
    package = own if path.name == "__init__.py" else own.rpartition(".")[0]
    found: set[str] = set()
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    # Imports for annotations only (``if TYPE_CHECKING:``) never run.
    typing_only = {
        id(inner)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for statement in node.body
        for inner in ast.walk(statement)
    }
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            submodules = {f"{module}.{alias.name}" for alias in node.names}
            found.update(submodules)
            if not submodules <= modules:  # names of the module itself, not only submodules
                found.add(module)
    return {name for name in found if name in modules and name != own}


def import_graph() -> dict[str, set[str]]:
    paths = [p for layer in LAYERS for p in sorted((ROOT / layer).rglob("*.py"))]
    modules = {_module_name(p) for p in paths}
    return {_module_name(p): _module_imports(p, modules) for p in paths}


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph.get(node, ())):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(components)


def test_the_cycle_finder_finds_a_cycle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(graph) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles_function_level_imports_included() -> None:
    """No module of ``derivation``, ``capsule``, ``ocp`` or ``reports`` imports, through any
    chain of imports (lazy ones inside functions included), a module that imports it."""
    cycles = import_cycles(import_graph())
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


@pytest.mark.slow
def test_capsule_ocp_quick_does_not_import_sympy(tmp_path: Path) -> None:
    """``capsule ocp --quick`` runs on the generated numpy and CasADi code: SymPy (the
    derivation's symbolic engine) is never imported, not even lazily."""
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from capsule.cli import main\n"
        # One mode sequence: the same modules as the whole quick search, in half the time.
        "code = main(['ocp', '--quick', '--modes', '+0-', '--workers', '1', '--json', '--quiet'])\n"
        "assert code == 0, code\n"
        "print('SYMPY', any(n == 'sympy' or n.startswith('sympy.') for n in sys.modules))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "SYMPY False"
