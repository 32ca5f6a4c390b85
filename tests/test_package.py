"""The package's structure: one registry per kind of plug-in, equal to what is
on disk; no import cycles; documented public functions; running examples."""

from __future__ import annotations

import ast
import doctest
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import flockform
from flockform.scenario.config import CoreConfig, ScenarioConfig, choice_fields
from flockform.scenario.features import EXTENSIONS, FEATURES

SRC = Path(flockform.__file__).parent
ROOT = SRC.parents[1]


def _modules() -> list[str]:
    """Every module of the package, dotted, packages included."""
    names = ["flockform"]
    for info in pkgutil.walk_packages([str(SRC)], prefix="flockform."):
        names.append(info.name)
    return sorted(names)


def _path(module: str) -> Path:
    rel = Path(*module.split(".")[1:])
    return SRC / rel / "__init__.py" if (SRC / rel).is_dir() else SRC / rel.with_suffix(".py")


MODULES = _modules()


# ---------------------------------------------------------------- registries


def test_feature_registry_equals_the_feature_modules_on_disk():
    on_disk = {p.stem for p in (SRC / "scenario" / "features").glob("*.py") if p.stem != "__init__" and "EXTENSION =" in p.read_text(encoding="utf-8")}
    assert set(FEATURES) == on_disk
    assert list(EXTENSIONS) == [importlib.import_module(f"flockform.scenario.features.{name}").EXTENSION.table for name in FEATURES]
    assert all(ext.table == name for name, ext in zip(FEATURES, EXTENSIONS.values()))


def test_shape_registry_equals_the_shape_modules_on_disk():
    from flockform.shapes import SHAPE_MODELS, SHAPES

    on_disk = {p.stem for p in (SRC / "shapes").glob("*.py") if p.stem != "__init__" and "SHAPE =" in p.read_text(encoding="utf-8")}
    assert set(SHAPES) == on_disk
    assert len({m.table for m in SHAPE_MODELS}) == len(SHAPES)


def test_every_optional_config_table_has_an_extension():
    optional = [name for name in ScenarioConfig.model_fields if name not in CoreConfig.model_fields]
    assert optional == list(EXTENSIONS)
    for table, ext in EXTENSIONS.items():
        assert ScenarioConfig.model_fields[table].default is None, table
        assert ext.model.model_config.get("extra") == "forbid" and ext.model.model_config.get("frozen"), table


def test_every_experiment_module_on_disk_is_registered():
    pkg = SRC / "report" / "experiments"
    imported = {a.name for node in ast.walk(ast.parse((pkg / "__init__.py").read_text(encoding="utf-8"))) if isinstance(node, ast.ImportFrom) for a in node.names}
    assert imported == {p.stem for p in pkg.glob("*.py") if p.stem != "__init__"}


def test_every_plots_module_that_registers_is_imported_by_the_plots_package():
    registering = {p.stem for p in (SRC / "plots").glob("*.py") if re.search(r"^(register_figure|register_layer|_register)\(", p.read_text(encoding="utf-8"), re.M)}
    init = ast.parse((SRC / "plots" / "__init__.py").read_text(encoding="utf-8"))
    imported = {a.name for node in init.body if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module is None for a in node.names}
    assert registering == imported


# ---------------------------------------------------------------- import graph


def _is_type_checking(node: ast.If) -> bool:
    return isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"


def _imports(module: str) -> set[str]:
    """Modules of the package that ``module`` imports, at module level or inside functions (not under TYPE_CHECKING)."""
    tree = ast.parse(_path(module).read_text(encoding="utf-8"))
    is_pkg = _path(module).name == "__init__.py"
    package = module if is_pkg else module.rpartition(".")[0]
    skip = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If) and _is_type_checking(node) for n in ast.walk(node)}
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("flockform")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("flockform"):
                continue
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in MODULES]
            out |= set(subs)
            if len(subs) < len(node.names):
                out.add(target)
    if module == "flockform.scenario.features":  # the registries import their modules by name
        out |= {f"{module}.{name}" for name in FEATURES}
    if module == "flockform.shapes":
        from flockform.shapes import SHAPES

        out |= {f"{module}.{name}" for name in SHAPES}
    return {m for m in out if m in MODULES and m != module}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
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
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles_module_level_or_lazy():
    graph = {m: _imports(m) for m in MODULES}
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


# ---------------------------------------------------------------- tests mirror the package

#: Test modules about the whole package or several of its parts, not one module.
CROSS_CUTTING_TESTS = {
    "test_package.py",  # this file: the package's structure
    "test_examples.py",  # the scripts in examples/
    "scenario/test_extending.py",  # the worked examples of docs/extending.md
    "cli/test_bad_input.py",  # every CLI command's error messages
    "plots/test_figures.py",  # every registered figure and the animation
    "report/test_browser.py",  # the report pages in headless Chromium
}


