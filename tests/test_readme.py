"""The Python examples of the README and the docs pages, as a user copies them: each runs as it stands, and
type-checks under ``mypy --strict`` against the installed package (the library's own modules are checked by ``mypy``
in ``.ci/run`` with the project's settings; here only the user's code is judged, as for an installed wheel); and the
README's missions solve."""

from __future__ import annotations

import os
import re
import runpy
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def readme_blocks() -> list[str]:
    """Every ```python block of the README and of the docs pages, in order."""
    return [b for page in PAGES for b in re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), re.S)]


@pytest.fixture
def blocks(tmp_path: Path) -> list[Path]:
    """The README's blocks as files in a scratch folder that sees the repository's missions."""
    (tmp_path / "missions").symlink_to(ROOT / "missions")
    out = []
    for i, code in enumerate(readme_blocks()):
        path = tmp_path / f"readme_block_{i}.py"
        path.write_text(code, encoding="utf-8")
        out.append(path)
    return out


def test_the_readme_has_python_examples() -> None:
    assert len(readme_blocks()) >= 2


@pytest.mark.slow
def test_every_readme_example_runs(blocks: list[Path], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(blocks[0].parent)
    for path in blocks:
        runpy.run_path(str(path), run_name="__main__")
    assert (blocks[0].parent / "bridge.png").stat().st_size > 0  # the modeling example's picture (docs)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("mypy") is None and not os.environ.get("CI"), reason="mypy (the test extra)")
def test_every_readme_example_passes_mypy_strict(blocks: list[Path], tmp_path: Path) -> None:
    """With the project's settings (the pydantic plugin) and with none at all (a user's bare ``mypy --strict``)."""
    plain = tmp_path / "plain.ini"
    plain.write_text("[mypy]\n", encoding="utf-8")
    for config in ([], ["--config-file", str(plain)]):
        run = subprocess.run(
            [sys.executable, "-m", "mypy", "--strict", "--follow-imports=silent", "--no-incremental", *config]
            + [str(b) for b in blocks],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=False,
        )
        assert run.returncode == 0, (config, run.stdout + run.stderr)
        assert "Success: no issues found in" in run.stdout


def test_every_readme_mission_solves_and_verifies() -> None:
    """The README's TOML blocks are missions as a user would save them: valid, solved, and verified."""
    import ntgdsl

    blocks = re.findall(r"```toml\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), re.S)
    assert blocks
    for text in blocks:
        plan = ntgdsl.solve(ntgdsl.loads_mission(text, source="README.md"))
        assert plan.converged and ntgdsl.verify(plan).ok
        first, second = (s for rp in plan.robots() for s in rp.segments if s.name == "look")
        assert first.end < second.start  # r1.look before r2.look
