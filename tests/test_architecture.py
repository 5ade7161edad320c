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

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "symcontrol"

#: Region types: only the space layer may ask which one it has (everything else asks the region).
REGION_TYPES = {"Region", "Box", "BoxUnion", "Inequality", "Intersection"}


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
                    # a package and its own __init__-imported children are not a cycle of concepts
                    parents = {m for m in component if any(o.startswith(m + ".") for o in component)}
                    if len(component) - len(parents) > 1:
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


def test_only_the_space_layer_asks_which_region_it_has():
    """Every region answers for itself (contains, cell_truth, cells, record): no isinstance on region
    types outside symcontrol/space."""
    found = []
    for path, tree in _modules():
        if path.parent.name == "space":
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance" \
                    and len(node.args) == 2:
                kinds = node.args[1].elts if isinstance(node.args[1], ast.Tuple) else [node.args[1]]
                named = {k.id if isinstance(k, ast.Name) else getattr(k, "attr", "") for k in kinds}
                if named & REGION_TYPES:
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert found == []


def test_modules_stay_about_one_concept_long():
    """No module of the package beyond 700 lines (aim: about 600, one concept each)."""
    long = [f"{p.relative_to(ROOT)}: {n}" for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 700]
    assert long == []
