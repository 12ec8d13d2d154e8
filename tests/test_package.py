"""The package's face: ``from ntgdsl import …`` gives every public name, resolved on first use."""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import ntgdsl

REPO = Path(__file__).resolve().parents[1]


def test_all_lists_exactly_the_exports() -> None:
    """``__all__`` (what type checkers and ``import *`` see) and the lazy table name the same things."""
    assert ntgdsl.__all__ == sorted(ntgdsl._EXPORTS)


def test_every_export_resolves_to_its_defining_module() -> None:
    for name, module in ntgdsl._EXPORTS.items():
        value = getattr(ntgdsl, name)
        assert getattr(value, "__module__", module) == module, name


def test_solve_stays_the_function_once_its_module_is_imported() -> None:
    importlib.import_module("ntgdsl.solve")  # the submodule named like the function
    assert callable(ntgdsl.solve) and ntgdsl.solve.__name__ == "solve"
    importlib.import_module("ntgdsl.verify")  # a subpackage named like a function
    importlib.import_module("ntgdsl.verify.checks")
    assert callable(ntgdsl.verify) and ntgdsl.verify.__module__ == "ntgdsl.verify.checks"


def test_importing_the_errors_loads_no_solver() -> None:
    heavy = "('numpy', 'scipy', 'cvxpy', 'piqp')"
    code = f"import sys, ntgdsl.errors; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.slow
def test_the_command_line_starts_without_the_solver() -> None:
    """``ntg --help`` builds the app only: no transcription, plan, sparse algebra, plotting or QP backend is imported
    (the CLI's modules and the ones they load at start-up name those types for type checkers only)."""
    heavy = [
        "ntgdsl.transcription.transcription",
        "ntgdsl.solution.solution",
        "scipy.sparse",
        "matplotlib.pyplot",
        "cvxpy",
        "piqp",
    ]
    code = f"import sys, ntg_cli.main; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_packaged_modules_are_the_packages_on_disk() -> None:
    """pyproject's explicit package list (needed to install cli/ as ntg_cli) misses no package of the library."""
    import tomllib

    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    on_disk = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "ntgdsl").rglob("__init__.py")}
    assert set(config["packages"]) == on_disk | {"ntgdsl.examples", "ntgdsl.examples.events", "ntg_cli"}
    assert config["package-dir"] == {"ntg_cli": "cli", "ntgdsl.examples": "missions"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A wheel built from this checkout (by ``python -m build``, in an isolated environment)."""
    out = tmp_path_factory.mktemp("wheel")
    # from a copy of the sources, so that the build's own folders (build/, *.egg-info) stay out of the checkout
    src = out / "src"
    skip = shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__", ".*_cache", "logs", "site")
    shutil.copytree(REPO, src, ignore=skip)
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--outdir", str(out), str(src)], capture_output=True, check=True
    )
    (found,) = out.glob("ntg-*.whl")
    return found


@pytest.mark.slow
def test_the_wheel_has_the_license_the_examples_and_no_top_level_cli(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"ntgdsl", "ntg_cli", wheel.name.split("-py3")[0] + ".dist-info"}
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    examples = [n for n in names if n.startswith("ntgdsl/examples/") and n.endswith(".toml")]
    assert len([n for n in examples if n.count("/") == 2]) >= 6
    assert "ntgdsl/examples/events/popup_threat.events.toml" in names
    assert "ntgdsl/py.typed" in names and "ntg_cli/main.py" in names


@pytest.mark.slow
def test_the_installed_wheel_runs_from_an_empty_folder(wheel: Path, tmp_path: Path) -> None:
    """Installed (its files only; the dependencies are this environment's) and run away from the checkout:
    ``--version``, ``examples --copy``, and the copied paper mission solved."""
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)], check=True
    )
    work = tmp_path / "empty"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}

    def ntg(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "ntg_cli.main", *args], cwd=work, env=env, capture_output=True, text=True
        )

    where = subprocess.run(
        [sys.executable, "-c", "import ntgdsl, ntg_cli; print(ntgdsl.__file__, ntg_cli.__file__)"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert all(Path(p).is_relative_to(site) for p in where), where
    version = importlib.metadata.version("ntg")
    assert ntg("--version").stdout.strip() == f"ntg {version}"
    copied = ntg("examples", "--copy", "ex")
    assert copied.returncode == 0, copied.stderr
    assert len(list((work / "ex").glob("*.toml"))) >= 6 and (work / "ex" / "events").is_dir()
    solved = ntg("solve", "ex/lian_murray_2003.toml", "--no-log", "--json")
    assert solved.returncode == 0, solved.stderr
    assert '"status": "converged"' in solved.stdout
    by_name = ntg("solve", "unicycle_patrol", "--no-log", "--json")
    assert by_name.returncode == 0 and '"mission": "unicycle_patrol"' in by_name.stdout
