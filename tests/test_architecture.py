"""The layers of docs/design.md hold: no import runs up a layer, no cycles, laziness only where it is said.

The import graph is read from the code itself (grimp, the engine of import-linter), with the
imports inside functions included, so a new arrow upward, a new cycle or a new function-local
import without its reason fails here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import grimp
from importlinter import configuration
from importlinter.application.use_cases import lint_imports

import symcontrol.space  # noqa: F401 -- defines (and registers) every region type
from symcontrol.space.region import Region

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "symcontrol"

#: What may be imported inside a function (start-up laziness): the heavy or optional libraries,
#: and the modules of the library that load them (numba's kernels, the parser, the builder).
LAZY = ("numba", "scipy", "matplotlib", "distributed", "cloudpickle", "resource",
        "symcontrol.kernels", "symcontrol.lang.interval", "symcontrol.lang.expressions", "symcontrol.lang.tracing",
        "symcontrol.dynamics.jacobian", "symcontrol.abstraction.boxtests", "symcontrol.abstraction.builder",
        "symcontrol.abstraction.constructions", "symcontrol.dynamics.taylor")
#: The CLI loads the library itself lazily (``symcontrol --help`` loads none of it).
LAZY_ANYTHING = {PACKAGE / "app" / "cli.py"}


def _region_types() -> set[str]:
    """Every region type defined in the package (subclasses found, not listed)."""
    found, todo = {"Region"}, [Region]
    while todo:
        for sub in todo.pop().__subclasses__():
            if sub.__module__.startswith("symcontrol."):
                found.add(sub.__name__)
            todo.append(sub)
    return found


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path, ast.parse(path.read_text(), filename=str(path))


def test_the_import_linter_contracts_hold(capsys):
    """The layers contract and the acyclic-siblings contract of pyproject.toml."""
    configuration.configure()      # what the lint-imports command sets up before it checks
    kept = lint_imports(config_filename=str(ROOT / "pyproject.toml"), cache_dir=None, no_logo=True)
    assert kept, capsys.readouterr().out


def test_nothing_imports_the_package_face():
    graph = grimp.build_graph("symcontrol", cache_dir=None)
    assert graph.find_modules_that_directly_import("symcontrol") == set()


def test_the_graph_has_no_cycle_at_all():
    """No strongly connected component of more than one module, across packages too."""
    graph = grimp.build_graph("symcontrol", cache_dir=None)
    modules = sorted(m for m in graph.modules if m != "symcontrol")
    index, low, on_stack, stack, cycles = {}, {}, set(), [], []

    def visit(node: str) -> None:       # Tarjan's algorithm, iterative over a small graph
        work = [(node, iter(sorted(graph.find_modules_directly_imported_by(node))))]
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        while work:
            current, children = work[-1]
            for child in children:
                if child == "symcontrol" or child not in graph.modules:
                    continue
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.find_modules_directly_imported_by(child)))))
                    break
                if child in on_stack:
                    low[current] = min(low[current], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[current])
                if low[current] == index[current]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == current:
                            break
                    if len(component) > 1:
                        cycles.append(sorted(component))

    for module in modules:
        if module not in index:
            visit(module)
    assert cycles == []


def _function_local_imports(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for inner in ast.walk(node):
                if isinstance(inner, (ast.Import, ast.ImportFrom)):
                    yield inner


def _imported(node) -> list[str]:
    """The modules an import statement names (``from a import b`` names ``a.b`` if that is a module)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    return [node.module or ""]


def test_function_local_imports_are_of_heavy_or_optional_modules_only():
    """Laziness is for what is slow to load or optional: every function-local import is of one of
    LAZY (or in the CLI, which loads the library itself lazily)."""
    found = []
    for path, tree in _modules():
        if path in LAZY_ANYTHING:
            continue
        for node in _function_local_imports(tree):
            for module in _imported(node):
                if not any(module == lazy or module.startswith(lazy + ".") for lazy in LAZY) and \
                        not (module == "symcontrol.dynamics" and {a.name for a in node.names} <= {"jacobian"}):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {module}")
    assert found == []


def test_function_local_imports_are_start_up_laziness_and_say_so():
    """A function-local import is allowed only for start-up laziness (numba, scipy, matplotlib, Dask,
    or the library under the CLI's --help), with a ``# lazy: ...`` comment on its line or just above
    its block of imports; an import that dodges a cycle would also fail the contracts above."""
    unexplained = []
    for path, tree in _modules():
        lines = path.read_text().splitlines()
        for node in _function_local_imports(tree):
            line = node.lineno - 1
            while line > 0 and (lines[line - 1].strip().startswith(("import ", "from ")) or not lines[line - 1].strip()):
                line -= 1        # the top of this block of imports (blank lines between groups included)
            said = any("# lazy" in lines[k] for k in range(line, node.end_lineno)) or \
                lines[line - 1].strip().startswith("# lazy") or \
                "runs on a worker" in lines[line - 1]
            if not said:
                unexplained.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert unexplained == []


def _names(node) -> set[str]:
    kinds = node.elts if isinstance(node, ast.Tuple) else [node]
    return {k.id if isinstance(k, ast.Name) else getattr(k, "attr", "") for k in kinds}


def _type_tests(tree: ast.Module):
    """``(line, names)`` of every isinstance/issubclass call and every ``type(x) is / == C``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and \
                node.func.id in ("isinstance", "issubclass") and len(node.args) == 2:
            yield node.lineno, _names(node.args[1])
        elif isinstance(node, ast.Compare) and isinstance(node.left, ast.Call) and \
                isinstance(node.left.func, ast.Name) and node.left.func.id == "type" and \
                all(isinstance(op, (ast.Is, ast.IsNot, ast.Eq, ast.NotEq, ast.In, ast.NotIn)) for op in node.ops):
            yield node.lineno, set().union(*(_names(c) for c in node.comparators))


def test_only_the_space_layer_asks_which_region_it_has():
    """Every region answers for itself (contains, cell_truth, cells, as_boxes, record): no
    isinstance, issubclass or ``type(x) is`` on any region type outside symcontrol/space."""
    region_types = _region_types()
    assert {"Box", "BoxUnion", "Inequality", "Intersection"} <= region_types
    found = []
    for path, tree in _modules():
        if path.parent.name == "space":
            continue
        for line, named in _type_tests(tree):
            if named & region_types:
                found.append(f"{path.relative_to(ROOT)}:{line}: {sorted(named & region_types)}")
    assert found == []


def test_modules_stay_about_one_concept_long():
    """No module of the package beyond 700 lines (aim: about 600, one concept each)."""
    long = [f"{p.relative_to(ROOT)}: {n}" for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 700]
    assert long == []
