"""The package's shape, checked on its source: every import under aria/
(module level, inside functions, under TYPE_CHECKING) goes down or across
the layer table of docs/architecture.md, never up, and no two modules or
rooms import each other."""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from aria.paths import PROJECT_ROOT

PACKAGE = PROJECT_ROOT / "aria"
ARCHITECTURE = PROJECT_ROOT / "docs" / "architecture.md"


@dataclass(frozen=True)
class Layers:
    rooms: dict[str, int]        # room (a module name prefix) → its row, 0 the lowest
    names: list[str]             # the rows' names

    def room_of(self, module: str) -> str | None:
        """The longest room that is ``module`` or a package above it."""
        best = None
        for room in self.rooms:
            if (module == room or module.startswith(room + ".")) and (best is None or len(room) > len(best)):
                best = room
        return best


def read_layers(text: str) -> Layers:
    """The table between ``<!-- layers`` and ``<!-- /layers -->``: one row
    per layer, lowest first; its second column names the rooms in backticks."""
    block = text.split("<!-- layers", 1)[1].split("<!-- /layers -->", 1)[0]
    rows = [line for line in block.splitlines() if line.startswith("|")][2:]     # past header and rule
    rooms: dict[str, int] = {}
    names = []
    for index, row in enumerate(rows):
        cells = [cell.strip() for cell in row.strip("|").split("|")]
        names.append(cells[0])
        for room in re.findall(r"`([^`]+)`", cells[1]):
            assert room not in rooms, f"{room} is in two rows of the layer table"
            rooms[room] = index
    return Layers(rooms, names)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PROJECT_ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, modules: set[str]) -> set[tuple[str, int]]:
    """(module imported, line) for every aria import in ``path``, anywhere in it."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[tuple[str, int]] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            # ``from aria.x import y``: the module aria.x.y when there is one, else aria.x
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                       for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:      # ``import aria.x.y`` of a name: its module
                target = target.rpartition(".")[0]
            if target.startswith("aria") and target != name:
                found.add((target, node.lineno))
    return found


@lru_cache(maxsize=1)
def import_graph() -> dict[str, set[tuple[str, int]]]:
    paths = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    modules = set(paths)
    return {name: imports_of(path, modules) for name, path in paths.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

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
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_the_layer_table_is_read_from_the_architecture_page():
    layers = read_layers(ARCHITECTURE.read_text(encoding="utf-8"))
    assert layers.names[0] == "ground" and layers.names[-1] == "commands"
    assert layers.rooms["aria.actions"] < layers.rooms["aria.show"] < layers.rooms["aria.performing"]
    assert layers.room_of("aria.stage.clips") == "aria.stage.clips"
    assert layers.room_of("aria.stage.renderer") == "aria.stage"


def test_every_module_has_a_layer():
    layers = read_layers(ARCHITECTURE.read_text(encoding="utf-8"))
    graph = import_graph()
    # package files that only say what the package is need no row
    placeless = [m for m in graph if layers.room_of(m) is None and graph[m]]
    assert placeless == [], f"add these to the layer table in {ARCHITECTURE.name}: {placeless}"


def test_imports_only_go_down_the_layers():
    layers = read_layers(ARCHITECTURE.read_text(encoding="utf-8"))
    upward = []
    for module, targets in sorted(import_graph().items()):
        room = layers.room_of(module)
        for target, line in sorted(targets):
            target_room = layers.room_of(target)
            if room is None or target_room is None:
                continue
            if layers.rooms[target_room] > layers.rooms[room]:
                upward.append(f"{module}:{line} imports {target} "
                              f"({layers.names[layers.rooms[room]]} → {layers.names[layers.rooms[target_room]]})")
    assert upward == [], "upward imports:\n" + "\n".join(upward)


def test_no_import_cycles_between_modules_or_rooms():
    layers = read_layers(ARCHITECTURE.read_text(encoding="utf-8"))
    graph = import_graph()
    modules = {module: {target for target, _ in targets} for module, targets in graph.items()}
    assert cycles(modules) == []
    rooms: dict[str, set[str]] = {}
    for module, targets in modules.items():
        room = layers.room_of(module) or module
        rooms.setdefault(room, set()).update(layers.room_of(t) or t for t in targets)
        rooms[room].discard(room)
    assert cycles(rooms) == []


def test_the_checks_catch_what_they_are_for(tmp_path):
    # the walker sees an import inside a function; the table reader an upward one; Tarjan a cycle
    source = tmp_path / "aria" / "low.py"
    source.parent.mkdir()
    source.write_text("def f():\n    from aria.high import x\n", encoding="utf-8")
    name = "aria.low"
    tree = ast.parse(source.read_text())
    inner = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert [n.module for n in inner] == ["aria.high"] and inner[0].lineno == 2
    layers = read_layers("<!-- layers -->\n| layer | rooms |\n|---|---|\n| low | `aria.low` |\n"
                         "| high | `aria.high` |\n<!-- /layers -->")
    assert layers.rooms[layers.room_of("aria.high")] > layers.rooms[layers.room_of(name)]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


# -- no function over 80 lines ---------------------------------------------------------------

MAX_FUNCTION_LINES = 80
# The commands' argument tables (one add_argument per option) may run long.
ARGUMENT_TABLES = {"add_arguments"}
# Other helpers' branches bring these under the limit; the lead removes each
# entry when that branch is merged (wt17v: stage/gltf.py, wt14: conductor/simulate.py).
KNOWN_LONG: set[tuple[str, str]] = set()


def long_functions(root: Path = PACKAGE) -> list[tuple[str, str, int]]:
    """(file, function, lines) of every function or method longer than the limit."""
    found = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    found.append((path.relative_to(root.parent).as_posix(), node.name, lines))
    return found


def test_no_function_is_over_80_lines():
    found = long_functions()
    over = [(file, name, lines) for file, name, lines in found
            if name not in ARGUMENT_TABLES and (file, name) not in KNOWN_LONG]
    assert over == [], "split these (no function over 80 lines): " + ", ".join(
        f"{file}:{name} ({lines})" for file, name, lines in over)
    stale = KNOWN_LONG - {(file, name) for file, name, _ in found}
    assert not stale, f"under the limit now: remove {sorted(stale)} from KNOWN_LONG"


def test_the_length_check_measures_decorators_out_and_nested_functions_in(tmp_path):
    package = tmp_path / "aria"
    package.mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    (package / "m.py").write_text(f"@staticmethod\ndef long():\n{body}\n\ndef short():\n    def inner():\n"
                                  "        pass\n", encoding="utf-8")
    assert long_functions(package) == [("aria/m.py", "long", MAX_FUNCTION_LINES + 1)]
