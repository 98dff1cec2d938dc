"""The package's imports run one way: no circle, no borrowed ``_private`` name, no import
inside a function except to defer a heavy dependency (with a comment saying which), and
the layers of ``scenarios/`` import only the layers below them."""

from __future__ import annotations

import ast
import pathlib
from collections import defaultdict

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("robotsim", "controllers", "scenarios")
#: What a function may import on first use: slow to import (or optional extras). The check
#: is here for its pytest plugin, which loads in every pytest session of an environment
#: with robotsim and imports the check only when given a suite.
HEAVY = ("torch", "matplotlib", "ray", "pygame", "stable_baselines3", "controllers.pavlovian_net",
         "scenarios.check")  # stable_baselines3: torch, and an optional extra
#: Package -> the layer it is in; a module imports only its own layer's or lower ones'.
LAYERS = {
    "robotsim": 0,
    "scenarios": 0,  # the package itself: it keys numba's cache (robotsim.jitcache), nothing more
    "controllers": 1,
    "scenarios.engines": 2,
    "scenarios.runs": 3,
    "scenarios.analysis": 4,
    "scenarios.paper": 5,
    "scenarios.studies": 5,
    "scenarios.arms": 5,
    "scenarios.video": 5,
    "scenarios.train": 6,
    "scenarios.check": 6,
    "scenarios.demo": 6,
    "scenarios.flags": 6,
    "scenarios.config_examples": 7,
    "scenarios.commands": 8,
    "scenarios.cli": 9,
}


def modules() -> dict[str, pathlib.Path]:
    out = {}
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = path
    return out


MODULES = modules()


def layer(module: str) -> int:
    best = max((k for k in LAYERS if module == k or module.startswith(k + ".")), key=len)
    return LAYERS[best]


def imports(name: str) -> list[tuple[ast.ImportFrom | ast.Import, str, bool]]:
    """(node, the first-party module imported, inside a function) of a module."""
    tree = ast.parse(MODULES[name].read_text())
    local: set[int] = set()
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            local |= {id(n) for n in ast.walk(fn) if isinstance(n, ast.Import | ast.ImportFrom)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            targets = [f"{node.module}.{a.name}" for a in node.names]
            targets = [t for t in targets if t in MODULES] or [node.module]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        for t in targets:
            found.append((node, t, id(node) in local))
    return found


def heavy(module: str, seen: frozenset[str] = frozenset()) -> bool:
    """A heavy dependency, or a module of ours that imports one when it is imported."""
    if any(module == h or module.startswith(h + ".") for h in HEAVY):
        return True
    if module not in MODULES or module in seen:
        return False
    return any(heavy(t, seen | {module}) for _, t, local in imports(module) if not local)


def first_party(module: str) -> bool:
    return module.split(".")[0] in PACKAGES


def test_every_module_is_seen() -> None:
    assert {"scenarios.engines.play", "scenarios.runs.spec", "robotsim.layout"} <= set(MODULES)


def test_no_import_circle() -> None:
    graph: dict[str, set[str]] = defaultdict(set)
    for name in MODULES:
        for _, target, _ in imports(name):
            if target in MODULES and target != name:
                graph[name].add(target)
    seen: dict[str, int] = {}  # 1: on the path, 2: done
    circles = []

    def visit(node: str, path: list[str]) -> None:
        seen[node] = 1
        for nxt in sorted(graph[node]):
            if seen.get(nxt) == 1:
                circles.append([*path[path.index(nxt):], nxt])
            elif nxt not in seen:
                visit(nxt, [*path, nxt])
        seen[node] = 2

    for name in sorted(MODULES):
        if name not in seen:
            visit(name, [name])
    assert circles == []


def test_no_module_imports_another_modules_private_names() -> None:
    borrowed = []
    for name in MODULES:
        for node, target, _ in imports(name):
            if isinstance(node, ast.ImportFrom) and first_party(target) and target != name:
                borrowed += [f"{name}: {a.name} from {node.module}" for a in node.names
                             if a.name.startswith("_") and not a.name.startswith("__")]  # fmt: skip
    assert borrowed == []


def test_an_import_inside_a_function_defers_a_heavy_dependency_and_says_so() -> None:
    wrong = []
    for name, path in MODULES.items():
        lines = path.read_text().splitlines()
        for node, target, local in imports(name):
            if not local or target == "fcntl":
                continue  # fcntl: POSIX only, imported where the folder lock is taken
            if not heavy(target):
                wrong.append(f"{name}:{node.lineno}: {target} is not heavy")
            elif "#" not in lines[node.lineno - 1]:
                wrong.append(f"{name}:{node.lineno}: {target} without a comment saying why")
    assert wrong == []


def test_the_layers_import_downward_only() -> None:
    upward = []
    for name in MODULES:
        for node, target, _ in imports(name):
            if first_party(target) and target in MODULES and layer(target) > layer(name):
                upward.append(f"{name}:{node.lineno} imports {target}")
    assert upward == []