def _tested_module(test: Path) -> Path | None:
    """The module or package that ``tests/<dir>/test_<name>[_<aspect>].py`` is about, if it exists."""
    rel = test.relative_to(ROOT / "tests")
    words = rel.stem.removeprefix("test_").split("_")
    for k in range(len(words), 0, -1):
        target = SRC / rel.parent / "_".join(words[:k])
        if target.with_suffix(".py").is_file() or target.is_dir():
            return target
    return None


def test_tests_mirror_the_package_layout():
    """``tests/a/test_b.py`` tests ``flockform/a/b.py`` (or ``b/``), so each module's tests have one home."""
    tests = sorted((ROOT / "tests").rglob("test_*.py"))
    assert tests
    stray = [str(t.relative_to(ROOT / "tests")) for t in tests if str(t.relative_to(ROOT / "tests")) not in CROSS_CUTTING_TESTS and _tested_module(t) is None]
    assert stray == []
    assert all((ROOT / "tests" / name).is_file() for name in CROSS_CUTTING_TESTS)
    folders = {t.parent.relative_to(ROOT / "tests") for t in tests} - {Path(".")}
    assert [str(f) for f in folders if not (SRC / f).is_dir()] == []


# ---------------------------------------------------------------- choice lists


def test_choice_lists_reach_the_cli_help_and_the_docs():
    from typer.testing import CliRunner

    from flockform.cli.app import app
    from flockform.cli.run import set_help

    help_text = set_help()
    shown = " ".join(CliRunner().invoke(app, ["run", "--help"], terminal_width=400).output.replace("│", " ").split())
    docs = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    for key, values in choice_fields().items():
        line = f"{key} = {' | '.join(map(str, values))}"
        assert line in help_text, key
        assert key in shown, key
        cells = ", ".join(f"`{v}`" for v in values)
        assert f"| `{key}` | {cells} |" in docs, key


# ---------------------------------------------------------------- docstrings


def _public_functions():
    """Functions named in a module's ``__all__`` and defined there; CLI commands are documented by ``--help``."""
    from flockform.cli.app import app

    def callbacks(typer_app):
        yield from (c.callback for c in typer_app.registered_commands)
        for group in typer_app.registered_groups:
            yield from callbacks(group.typer_instance)

    commands = set(callbacks(app))
    for name in MODULES:
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", ()):
            obj = getattr(module, attr, None)
            if inspect.isfunction(obj) and obj.__module__ == name and obj not in commands:
                yield f"{name}.{attr}", obj


_SECTION = re.compile(r"^(\w[\w ]*)\n-{3,}\n", re.M)


def _documented_parameters(doc: str) -> list[str] | None:
    """Names in the numpydoc ``Parameters`` section, in order (None without one)."""
    parts = _SECTION.split(inspect.cleandoc(doc))
    sections = dict(zip(parts[1::2], parts[2::2]))
    if "Parameters" not in sections:
        return None
    names: list[str] = []
    for line in sections["Parameters"].splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0]
            names += [n.strip().lstrip("*") for n in head.split(",")]
    return names


@pytest.mark.parametrize("name, func", list(_public_functions()), ids=lambda x: x if isinstance(x, str) else "")
def test_public_function_has_a_numpydoc_docstring_matching_its_signature(name, func):
    doc = inspect.getdoc(func)
    assert doc, f"{name} has no docstring"
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    documented = _documented_parameters(doc)
    if not params:
        assert documented in (None, []), f"{name} documents parameters it does not take"
        return
    assert documented is not None, f"{name} has no Parameters section"
    assert documented == params, f"{name}: docstring lists {documented}, signature has {params}"


def _public_classes():
    """Every class in a module's ``__all__`` that the module defines."""
    for name in MODULES:
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", ()):
            obj = getattr(module, attr, None)
            if inspect.isclass(obj) and obj.__module__ == name:
                yield f"{name}.{attr}", obj


def _undocumented_members(cls) -> list[str]:
    """Public methods and properties a class defines without a docstring."""
    out = []
    for key, value in vars(cls).items():
        if key.startswith("_"):
            continue
        func = value.fget if isinstance(value, property) else getattr(value, "__func__", value)
        if inspect.isfunction(func) and not (func.__doc__ or "").strip():
            out.append(key)
    return out


@pytest.mark.parametrize("name, cls", list(_public_classes()), ids=lambda x: x if isinstance(x, str) else "")
def test_public_class_and_its_public_members_have_docstrings(name, cls):
    assert inspect.getdoc(cls), f"{name} has no docstring"
    assert _undocumented_members(cls) == [], name


# ---------------------------------------------------------------- doctests


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=True, verbose=False)
    assert result.failed == 0
