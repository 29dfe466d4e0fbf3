"""Lint, format and the import contracts of shared/STYLE.md, run as part of the tests."""

import shutil
import subprocess
from pathlib import Path

import pytest
from helpers import BIN

ROOT = Path(__file__).resolve().parents[1]


def run(tool: str, *args: str) -> subprocess.CompletedProcess:
    exe = BIN / tool if (BIN / tool).exists() else shutil.which(tool)
    if exe is None:
        pytest.fail(f"{tool} is not installed; install the dev extras (see README)")
    return subprocess.run([str(exe), *args], cwd=ROOT, capture_output=True, text=True)


def test_ruff_lint_is_clean():
    result = run("ruff", "check", ".")
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_format_is_clean():
    result = run("ruff", "format", "--check", ".")
    assert result.returncode == 0, result.stdout + result.stderr


def test_dockerfile_passes_hadolint():
    result = run("hadolint", "Dockerfile")
    assert result.returncode == 0, result.stdout + result.stderr


def test_import_contracts_hold_and_no_module_imports_itself_round_a_circle():
    result = run("lint-imports")
    assert result.returncode == 0, result.stdout + result.stderr
    assert import_circles("reacher_agent", "unity_env", "benchmarks") == []


def import_circles(*packages: str) -> list[list[str]]:
    """Every set of two modules or more that import each other round a circle (the strongly
    connected sets of the import graph, imports for annotations alone not counted)."""
    import grimp

    graph = grimp.build_graph(*packages, exclude_type_checking_imports=True)
    edges = {m: graph.find_modules_directly_imported_by(m) for m in graph.modules}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(module: str) -> None:  # Tarjan's strongly connected components
        index[module] = low[module] = len(index)
        stack.append(module)
        for other in edges[module]:
            if other not in index:
                visit(other)
                low[module] = min(low[module], low[other])
            elif other in stack:
                low[module] = min(low[module], index[other])
        if low[module] == index[module]:
            component = []
            while True:
                top = stack.pop()
                component.append(top)
                if top == module:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for module in sorted(edges):
        if module not in index:
            visit(module)
    return circles


def test_no_module_is_over_400_lines():
    sizes = {
        str(path.relative_to(ROOT)): len(path.read_text().splitlines())
        for folder in ("reacher_agent", "unity_env", "benchmarks", "tests", "scripts")
        for path in (ROOT / folder).rglob("*.py")
    }
    assert len(sizes) > 40
    assert {name: n for name, n in sizes.items() if n > 400} == {}


def test_the_package_shows_its_families_not_a_heap_of_modules():
    # the families are subpackages (training, deploy, sweeps, ...): at most 8 modules beside them
    top = sorted(p.name for p in (ROOT / "reacher_agent").glob("*.py") if p.name != "__init__.py")
    assert len(top) <= 8, top
    # the benchmarks by kind (timings, studies, report, the records): at most 6 files beside them
    loose = sorted(p.name for p in (ROOT / "benchmarks").iterdir() if p.is_file())
    assert len(loose) <= 6, loose
