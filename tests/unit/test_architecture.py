"""The package's layout rules (issue 17), checked on the source:

- no import cycle among cdem's modules (imports inside functions count: a cycle hidden
  in a function is still a cycle of responsibilities);
- no import upwards across the layers (``LAYERS``: the engine imports neither the spec
  nor the scene, the scene not sample preparation, sample preparation not the analyses);
- no module imports another's private name (``from cdem.x import _y``, ``x._y``);
- no module outside the Scene facade reads a private attribute of a Scene;
- the engine's state groups are read by name, not by position, outside ``layout``;
- the validation cases are not in the installed package.
"""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "cdem"


def _modules():
    mods = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = path
    return mods


def _import_graph(mods):
    graph = {m: set() for m in mods}
    for m, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            graph[m].update(n for n in names if n in mods and n != m)
    return graph


def _strongly_connected(graph):
    """Tarjan's components with more than one module (each one holds a cycle)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    assert _strongly_connected(_import_graph(_modules())) == []


# (importer, imported): no module of the first package or module imports the second.
LAYERS = (
    ("cdem.engine", "cdem.spec"), ("cdem.engine", "cdem.scene"), ("cdem.engine", "cdem.prep"),
    ("cdem.scene", "cdem.prep"), ("cdem.scene", "cdem.analysis"),
    ("cdem.scene", "cdem.experiments"),
    ("cdem.prep", "cdem.analysis"), ("cdem.prep", "cdem.experiments"),
)


def _within(name, prefix):
    return name == prefix or name.startswith(prefix + ".")


def _upward(graph):
    return sorted(f"{m} imports {n}" for m, names in graph.items() for n in names
                  for low, high in LAYERS if _within(m, low) and _within(n, high))


def test_no_import_upwards_across_the_layers():
    assert _upward(_import_graph(_modules())) == []


def test_the_layer_check_finds_an_upward_import():
    graph = {"cdem.scene": {"cdem.prep.network", "cdem.engine"}, "cdem.prep.network": set()}
    assert _upward(graph) == ["cdem.scene imports cdem.prep.network"]


def _private_imports(mods):
    """``module: name`` of every private name a cdem module takes from another one."""
    out = []
    for m, path in mods.items():
        tree = ast.parse(path.read_text())
        aliases = {}  # local name -> cdem module it stands for
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module in mods:
                for a in node.names:
                    full = f"{node.module}.{a.name}"
                    if full in mods:
                        aliases[a.asname or a.name] = full
                    elif (a.name.startswith("_") and not a.name.startswith("__")
                          and node.module != m):
                        out.append(f"{m}: {node.module}.{a.name}")
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in mods and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__") and aliases[node.value.id] != m):
                out.append(f"{m}: {aliases[node.value.id]}.{node.attr}")
    return sorted(out)


def test_no_module_imports_a_private_name_of_another():
    assert _private_imports(_modules()) == []


def test_the_private_name_check_finds_one(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from cdem.b import _hidden, shown\nimport cdem.b as bee\nbee._other\n")
    b.write_text("_hidden = shown = _other = 1\n")
    assert _private_imports({"cdem.a": a, "cdem.b": b}) == ["cdem.a: cdem.b._hidden",
                                                            "cdem.a: cdem.b._other"]


def test_the_cycle_check_finds_a_cycle():
    assert _strongly_connected({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [
        ["a", "b", "c"]]


# Scene internals other modules must not read: any ``<name>._x`` where <name> holds a
# Scene in those modules (scene, s, run.scene, self.scene...).
PRIVATE_READ = re.compile(r"\b(?:scene|s|sc|watched|ref|other)\._[a-z]\w*")


def test_no_private_scene_attribute_outside_the_facade():
    offenders = []
    for folder in ("cdem", "scripts", "tests", "validation"):
        for path in (ROOT / folder).rglob("*.py"):
            if path.name in ("scene.py", "test_architecture.py"):
                continue
            for k, line in enumerate(path.read_text().splitlines(), 1):
                if PRIVATE_READ.search(line):
                    offenders.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert offenders == []


# A state group indexed by position: bodies[3], bonds[8], pairs_state[7]... (in the
# modules that can hold the engine's state: those that import it).
POSITIONAL = re.compile(r"\b(?:bodies|shapes|pairs_state|contacts|bonds)\[\d+\]")


def test_state_groups_are_read_by_name():
    offenders = []
    for folder in ("cdem", "scripts", "tests", "validation"):
        for path in (ROOT / folder).rglob("*.py"):
            text = path.read_text()
            if path.name in ("layout.py", "test_architecture.py") or (
                    "cdem.engine" not in text and "scene.engine" not in text):
                continue
            for k, line in enumerate(text.splitlines(), 1):
                if POSITIONAL.search(line):
                    offenders.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert offenders == []


def test_validation_cases_are_not_in_the_package():
    assert not (PACKAGE / "validation").exists()
    text = (ROOT / "pyproject.toml").read_text()
    assert 'include = ["cdem*"]' in text  # setuptools finds cdem and its subpackages only
