"""The package's layers (docs/architecture.md): no module imports from a layer above its own, so there is no
import cycle between layers, and no cycle at all among the imports that run at import time.

Every ``import`` / ``from ... import`` statement is read with ast, function-level (deferred) ones included.
"""
from __future__ import annotations

import ast
from pathlib import Path

import depthfill

PACKAGE = Path(depthfill.__file__).resolve().parent

#: Bottom to top: a module may import from its own layer and the layers below it. The keys are the first
#: component below depthfill (a sub-package or a top-level module).
LAYERS: list[tuple[str, ...]] = [
    ("errors", "_version", "types", "frames", "_checks", "_threads", "_inputs", "_sampling", "engines"),
    # shared records, conventions, frame picks, the task engines (local process pool / Ray)
    ("io",),                          # file formats (the only place with them)
    ("geometry",),                    # cameras, resizing with K, normals and boundaries from depth
    ("render",),                      # ray casting, TSDF fusion, procedural rooms (optional extra)
    ("data",),                        # datasets, the sensor model
    ("model",),                       # networks, checkpoints, Predictor (inference: no training code)
    ("solve",),                       # the sparse solve (no torch)
    ("baselines",),                   # the classical fills
    ("viz", "samples"),               # pictures; the bundled sample frames
    ("frame_io",),                    # one RGB-D frame on disk: read_frame (io + registration), write_outputs
    ("core",),                        # one frame: inputs -> cues -> solve -> Completion (complete_from_cues)
    ("completer",),                   # the Completer: network loaded once, frame after frame through core
    ("pipeline",),                    # complete(): a Completer for one call; the core's names re-exported
    ("train",),                       # the training loop
    ("eval",),                        # metrics, the benchmark (methods -> predict -> score -> tables, plots)
    ("commands", "cli", "__main__", "__init__", "ray"),  # the command line; the package root (the stable API);
    # depthfill.ray (Ray Data entry point)
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        yield path, ("depthfill",) + parts


def _imports(path: Path, parts: tuple[str, ...], *, top_level_only: bool = False):
    """(imported module as a tuple of names, line) for every depthfill import of one module."""
    package = parts[:-1] if parts[-1] != "__init__" else parts[:-1]
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = base + (tuple(node.module.split(".")) if node.module else ())
            else:
                target = tuple((node.module or "").split("."))
            if target[0] != "depthfill":
                continue
            if node.module is None or len(target) == 1:   # from . import x: x may be a module
                for alias in node.names:
                    yield target + (alias.name,), node.lineno
            else:
                yield target, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "depthfill":
                    yield tuple(alias.name.split(".")), node.lineno


def _unit(parts: tuple[str, ...]) -> str:
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_module_has_a_layer():
    units = {_unit(parts) for _, parts in _modules()}
    assert units <= set(RANK), f"modules without a layer in tests/test_layers.py: {sorted(units - set(RANK))}"


def test_no_module_imports_from_a_layer_above_it():
    bad = []
    for path, parts in _modules():
        me = _unit(parts)
        for target, line in _imports(path, parts):
            other = _unit(target)
            if other not in RANK and len(target) == 2:  # from depthfill import __version__: the package root
                other = "__init__"
            if other in RANK and RANK[other] > RANK[me]:
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line} ({me}) imports {'.'.join(target)} ({other})")
    assert not bad, "imports from a higher layer:\n" + "\n".join(bad)


def _module_name(target: tuple[str, ...], known: set[str]) -> str | None:
    """The module an import names (``from depthfill.x import y`` may name the function y of module x)."""
    for n in (len(target), len(target) - 1):
        name = ".".join(target[:n])
        if name in known:
            return name
        if name + ".__init__" in known:
            return name + ".__init__"
    return None


def _find_cycle(top_level_only: bool) -> list[str]:
    graph: dict[str, set[str]] = {}
    files = dict(_modules())
    known = {".".join(parts) for parts in files.values()}
    for path, parts in files.items():
        me = ".".join(parts)
        graph[me] = set()
        for target, _ in _imports(path, parts, top_level_only=top_level_only):
            name = _module_name(target, known)
            if name is not None and name != me:
                graph[me].add(name)
    # a package's __init__ is imported before its modules: an edge from a module to its own package's
    # __init__ is not a cycle through the module
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if nxt.endswith(".__init__") and node.startswith(nxt[: -len("__init__")]):
                continue
            if state.get(nxt) == 1:
                cycle.extend(stack[stack.index(nxt):] + [nxt] if nxt in stack else [node, nxt])
                return True
            if state.get(nxt) is None and visit(nxt, stack + [nxt]):
                return True
        state[node] = 2
        return False

    for node in sorted(graph):
        if state.get(node) is None and visit(node, [node]):
            break
    return cycle


def test_no_import_cycle_between_modules_at_import_time():
    """The imports executed when a module is imported (its top-level statements) form no cycle."""
    cycle = _find_cycle(top_level_only=True)
    assert not cycle, "import cycle at import time: " + " -> ".join(cycle)


def test_no_import_cycle_between_modules():
    """Nor do all imports, the deferred (function-level) ones included: no cycle hidden by a late import."""
    cycle = _find_cycle(top_level_only=False)
    assert not cycle, "import cycle: " + " -> ".join(cycle)
