"""The layout shows the architecture: modules of one job (under ~400 lines, functions under ~60),
no import cycle, the numerical floors never import plotting or templating."""
import ast
from pathlib import Path

import pytest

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


def _import_graph(*, top_level_only: bool, within: str = "pipeline") -> dict[str, set[str]]:
    mods = {n: p for n, p in _modules().items() if n == within or n.startswith(within + ".")}
    graph = {n: {m for m in _imports(n, p, top_level_only=top_level_only) if m in mods and m != n}
             for n, p in mods.items()}
    # a package's __init__ importing its own sub-modules is not a cycle through them
    return {n: {m for m in ms if not m.startswith(n + ".")} for n, ms in graph.items()}


def _assert_no_cycle(graph: dict[str, set[str]]) -> None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(m):] + [m]))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)


def test_no_import_cycle():
    _assert_no_cycle(_import_graph(top_level_only=True))


@pytest.mark.parametrize("package", ["pipeline.model", "pipeline.io", "pipeline.sim", "pipeline.jsbsim",
                                     "pipeline.evidence"])
def test_no_import_cycle_inside_a_package_even_through_deferred_imports(package):
    """A function-level import defers a cycle to run time, it does not remove it."""
    _assert_no_cycle(_import_graph(top_level_only=False, within=package))


def test_numerical_floors_never_import_plotting_or_templating():
    for name, p in _modules().items():
        if name.count(".") and name.split(".")[1] in ("model", "io", "estimate", "results", "sim"):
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


def test_no_module_takes_names_from_the_top_package():
    """The top package only re-exports (the version and commit are :mod:`pipeline.version`'s): a module
    importing from ``pipeline`` itself would import upwards, through everything ``pipeline`` imports."""
    bad = []
    for name, p in _modules().items():
        if name == "pipeline":
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom):
                pkg = (name if p.name == "__init__.py" else name.rpartition(".")[0]).split(".")
                mod = ".".join(pkg[: len(pkg) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else node.module
                if mod == "pipeline":
                    bad.append(f"{name}: from {'.' * node.level or 'pipeline'} import "
                               + ", ".join(a.name for a in node.names))
    assert not bad, bad


def test_the_top_package_re_exports_the_version():
    import pipeline
    from pipeline import version

    assert pipeline.__version__ is version.__version__ and pipeline.git_commit is version.git_commit
    assert callable(pipeline.stability_margins)


@pytest.mark.parametrize("package", ["pipeline.model", "pipeline.io", "pipeline.sim", "pipeline.jsbsim",
                                     "pipeline.evidence", "pipeline.live"])
def test_no_private_name_is_imported_from_another_module(package):
    """What a module shares is public and documented; a leading underscore means: this module's own."""
    bad = []
    for name, p in _modules().items():
        if not (name == package or name.startswith(package + ".")):
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("pipeline")):
                private = [a.name for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
                if private:
                    bad.append(f"{name}:{node.lineno}: {'.' * node.level}{node.module or ''} {', '.join(private)}")
    assert not bad, bad


@pytest.mark.parametrize("package", ["model", "io", "sim", "jsbsim", "evidence"])
def test_a_package_says_what_each_of_its_modules_does(package):
    """Its docstring has a line ``* :mod:`.name` -- what it does`` per module, each module once."""
    doc = ast.get_docstring(ast.parse((PKG / package / "__init__.py").read_text())) or ""
    listed = [line.split("`")[1][1:] for line in doc.splitlines() if line.startswith("* :mod:`.")]
    modules = sorted(p.stem for p in (PKG / package).glob("*.py") if p.stem != "__init__")
    assert sorted(listed) == modules and len(set(listed)) == len(listed), (listed, modules)
