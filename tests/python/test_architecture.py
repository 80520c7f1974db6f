"""The package's structure, read from its source with the standard library: its modules
import one another without a cycle, no module takes a private name from another, and
``import modalbrake`` loads the planning API without the map, the figures or the NLP."""

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "python" / "modalbrake"
#: The compiled core: private to the package, whose Python modules wrap it.
CORE = "modalbrake._core"
#: Imports that close a cycle today, each with what removes it. Limits.from_yaml defers to
#: the file reader, which builds a Limits and reads the joints of a Robot: the edge goes
#: once the reader returns the field values and takes the URDF helpers from a module
#: below robot.py.
KNOWN_CYCLE_EDGES: set = set()


def module_names() -> dict:
    """{dotted module name: its source file} of every module of the package."""
    names = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = ("modalbrake",) + path.relative_to(PACKAGE).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return names


MODULES = module_names()


def runtime_imports(tree: ast.Module):
    """Every import statement of a module, deferred ones inside functions included, but
    not those under ``if TYPE_CHECKING:`` (annotations only; they never run)."""
    def visit(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                yield from (imp for stmt in child.orelse for imp in visit_stmt(stmt))
                continue
            yield from visit_stmt(child)

    def visit_stmt(node):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        yield from visit(node)

    yield from visit(tree)


def imported(module: str, node) -> list:
    """[(target module, name taken from it or None)] of one import statement of ``module``."""
    if isinstance(node, ast.Import):
        return [(alias.name, None) for alias in node.names if alias.name.split(".")[0] == "modalbrake"]
    if node.level:
        package = module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]
        for _ in range(node.level - 1):
            package = package.rpartition(".")[0]
        base = f"{package}.{node.module}" if node.module else package
    else:
        base = node.module or ""
    if base.split(".")[0] != "modalbrake":
        return []
    out = []
    for alias in node.names:
        submodule = f"{base}.{alias.name}"
        out.append((submodule, None) if submodule in MODULES or submodule == CORE else (base, alias.name))
    return out


def import_graph() -> dict:
    """{module: {(imported module, name or None), ...}} over the package's modules."""
    graph = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), str(path))
        graph[module] = {edge for node in runtime_imports(tree) for edge in imported(module, node)}
    return graph


GRAPH = import_graph()


def find_cycle(edges: dict):
    """A list of modules that import one another in a circle, or None."""
    state, stack = {}, []

    def visit(module):
        state[module] = "open"
        stack.append(module)
        for target in sorted(edges.get(module, ())):
            if state.get(target) == "open":
                return stack[stack.index(target):] + [target]
            if target not in state:
                cycle = visit(target)
                if cycle:
                    return cycle
        state[module] = "done"
        stack.pop()
        return None

    for module in sorted(edges):
        if module not in state:
            cycle = visit(module)
            if cycle:
                return cycle
    return None


def test_every_import_of_the_package_resolves_to_one_of_its_modules():
    unknown = sorted((module, target) for module, edges in GRAPH.items() for target, _ in edges
                     if target not in MODULES and target != CORE)
    assert not unknown, unknown


def test_the_modules_import_one_another_without_a_cycle():
    edges = {module: {target for target, _ in imports if target != module and target in MODULES
                      and (module, target) not in KNOWN_CYCLE_EDGES}
             for module, imports in GRAPH.items()}
    assert find_cycle(edges) is None, " -> ".join(find_cycle(edges))
    for module, target in KNOWN_CYCLE_EDGES:  # each known edge is still there, or its entry goes
        assert target in {t for t, _ in GRAPH[module]}, (module, target)


def test_the_cycle_finder_finds_a_cycle_the_package_could_have():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_module_imports_a_private_name_of_another():
    private = sorted(f"{module} imports {name} from {target}" for module, imports in GRAPH.items()
                     for target, name in imports
                     if name is not None and name.startswith("_") and not name.startswith("__"))
    private += sorted(f"{module} imports {target}" for module, imports in GRAPH.items() for target, _ in imports
                      if target != CORE and any(part.startswith("_") and not part.startswith("__")
                                                for part in target.split(".")))
    assert not private, private


def test_the_import_of_the_package_loads_the_planning_api_alone():
    code = "import json, sys\nimport modalbrake\nprint(json.dumps(sorted(sys.modules)))\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    loaded = json.loads(result.stdout)
    assert "modalbrake.planner" in loaded and "modalbrake.robot" in loaded  # the API is there
    heavy = [name for name in loaded if name.split(".")[0] in ("pyarrow", "matplotlib", "casadi")
             or name.startswith(("modalbrake.map", "modalbrake.study", "modalbrake.optimal", "modalbrake.sim"))]
    assert not heavy, heavy


def test_the_readme_layout_names_every_module_of_the_package():
    readme = (ROOT / "README.md").read_text()
    layout = readme[readme.index("## Layout"):]
    layout = layout[:layout.index("```", layout.index("```") + 3)]
    missing = [module for module in MODULES if module != "modalbrake"
               and not re.search(rf"(?<![\w.]){re.escape(module.rpartition('.')[2])}\b", layout)]
    assert not missing, missing
