"""The package's face: ``from ntgdsl import …`` gives every public name, resolved on first use."""

from __future__ import annotations

import importlib
import subprocess
import sys

import ntgdsl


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


def test_importing_the_errors_loads_no_solver() -> None:
    heavy = "('numpy', 'scipy', 'cvxpy', 'piqp')"
    code = f"import sys, ntgdsl.errors; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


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
    code = f"import sys, cli.main; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
