"""Import directions between the package's modules (docs/architecture.md), checked on the source with ``ast``.

Every module of ``landscape_gym/`` and of ``callbacks/`` (installed as ``landscape_gym.callbacks``) is parsed,
never imported, and placed in a layer by :data:`LAYERS`, a table of name patterns (first match wins), so new
modules fall into their layer by where they live; a module no pattern matches fails with "add it to the layer
table". The rules:

1. a module imports only modules of its own layer or of a lower one, at module level or lazily (inside a
   function); inside the core, the same holds for the ordered groups of :data:`LAYERS`;
2. the foundations (layer 0) import nothing of ``landscape_gym`` but ``landscape_gym.common.validation`` (which imports
   nothing of it), not even lazily, and at module level only the standard library and numpy;
3. the foundations and the core import no training framework or app library (:data:`FRAMEWORKS`) at module
   level; lazily only the adapters listed in :data:`LAZY_FRAMEWORK_USERS` may;
4. there is no import cycle between modules at module level;
5. ``import landscape_gym`` stays light (``tests/test_import_weight.py``).

Imports under ``if TYPE_CHECKING:`` count for the direction rules (1, 2) but not for cycles or heaviness.
"""

from __future__ import annotations

import ast
import fnmatch
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "landscape_gym"
# Folders of source and the package they are installed as (pyproject's package-dir mapping).
SOURCES: dict[str, Path] = {
    "landscape_gym": ROOT / "landscape_gym",
    "landscape_gym.callbacks": ROOT / "callbacks",
}

def folder(name: str) -> tuple[str, str]:
    """The name patterns of a subpackage: the package itself and every module in it."""
    return f"landscape_gym.{name}", f"landscape_gym.{name}.*"


# (layer number, group name, name patterns): one line per folder. Lower layers first; the first matching pattern
# wins, so specific patterns go before general ones (objectives.base before objectives). Core groups (layer 1) are
# ordered too: a group imports only groups above it in this table or itself. Keep docs/architecture.md in step.
LAYERS: list[tuple[float, str, tuple[str, ...]]] = [
    (0, "foundations", (*folder("common"), "landscape_gym.objectives.base")),  # shared helpers; the protocol
    (1.0, "core: envs and wrappers", ("landscape_gym", *folder("envs"), *folder("wrappers"))),  # __init__: the envs
    (1.1, "core: engines", folder("engines")),
    (1.2, "core: objectives", folder("objectives")),
    (1.3, "core: grid", folder("grid")),
    (1.4, "core: analysis", folder("analysis")),
    (1.5, "core: plotting", folder("plotting")),
    (1.6, "core: runs", folder("runs")),
    (1.7, "core: cmaes", folder("cmaes")),
    (1.8, "core: studies", folder("studies")),
    (2, "adapters", folder("callbacks")),
    (3, "app", folder("cli")),
]

# Training frameworks and app libraries: never imported at module level below the adapters.
FRAMEWORKS: tuple[str, ...] = (
    "stable_baselines3", "sb3_contrib", "hydra", "omegaconf", "tensorboard", "torch.utils.tensorboard", "ray",
)
# Core modules (name patterns) that adapt one of them and may import it inside functions (lazily), and which ones.
LAZY_FRAMEWORK_USERS: dict[str, tuple[str, ...]] = {
    # The SB3 policy objective and its actor reader: an SB3 actor's tensors and its VecNormalize statistics.
    "landscape_gym.objectives.policy": ("stable_baselines3", "sb3_contrib"),
    "landscape_gym.objectives.sb3_*": ("stable_baselines3", "sb3_contrib"),
    # The "ray" execution backend of the landscape grid (an optional extra).
    "landscape_gym.grid.execution": ("ray",),
    # A run's scalars read back from its event files with TensorBoard's own reader (EventAccumulator).
    "landscape_gym.runs.data": ("tensorboard",),
}
# The package __init__ is the public face (`import landscape_gym as lg`): it re-exports names of modules of every
# layer, each imported on first use (its __getattr__, driven by its `_PUBLIC` table) or for type checkers only, so
# that `import landscape_gym` loads nothing but the envs. These are the modules it may reach that way; the table
# must name exactly the modules of `_PUBLIC` (test_public_face_reexports_are_listed).
LAZY_REEXPORTS: dict[str, tuple[str, ...]] = {
    "landscape_gym": (
        "landscape_gym.analysis",
        "landscape_gym.analysis.plane_kinds",
        "landscape_gym.callbacks",
        "landscape_gym.cmaes",
        "landscape_gym.grid.planes",
        "landscape_gym.envs.factory",
        "landscape_gym.grid.landscape",
        "landscape_gym.objectives.base",
        "landscape_gym.objectives.pendulum",
        "landscape_gym.objectives.policy",
        "landscape_gym.objectives.torch_policy",
        "landscape_gym.objectives.trajectory",
        "landscape_gym.plotting",
        "landscape_gym.runs.data",
    ),
}
# The one foundation module the others may import: the argument checks (it imports nothing of the project itself).
VALIDATION = "landscape_gym.common.validation"
# What the foundations may import at module level besides the standard library.
FOUNDATION_THIRD_PARTY: tuple[str, ...] = ("numpy",)

