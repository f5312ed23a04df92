"""The tree keeps its architecture: layered imports, no cycles, small modules and functions, typed core.

The contracts themselves live in ``pyproject.toml`` (``[tool.importlinter]``):
``detector`` <- ``rescue_env`` <- ``agents`` <- the app, the layers inside each
package, the numpy-only detector and the PyBullet-free mission.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("detector", "rescue_env", "agents")
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80
#: A function longer than MAX_FUNCTION_LINES must say why in a comment starting with this.
LONG_FUNCTION_MARK = "# Long function:"
#: Packages the type checker must pass without errors.
TYPED = ("detector", "rescue_env/mission")


def _tool(name: str) -> str:
    path = Path(sys.executable).with_name(name)
    found = str(path) if path.exists() else shutil.which(name)
    if found is None:
        pytest.skip(f"{name} is not installed (pip install -e .[dev])")
    return found


def _sources():
    for package in PACKAGES:
        yield from sorted((ROOT / package).rglob("*.py"))


def test_import_contracts_hold():
    result = subprocess.run(
        [_tool("lint-imports"), "--no-cache"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]


def test_no_module_imports_another_that_imports_it_back():
    grimp = pytest.importorskip("grimp")
    graph = grimp.build_graph(*PACKAGES)
    cycles = []
    for module in sorted(graph.modules):
        for imported in graph.find_modules_directly_imported_by(module):
            if imported != module and graph.chain_exists(importer=imported, imported=module):
                cycles.append((module, imported))
    assert not cycles, f"import cycles (module, imported module): {cycles[:10]}"


def test_modules_and_functions_stay_small():
    too_long = []
    for path in _sources():
        text = path.read_text()
        lines = text.splitlines()
        name = path.relative_to(ROOT)
        if len(lines) > MAX_MODULE_LINES:
            too_long.append(f"{name}: {len(lines)} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                body = lines[node.lineno - 1 : node.end_lineno]
                if length > MAX_FUNCTION_LINES and not any(LONG_FUNCTION_MARK in line for line in body):
                    too_long.append(f"{name}:{node.lineno} {node.name}() {length} lines")
    assert not too_long, "\n".join(too_long)


def test_no_comment_cites_a_file_users_do_not_have():
    cited = [
        f"{path.relative_to(ROOT)}:{k}"
        for path in [
            *_sources(),
            *sorted((ROOT / "tests").rglob("*.py")),
            *sorted((ROOT / "benchmarks").glob("*.py")),
        ]
        for k, line in enumerate(path.read_text().splitlines(), 1)
        if "REFERENCE" + ".md" in line
    ]
    assert not cited, cited


def test_the_core_packages_type_check():
    result = subprocess.run(
        [sys.executable, "-m", "mypy", *TYPED], cwd=ROOT, capture_output=True, text=True, check=False
    )
    if "No module named mypy" in result.stderr:
        pytest.skip("mypy is not installed (pip install -e .[dev])")
    assert result.returncode == 0, result.stdout[-6000:]
