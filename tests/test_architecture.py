"""The layering of docs/architecture.md, checked on the source: import arrows, no imports inside
functions, module sizes, and no docstring that points outside the repository.

model <- ocp <- sim (closed loop) <- sim.study <- sim.cli; codegen is imported only by the NMPC
factory and the CLI. Read from the files' syntax trees, so a violation fails here before any
reader meets it.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("model", "ocp", "codegen", "sim")
#: Which layers a layer may import (itself included).
ALLOWED = {
    "model": {"model"},
    "codegen": {"codegen"},
    "ocp": {"model", "ocp"},
    "sim": {"model", "ocp", "sim"},
    # the campaign engine knows no particular study: nothing of sim.study outside it
    "sim.study.engine": {"model", "ocp", "sim", "sim.study.engine"},
    "sim.study": {"model", "ocp", "sim", "sim.study", "sim.study.engine"},
    "sim.cli": {"model", "ocp", "sim", "sim.study", "sim.study.engine", "sim.cli", "codegen"},
}
#: The modules that may import codegen besides the CLI: the NMPC's factory.
CODEGEN_USERS = {"ocp.nmpc.codegen"}
#: Optional dependencies that may be imported inside a function (where they are used; IPython
#: only exists where a notebook displays a figure).
OPTIONAL = {"distributed", "dask", "IPython"}
MAX_LINES = 500
#: Modules allowed above MAX_LINES, with the reason they are one concern (docs/architecture.md).
LONG_EXCEPTIONS: dict[str, str] = {}


def modules():
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            yield ".".join(parts), path


def layer(module: str) -> str:
    for prefix in ("sim.study.engine", "sim.study", "sim.cli"):
        if module == prefix or module.startswith(prefix + "."):
            return prefix
    return module.split(".")[0]


def project_imports(module: str, tree: ast.AST):
    """(line, imported module) for every import of a project package in ``tree``."""
    pkg = module.split(".")
    is_pkg = False
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + (1 if is_pkg else 0)]
                names = [".".join(base + ([node.module] if node.module else []))]
            else:
                names = [node.module or ""]
        else:
            continue
        for n in names:
            if n.split(".")[0] in PACKAGES:
                yield node.lineno, n


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _imports(module: str, path: Path):
    tree = ast.parse(path.read_text())
    name = module + ".__init__" if _is_package(path) else module
    return list(project_imports(name, tree))


@pytest.mark.parametrize("module,path", list(modules()), ids=lambda v: str(v))
def test_imports_follow_the_layers(module, path):
    mine = layer(module)
    bad = []
    for line, target in _imports(module, path):
        theirs = layer(target)
        if theirs == "codegen" and mine != "codegen" and mine != "sim.cli" \
                and module not in CODEGEN_USERS:
            bad.append(f"line {line}: {target} (codegen is for the NMPC factory and the CLI)")
        elif theirs not in ALLOWED[mine] and theirs != "codegen":
            bad.append(f"line {line}: {target} ({mine} may import {sorted(ALLOWED[mine])})")
    assert not bad, f"{path.relative_to(ROOT)}: " + "; ".join(bad)


def _function_imports(tree: ast.AST):
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, ast.Import):
                    yield node.lineno, [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and not node.level:
                    yield node.lineno, [node.module or ""]
                elif isinstance(node, ast.ImportFrom):
                    yield node.lineno, ["." + (node.module or "")]


@pytest.mark.parametrize("module,path", list(modules()), ids=lambda v: str(v))
def test_no_import_inside_a_function_but_optional_dependencies(module, path):
    tree = ast.parse(path.read_text())
    bad = [f"line {ln}: {', '.join(n)}" for ln, n in _function_imports(tree)
           if not all(x.split(".")[0] in OPTIONAL for x in n)]
    assert not bad, f"{path.relative_to(ROOT)} imports inside functions: " + "; ".join(bad)


@pytest.mark.parametrize("module,path", list(modules()), ids=lambda v: str(v))
def test_modules_stay_short(module, path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES or module in LONG_EXCEPTIONS, \
        f"{path.relative_to(ROOT)} has {n} lines (> {MAX_LINES}); split it by concern"


#: The modules that import by name at run time (``importlib.import_module``, ``__import__``),
#: each with its reason: the command line's one lazy-loading mechanism, and the library's few
#: deliberate ones. Anywhere else an import is a statement at the top of the module.
DYNAMIC_IMPORTERS = {
    "sim.cli.lazy": "the CLI's handlers and help texts named as 'module:attribute'",
    "ocp.registry": "controller factories registered as 'module:function'",
    "sim": "the closed loop's names re-exported on first use (import sim.cli stays light)",
    "sim.io": "the versions of optional packages, if installed",
}


def _dynamic_imports(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = (f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name)
                    else "")
            if name in ("import_module", "__import__"):
                yield node.lineno


@pytest.mark.parametrize("module,path", list(modules()), ids=lambda v: str(v))
def test_only_the_listed_modules_import_by_name(module, path):
    lines = list(_dynamic_imports(ast.parse(path.read_text())))
    assert not lines or module in DYNAMIC_IMPORTERS, \
        f"{path.relative_to(ROOT)} imports by name at lines {lines}; use an import statement " \
        f"(the CLI: sim.cli.lazy)"


def test_the_dynamic_import_check_sees_one():
    tree = ast.parse("import importlib\ndef f():\n    return importlib.import_module('x')\n")
    assert list(_dynamic_imports(tree)) == [3]


#: What the light part of the CLI must not load: the model's and solvers' dependencies, the
#: plots, the studies.
HEAVY = ("casadi", "scipy", "matplotlib", "sim.study", "sim.simulate", "codegen")
LIGHT_CHECK = """
import sys
import sim.cli
from sim.cli import COMMANDS, build_parser, main
for name in COMMANDS:
    if name != "capability":
        build_parser(name)
