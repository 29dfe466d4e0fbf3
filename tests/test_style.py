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


def test_import_contracts_hold():
    result = run("lint-imports")
    assert result.returncode == 0, result.stdout + result.stderr


def test_no_module_of_the_packages_is_over_400_lines():
    sizes = {
        str(path.relative_to(ROOT)): len(path.read_text().splitlines())
        for package in ("reacher_agent", "unity_env")
        for path in (ROOT / package).rglob("*.py")
    }
    assert len(sizes) > 40
    assert {name: n for name, n in sizes.items() if n > 400} == {}


def test_the_package_shows_its_families_not_a_heap_of_modules():
    # the families are subpackages (training, deploy, sweeps, ...): at most 8 modules beside them
    top = sorted(p.name for p in (ROOT / "reacher_agent").glob("*.py") if p.name != "__init__.py")
    assert len(top) <= 8, top
