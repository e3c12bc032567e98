"""The tree shows the architecture: imports point down the layers; the pure parts stay pure.

    world <- agents <- swarm.net <- swarm.mission <- {swarm.sim, swarm.live}
          <- {swarm.viz, swarm.ops, swarm.lab, swarm.netns} <- swarm.cli

Every import of every module is read from its source (ast), lazy imports
inside functions included, so a layer cannot be skipped by importing late.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# Layer of each package; a module may import only from a lower layer or its own package.
RANK = {
    "world": 0,
    "agents": 1,
    "swarm.net": 2,
    "swarm.mission": 3,
    "swarm.sim": 4,
    "swarm.live": 4,
    "swarm.viz": 5,
    "swarm.ops": 5,
    "swarm.lab": 5,
    "swarm.netns": 5,
    "swarm.cli": 6,
}
# Sideways arrows between packages of one layer that the design wants.
SIDEWAYS = {
    ("swarm.lab", "swarm.ops"),  # `swarm bench live` drives a swarm as an operator does
    ("swarm.netns", "swarm.ops"),  # hosts' processes are named and watched as the launcher's
}
# What the pure parts may never import: I/O, clocks, concurrency, the transport.
IMPURE = {
    "asyncio",
    "os",
    "io",
    "socket",
    "subprocess",
    "threading",
    "time",
    "datetime",
    "pathlib",
    "shutil",
    "tempfile",
    "zenoh",
    "msgpack",
    "rerun",
    "matplotlib",
    "swarm",
}
# The pure parts' few sanctioned exceptions, each with its reason.
PURE_EXCEPTIONS = {
    # Maps are text files: GridMap.load/save read and write them for the scenario loader.
    ("world/gridmap.py", "pathlib"),
    # Work buffers are shared per thread (threading.local), so planners in threads never
    # share them: no thread is started, no lock taken.
    ("agents/planner/scratch.py", "threading"),
}


def modules() -> list[tuple[str, Path]]:
    out = []
    for top in ("world", "agents", "swarm"):
        for p in sorted((REPO / top).rglob("*.py")):
            rel = p.relative_to(REPO).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out.append((".".join(parts), p))
    return out


def imports_of(path: Path, module: str) -> list[tuple[str, int]]:
    """(imported module, line) for every import in the file, relative ones resolved."""
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((a.name, node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".")
                parts = parts if is_pkg else parts[:-1]
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, base] if base else parts)
            out.append((base, node.lineno))
            # `from swarm.ops import registry` imports swarm.ops.registry
            out.extend((f"{base}.{a.name}", node.lineno) for a in node.names)
    return out


def package_of(module: str) -> str | None:
    parts = module.split(".")
    for n in (2, 1):
        name = ".".join(parts[:n])
        if name in RANK:
            return name
    return None


def arrows() -> list[tuple[str, str, str, int]]:
    """(importing module, its package, imported module, line) within the project."""
    out = []
    for mod, path in modules():
        for target, line in imports_of(path, mod):
            if target.split(".")[0] in ("world", "agents", "swarm"):
                out.append((mod, str(path.relative_to(REPO)), target, line))
    return out


def test_every_module_belongs_to_a_layer() -> None:
    stray = [m for m, _ in modules() if package_of(m) is None and m != "swarm"]
    assert not stray, f"modules outside every layer (put them in a package of RANK): {stray}"


def test_imports_point_down_the_layers() -> None:
    bad = []
    for mod, path, target, line in arrows():
        src, dst = package_of(mod), package_of(target)
        if src is None or dst is None or src == dst:
            continue
        if RANK[dst] < RANK[src] or (src, dst) in SIDEWAYS:
            continue
        bad.append(f"{path}:{line}: {src} imports {target} ({dst})")
    assert not bad, "imports against the layering:\n" + "\n".join(bad)


@pytest.mark.parametrize("top", ["world", "agents"])
def test_pure_parts_do_no_io_and_never_import_swarm(top: str) -> None:
    bad = []
    for mod, path in modules():
        if not mod.startswith(top):
            continue
        rel = str(path.relative_to(REPO))
        for target, line in imports_of(path, mod):
            root = target.split(".")[0]
            if root in IMPURE and (rel, root) not in PURE_EXCEPTIONS:
                bad.append(f"{rel}:{line}: imports {target}")
    assert not bad, f"{top}/ must stay pure (no I/O, clocks, asyncio, zenoh, swarm):\n" + "\n".join(
        bad
    )


def test_no_import_cycle_between_modules() -> None:
    """Module-level imports only: a cycle there is an order-dependent import failure."""
    graph: dict[str, set[str]] = {}
    known = {m for m, _ in modules()}
    for mod, path in modules():
        tree = ast.parse(path.read_text(), str(path))
        deps = graph.setdefault(mod, set())
        for node in tree.body:  # top-level statements only: lazy imports cannot deadlock
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            # A module's own ancestor packages are imported before it anyway: no edge.
            deps.update(n for n in names if n in known and not f"{mod}.".startswith(f"{n}."))
    # Any import of a package runs its __init__ too, so the graph is as Python sees it.
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return [*stack[stack.index(d) :], d]
            if d not in state and (cycle := visit(d)):
                return cycle
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_the_check_catches_an_upward_import(tmp_path: Path) -> None:
    """Teeth: the same walk over a file that imports upwards reports it."""
    p = tmp_path / "bad.py"
    p.write_text("def f():\n    from swarm.cli import main\n")
    (target, line), *_ = imports_of(p, "swarm.net.bad")
    assert (target, line) == ("swarm.cli", 2)
    assert RANK[package_of(target)] > RANK[package_of("swarm.net.bad")]
