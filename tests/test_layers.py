"""The package's layers import only downwards, and no module imports itself through others.

Parsed with ``ast``: every ``import xytable...`` and ``from xytable... import``
in every module, at any depth (imports inside functions count too).
"""

import ast
from pathlib import Path

import xytable

PACKAGE = Path(xytable.__file__).parent
# lowest first; a module may import its own layer and those before it
LAYERS = (
    "core",
    "physics",
    "control",
    "paths",
    "engine",
    "analysis",
    "sim",
    "envs",
    "batch",
    "sweep",
    "report",
    "video",
    "bench",
    "cli",
)


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("xytable")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("xytable") and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return found


def layer(name: str) -> int | None:
    parts = name.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def graph() -> dict[str, set[str]]:
    modules = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {name: {i for i in imports(p) if i in modules and i != name} for name, p in modules.items()}


def test_every_module_is_in_a_layer():
    assert [m for m in graph() if m != "xytable" and layer(m) is None] == []


def test_layers_import_only_downwards():
    upward = [
        f"{m} ({LAYERS[layer(m)]}) imports {i}"
        for m, deps in graph().items()
        if m != "xytable"
        for i in deps
        if i == "xytable" or layer(i) > layer(m)  # the package root sits above every layer
    ]
    assert upward == []


def test_no_import_cycles():
    g = graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for d in sorted(g[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join([*stack[stack.index(d) :], d]))
            elif d not in state:
                visit(d, [*stack, d])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [m])
    assert cycles == []


def test_the_wheel_installs_one_top_level_name():
    text = (PACKAGE.parent / "pyproject.toml").read_text()
    assert 'packages = ["xytable"]' in text


def test_every_import_of_the_package_resolves():
    """Imports inside functions run only when called: check each one names a module or attribute that exists."""
    import importlib

    missing = []
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("xytable"):
                module = importlib.import_module(node.module)
                for alias in node.names:
                    if not hasattr(module, alias.name):
                        try:
                            importlib.import_module(f"{node.module}.{alias.name}")
                        except ImportError:
                            missing.append(f"{module_name(path)}: from {node.module} import {alias.name}")
    assert missing == []