# -- reading the source ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Import:
    """One import statement's target as seen in a module."""

    module: str
    """The importing module."""
    target: str
    """The imported module (the most specific module of the project it names, or the external name)."""
    line: int
    lazy: bool
    """Inside a function or lambda (runs when called, not at import time)."""
    type_only: bool
    """Under ``if TYPE_CHECKING:`` (never runs)."""

    def where(self) -> str:
        kind = "type-only" if self.type_only else ("lazily" if self.lazy else "at module level")
        return f"{self.module} (line {self.line}) imports {self.target} {kind}"


def module_files() -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file of the package folders."""
    out: dict[str, Path] = {}
    for package, folder in SOURCES.items():
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder).with_suffix("")
            parts = list(rel.parts)
            if any(not p.isidentifier() for p in parts):
                continue
            if parts[-1] == "__init__":
                parts = parts[:-1]
            name = ".".join([package, *parts])
            if package == "landscape_gym" and name.startswith("landscape_gym.callbacks"):
                continue  # the installed name belongs to the top-level callbacks/ folder
            out[name] = path
    return out


def _is_package(name: str, files: dict[str, Path]) -> bool:
    return files[name].name == "__init__.py"


def _resolve_relative(module: str, level: int, name: str | None, files: dict[str, Path]) -> str:
    base = module if _is_package(module, files) else module.rpartition(".")[0]
    for _ in range(level - 1):
        base = base.rpartition(".")[0]
    return f"{base}.{name}" if name else base


def _project_target(name: str, files: dict[str, Path]) -> str:
    """The most specific module of the project that ``name`` (a dotted import path) names."""
    while name and name not in files:
        name = name.rpartition(".")[0]
    return name


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(module: str, files: dict[str, Path]) -> list[Import]:
    """Every import of ``module``: project modules resolved to the most specific module, externals by name."""
    tree = ast.parse(files[module].read_text(encoding="utf-8"), filename=str(files[module]))
    found: list[Import] = []

    def add(target: str, line: int, lazy: bool, type_only: bool) -> None:
        if target == PACKAGE or target.startswith(PACKAGE + "."):
            target = _project_target(target, files) or target
        found.append(Import(module, target, line, lazy, type_only))

    def visit(node: ast.AST, lazy: bool, type_only: bool) -> None:
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno, lazy, type_only)
        elif isinstance(node, ast.ImportFrom):
            base = (_resolve_relative(module, node.level, node.module, files) if node.level
                    else (node.module or ""))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                # `from pkg import submodule` imports the submodule; `from module import name` the module.
                add(full if full in files else base, node.lineno, lazy, type_only)
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                   or (isinstance(node.func, ast.Name) and node.func.id in ("import_module", "__import__")))):
            add(node.args[0].value, node.lineno, lazy, type_only)
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.body:
                visit(child, lazy, True)
            for child in node.orelse:
                visit(child, lazy, type_only)
            return
        inner = lazy or isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
        for child in ast.iter_child_nodes(node):
            visit(child, inner, type_only)

    visit(tree, False, False)
    return found


def layer_of(module: str) -> tuple[float, str] | None:
    for number, group, patterns in LAYERS:
        if any(fnmatch.fnmatchcase(module, p) for p in patterns):
            return number, group
    return None


def _external_root_matches(target: str, names: tuple[str, ...]) -> str | None:
    for name in names:
        if target == name or target.startswith(name + "."):
            return name
    return None


def _stdlib(target: str) -> bool:
    return target.split(".")[0] in sys.stdlib_module_names or target == "__future__"


# -- the graph, once per session ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def graph() -> tuple[dict[str, Path], dict[str, list[Import]]]:
    files = module_files()
    return files, {m: imports_of(m, files) for m in files}


def _project(imp: Import, files: dict[str, Path]) -> bool:
    return imp.target in files


def _layer_text(module: str) -> str:
    number, group = layer_of(module) or (None, "?")
    return f"layer {number:g} ({group})" if number is not None else "no layer"


# -- the rules ---------------------------------------------------------------------------------------------
def test_every_module_has_a_layer(graph):
    files, _ = graph
    unknown = sorted(m for m in files if layer_of(m) is None)
    assert not unknown, (
        "modules in no layer: " + ", ".join(f"{m} ({files[m].relative_to(ROOT)})" for m in unknown)
        + " -- add it to the layer table LAYERS in tests/test_layering.py (and to docs/architecture.md)"
    )


def test_imports_point_down(graph):
    files, imports = graph
    problems = []
    for module, found in imports.items():
        own = layer_of(module)
        if own is None:
            continue
        for imp in found:
            if not _project(imp, files) or imp.target == module:
                continue
            if (imp.lazy or imp.type_only) and imp.target in LAZY_REEXPORTS.get(module, ()):
                continue  # a re-export of the public face, imported on first use or for type checkers
            other = layer_of(imp.target)
            if other is None:
                continue  # reported by test_every_module_has_a_layer
            if other[0] > own[0]:
                problems.append(f"{imp.where()}: {_layer_text(module)} may not import {_layer_text(imp.target)} "
                                "(rule 1: imports point to the same or a lower layer, lazily too)")
    assert not problems, "\n".join(problems)


def test_foundations_import_nothing_of_the_project(graph):
    files, imports = graph
    problems = []
    for module, found in imports.items():
        if (layer_of(module) or (None,))[0] != 0:
            continue
        for imp in found:
            if module != VALIDATION and imp.target == VALIDATION:
                continue  # the one set of argument checks, itself importing nothing of the project
            if imp.target == PACKAGE or imp.target.startswith(PACKAGE + "."):
                problems.append(f"{imp.where()}: a foundation module imports nothing of landscape_gym (but "
                                f"{VALIDATION}), not even lazily (rule 2)")
            elif (not imp.lazy and not imp.type_only and not _stdlib(imp.target)
                  and _external_root_matches(imp.target, FOUNDATION_THIRD_PARTY) is None):
                problems.append(f"{imp.where()}: a foundation module imports only the standard library and "
                                f"{FOUNDATION_THIRD_PARTY} at module level (rule 2)")
    assert not problems, "\n".join(problems)


def lazy_frameworks_allowed(module: str) -> set[str]:
    return {f for pattern, names in LAZY_FRAMEWORK_USERS.items() if fnmatch.fnmatchcase(module, pattern)
            for f in names}


def test_no_framework_below_the_adapters(graph):
    files, imports = graph
    problems = []
    for module, found in imports.items():
        own = layer_of(module)
        if own is None or own[0] >= 2:
            continue
        for imp in found:
            framework = _external_root_matches(imp.target, FRAMEWORKS)
            if framework is None or imp.type_only:
                continue
            if not imp.lazy:
                problems.append(f"{imp.where()}: {_layer_text(module)} may not import the framework {framework} "
                                "at module level (rule 3: import it inside the function that adapts it)")
            elif framework not in lazy_frameworks_allowed(module):
                problems.append(f"{imp.where()}: {module} is not a listed adapter of {framework} (rule 3)")
    allowed = "; ".join(f"{m}: {', '.join(v)}" for m, v in LAZY_FRAMEWORK_USERS.items())
    assert not problems, "\n".join(problems) + (
        f"\nOnly these core modules may import a framework lazily: {allowed}. Move the code into one of them or "
        "into an adapter (callbacks/), or add the module to LAZY_FRAMEWORK_USERS with a reason (and to "
        "docs/architecture.md)")


def module_level_cycles(files: dict[str, Path], imports: dict[str, list[Import]]) -> list[list[str]]:
    """Strongly connected components (more than one module, or a self-import) of the module-level graph."""
    edges = {m: sorted({i.target for i in imports[m] if not i.lazy and not i.type_only and i.target in files
                        and i.target != m}) for m in files}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = [0]

    def strongconnect(v: str) -> None:  # Tarjan; the graph has well under 1000 nodes
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(sorted(comp))

    for v in sorted(files):
        if v not in index:
            strongconnect(v)
    return components


def test_no_module_level_import_cycles(graph):
    files, imports = graph
    cycles = module_level_cycles(files, imports)
    lines = []
    for comp in cycles:
        members = set(comp)
        edges = [i.where() for m in comp for i in imports[m]
                 if i.target in members and i.target != m and not i.lazy and not i.type_only]
        lines.append(f"cycle between {comp} (rule 4: no module-level import cycles):\n  " + "\n  ".join(edges))
    assert not cycles, "\n".join(lines)


# -- the checker itself -------------------------------------------------------------------------------------
def test_the_checker_sees_what_it_should(tmp_path, monkeypatch):
    pkg = tmp_path / "landscape_gym"
    (pkg / "objectives").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "objectives" / "__init__.py").write_text("")
    (pkg / "objectives" / "base.py").write_text("import numpy as np\n")
    (pkg / "validation.py").write_text("def f():\n    from landscape_gym import directions\n")
    (pkg / "directions.py").write_text(
        "from typing import TYPE_CHECKING\nfrom .objectives import base\nimport stable_baselines3\n"
        "if TYPE_CHECKING:\n    from landscape_gym import app\n"
        "def g():\n    import importlib\n    importlib.import_module('landscape_gym.app')\n"
    )
    (pkg / "app.py").write_text("import landscape_gym.directions as d\nfrom landscape_gym.objectives.base import x\n")
    monkeypatch.setitem(SOURCES, "landscape_gym", pkg)
    monkeypatch.setitem(SOURCES, "landscape_gym.callbacks", tmp_path / "nothing")
    files = module_files()
    assert set(files) == {"landscape_gym", "landscape_gym.objectives", "landscape_gym.objectives.base",
                          "landscape_gym.validation", "landscape_gym.directions", "landscape_gym.app"}
    seen = {(i.target, i.lazy, i.type_only) for i in imports_of("landscape_gym.directions", files)}
    assert ("landscape_gym.objectives.base", False, False) in seen
    assert ("stable_baselines3", False, False) in seen
    assert ("landscape_gym.app", False, True) in seen
    assert ("landscape_gym.app", True, False) in seen
    assert [(i.target, i.lazy) for i in imports_of("landscape_gym.validation", files)] == [
        ("landscape_gym.directions", True)]
    assert {i.target for i in imports_of("landscape_gym.app", files)} == {
        "landscape_gym.directions", "landscape_gym.objectives.base"}
    (pkg / "directions.py").write_text("import landscape_gym.app\n")
    (pkg / "app.py").write_text("import landscape_gym.directions\n")
    assert module_level_cycles(files, {m: imports_of(m, files) for m in files}) == [
        ["landscape_gym.app", "landscape_gym.directions"]]


def test_public_face_reexports_are_listed():
    """The face's `_PUBLIC` table (name -> module, read from the source) reaches exactly LAZY_REEXPORTS's modules."""
    tree = ast.parse((SOURCES["landscape_gym"] / "__init__.py").read_text())
    (table,) = [node.value for node in tree.body if isinstance(node, ast.AnnAssign)
                and isinstance(node.target, ast.Name) and node.target.id == "_PUBLIC"]
    modules = set(ast.literal_eval(table).values())
    assert modules == set(LAZY_REEXPORTS["landscape_gym"])
