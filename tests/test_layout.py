"""The layout shows the architecture: modules of one job (under ~400 lines, functions under ~60),
no import cycle, the numerical floors never import plotting or templating."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "pipeline"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(name: str, path: Path, *, top_level_only: bool) -> set[str]:
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    found = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            found.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return found


def test_modules_and_functions_are_small():
    long_modules, long_functions = [], []
    for name, p in _modules().items():
        n = len(p.read_text().splitlines())
        if n > MAX_MODULE_LINES:
            long_modules.append(f"{name}: {n} lines")
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    long_functions.append(f"{name}.{node.name}: {length} lines")
    assert not long_modules, long_modules
    assert not long_functions, long_functions


#: the floors of the house, bottom first: a module imports only from its own floor's rooms or those below
#: (every import counted, deferred and type-only ones too).  The same order as pipeline/__init__.py says it.
FLOORS = (
    ("version", "errors", "resources", "threads", "text", "trace", "record", "console"),  # the foundation
    ("model",), ("io",), ("convert",), ("estimate",), ("sim",), ("settings",), ("results",), ("fusion",), ("plan",), ("analyse",),
    ("report",), ("stamp",), ("run",), ("batch",), ("evidence",), ("live",), ("jsbsim",), ("cli", "__main__"),
)
FLOOR = {room: i for i, rooms in enumerate(FLOORS) for room in rooms}
#: the floors inside ``estimate``, as pipeline/estimate/__init__.py lists them (the margins below the methods)
ESTIMATE_FLOORS = (("config", "status", "timing"), ("segments",), ("spectra",), ("quality",), ("margins",),
                   ("methods",), ("clearance",))


def _graph() -> dict[str, set[str]]:
    """Every module's imports of the package's modules (a package's ``__init__`` importing its own
    sub-modules aside), all of them: top-level, deferred into functions, under ``TYPE_CHECKING``."""
    mods = _modules()
    graph = {}
    for n, p in mods.items():
        got = set()
        for m in _imports(n, p, top_level_only=False):
            while m and m not in mods:  # ``from .x import name``: the module x
                m = m.rpartition(".")[0]
            if m and m != n and not m.startswith(n + "."):
                got.add(m)
        graph[n] = got
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (found := visit(m)):
                return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (found := visit(n)):
            return found
    return None


def _rooms_of(graph: dict[str, set[str]], package: str) -> dict[str, set[str]]:
    """The graph between the direct children (modules and sub-packages) of ``package``."""
    def child(m):
        rest = m[len(package) + 1:] if m.startswith(package + ".") else None
        return rest.split(".")[0] if rest else None

    out: dict[str, set[str]] = {}
    for n, ms in graph.items():
        a = child(n)
        if a is None:
            continue
        out.setdefault(a, set())
        out[a].update(b for b in map(child, ms) if b is not None and b != a)
    return out


def test_no_import_cycle():
    """No circle between modules, between the rooms of the house (pipeline's sub-packages and top modules), nor
    between the rooms inside any room, counting every import (deferred and type-only ones too)."""
    graph = _graph()
    assert (c := _cycle(graph)) is None, "import cycle: " + " -> ".join(c)
    packages = {n for n, p in _modules().items() if p.name == "__init__.py"}
    for pkg in sorted(packages):
        assert (c := _cycle(_rooms_of(graph, pkg))) is None, f"import cycle between the rooms of {pkg}: " + " -> ".join(c)


def test_no_import_runs_up_the_floors():
    graph = _graph()
    rooms = set(_rooms_of(graph, "pipeline"))
    assert rooms <= set(FLOOR), f"rooms on no floor: {sorted(rooms - set(FLOOR))}"
    up = []
    for n, ms in sorted(graph.items()):
        for m in sorted(ms):
            a, b = n.split(".")[1:2], m.split(".")[1:2]
            if not b:  # the package itself (its __init__): the top, imported by nothing inside
                up.append(f"{n} -> {m}")
            elif a and a != b and FLOOR[a[0]] < FLOOR[b[0]]:
                up.append(f"{n} -> {m}")
    assert not up, "imports running up the floors: " + "; ".join(up)
    inner = {room: i for i, rooms in enumerate(ESTIMATE_FLOORS) for room in rooms}
    est = _rooms_of(graph, "pipeline.estimate")
    assert set(est) == set(inner), sorted(set(est) ^ set(inner))
    up = [f"estimate.{a} -> estimate.{b}" for a, bs in sorted(est.items()) for b in sorted(bs) if inner[b] >= inner[a]]
    assert not up, "imports running up the floors inside estimate: " + "; ".join(up)


def test_the_package_says_its_floors_in_order():
    """pipeline/__init__.py names every floor's rooms, in the order of :data:`FLOORS`."""
    import pipeline

    doc = pipeline.__doc__
    where = [doc.find(f"``{rooms[0]}``") for rooms in FLOORS]
    assert -1 not in where, [rooms[0] for rooms, w in zip(FLOORS, where) if w == -1]
    assert where == sorted(where), "pipeline/__init__.py lists the floors in another order"


def test_no_private_name_imported_across_modules():
    """No module imports another's ``_private`` name (deferred and type-only imports too), nor reaches one as an
    attribute of a module it imported (``mod._name``)."""
    mods = _modules()
    private = []
    for n, p in mods.items():
        tree = ast.parse(p.read_text())
        for m in _imports(n, p, top_level_only=False):
            owner, _, name = m.rpartition(".")
            if owner in mods and owner != n and name.startswith("_") and not name.startswith("__"):
                private.append(f"{n}: {m}")
        aliases = {a.asname or a.name for node in ast.walk(tree) if isinstance(node, (ast.Import, ast.ImportFrom))
                   for a in node.names if f"{n.rpartition('.')[0]}.{a.name}" in mods or a.name in mods}
        private += [f"{n}: {node.value.id}.{node.attr}" for node in ast.walk(tree)
                    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.attr.startswith("_") and not node.attr.startswith("__")]
    assert not private, private


def test_the_top_package_re_exports_the_version():
    import pipeline
    from pipeline import version

    assert pipeline.__version__ is version.__version__ and pipeline.git_commit is version.git_commit
    assert callable(pipeline.stability_margins)


def test_every_package_says_what_each_of_its_modules_does():
    """Each package's docstring has a line ``* :mod:`.name`: what it does`` per module and sub-package, each
    once (``pipeline`` itself: its floors, :func:`test_the_package_says_its_floors_in_order`)."""
    bad = {}
    for init in sorted(PKG.rglob("__init__.py")):
        if init.parent == PKG:
            continue
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        listed = [line.split("`")[1][1:] for line in doc.splitlines() if line.lstrip().startswith("* :mod:`.")]
        here = sorted([p.stem for p in init.parent.glob("*.py") if p.stem != "__init__"]
                      + [p.parent.name for p in init.parent.glob("*/__init__.py")])
        if sorted(listed) != here or len(set(listed)) != len(listed):
            bad[str(init.relative_to(ROOT))] = (listed, here)
    assert not bad, bad


def test_numerical_floors_never_import_plotting_or_templating():
    for name, p in _modules().items():
        if name.count(".") and name.split(".")[1] in ("model", "io", "convert", "estimate", "results", "sim", "plan"):
            bad = {m for m in _imports(name, p, top_level_only=False) if m.split(".")[0] in ("matplotlib", "jinja2",
                                                                                        "weasyprint")}
            assert not bad, (name, bad)


def test_every_subpackage_is_shipped_by_pyproject():
    """A sub-package missing from pyproject's package list works checked out and fails installed."""
    import tomllib

    root = Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "pipeline").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    assert found <= listed, sorted(found - listed)
