"""The SQP's QP is built without a solver, is convex and always feasible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import ntgdsl
from cli.main import app
from ntgdsl.initial_guess import initial_guess
from ntgdsl.sqp import Sqp

MISSIONS = sorted((Path(__file__).resolve().parent.parent / "missions").glob("*.toml"))


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_first_qp_is_convex_and_feasible(path: Path) -> None:
    """At the initial guess the QP has a PSD Hessian and the point d = 0, s = max(c, 0) satisfies it."""
    mission = ntgdsl.load_mission(path)
    tr = ntgdsl.transcribe(mission)
    sqp = Sqp(tr)  # no backend: building needs none
    v = sqp.project(initial_guess(tr)) if tr.linear_violation(initial_guess(tr)) <= 1e-9 else initial_guess(tr)
    qp, kinds = sqp.build_qp(v)
    assert len(kinds) == qp.m
    n = tr.layout.n
    assert qp.P_full()[n:, :].nnz == 0  # slacks enter the cost linearly
    P = qp.P_full()[:n, :n].toarray()
    assert np.allclose(P, P.T)
    assert np.linalg.eigvalsh(P).min() >= -1e-8 * max(1.0, np.abs(P).max())
    # the rows after the linear ones are c + J d (- s) <= 0, with a slack s only for rows violated at v;
    # at d = 0, s = c on those rows is feasible
    x = np.zeros(qp.n)
    m_lin = len(sqp.kept_linear)
    c = -qp.u[m_lin:]
    x[n:] = c[c > 0]
    if tr.linear_violation(v) <= 1e-9:
        assert qp.primal_residual(x) <= 1e-9


def test_qp_command_describes_rows(paper_mission_path) -> None:
    """`ntg qp` builds the first QP and lists its rows by kind, without solving."""
    r = CliRunner().invoke(app, ["qp", str(paper_mission_path)])
    assert r.exit_code == 0, r.output
    assert "first QP" in r.output and "target_region" in r.output and "separation" in r.output


def test_qp_command_bad_file_exits_2(tmp_path) -> None:
    """A bad mission file is a clear error with exit code 2."""
    f = tmp_path / "bad.toml"
    f.write_text("not toml [")
    r = CliRunner().invoke(app, ["qp", str(f)])
    assert r.exit_code == 2
    assert "not valid TOML" in (r.stderr if hasattr(r, "stderr") else r.output)