for argv in (["--version"], ["--help"], ["run", "--t-final", "abc"], ["run", "--contoller", "x"],
             ["frobnicate"]):
    try:
        main(argv)
    except SystemExit:
        pass
print("LOADED:" + " ".join(m for m in HEAVY if m in sys.modules))
"""


def _loaded(prelude: str = "") -> set[str]:
    """Which of HEAVY a fresh interpreter has loaded after ``prelude`` and LIGHT_CHECK."""
    code = f"HEAVY = {HEAVY!r}\n{prelude}\n{LIGHT_CHECK}"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("LOADED:"))
    return set(line[len("LOADED:"):].split())


def test_the_cli_parses_without_the_heavy_modules():
    """Importing sim.cli, building the parsers (but capability's, whose defaults are the
    study's), --help, --version and option errors load none of HEAVY (``run --help`` lists the
    controllers, and so loads ``ocp``)."""
    assert _loaded() == set()


def test_the_light_check_can_fail():
    assert _loaded("import sim.study") >= {"sim.study", "casadi"}


def test_no_docstring_points_outside_the_repository():
    bad = [str(p.relative_to(ROOT)) for _, p in modules() if "DESIGN.md" in p.read_text()]
    assert not bad, f"these point to a DESIGN.md that is not in the repository: {bad}"
    assert (ROOT / "docs" / "architecture.md").is_file()


def test_the_checks_catch_a_violation():
    tree = ast.parse("import sim.study.report\nfrom ..study import report\n"
                     "def f():\n    import numpy\n    import distributed\n")
    got = [t for _, t in project_imports("sim.simulate", tree)]
    assert "sim.study.report" in got and layer(got[0]) == "sim.study"
    assert "sim.study" not in ALLOWED["sim"]
    assert layer("sim.study.engine.campaign") == "sim.study.engine"
    assert "sim.study" not in ALLOWED["sim.study.engine"]
    assert [n for _, n in _function_imports(tree)] == [["numpy"], ["distributed"]]


#: A tracker reference (the word issue and a number): users have never seen the tracker.
TRACKER = re.compile(r"\bissues? +#?\d+", re.IGNORECASE)
#: Where code, its output and its tests live (the golden files hold that output).
SPEAKING = ("model", "ocp", "codegen", "sim", "tests", "benchmarks", "notebooks")
TEXT_SUFFIXES = {".py", ".json", ".csv", ".ipynb", ".md", ".toml", ".txt"}


def tracker_references(root: Path = ROOT) -> list[str]:
    """``path:line`` of every tracker reference in :data:`SPEAKING`."""
    out = []
    for top in SPEAKING:
        for p in sorted((root / top).rglob("*")):
            if p.suffix not in TEXT_SUFFIXES or not p.is_file() or "__pycache__" in p.parts:
                continue
            for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1):
                if TRACKER.search(line):
                    out.append(f"{p.relative_to(root)}:{i}")
    return out


def test_no_tracker_history_in_code_tests_or_output():
    bad = tracker_references()
    assert not bad, f"{len(bad)} tracker references, e.g. {bad[:5]}"


def test_the_tracker_check_sees_one(tmp_path):
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "a.py").write_text('"""Done in ' + "Issue" + ' 12."""\n')
    assert tracker_references(tmp_path) == ["sim/a.py:1"]
