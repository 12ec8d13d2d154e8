"""The manual: the docs site builds with every warning an error, the README stays a front page, the changelog names
this version."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None and not os.environ.get("CI"), reason="mkdocs (the docs extra)"
)
@pytest.mark.slow
def test_the_docs_site_builds_strictly_with_the_api_reference(tmp_path: Path) -> None:
    site = tmp_path / "site"
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    pages = sorted(p.parent.name for p in site.rglob("index.html") if p.parent != site)
    assert len(pages) >= 6, pages
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    assert 'id="ntgdsl.solve.solve"' in api and "Plan a mission." in api
    # the mission language's reference is generated from the schema: every key of a target is there
    mission = (site / "mission" / "index.html").read_text(encoding="utf-8")
    for key in ("position", "radius", "min_duration", "max_input", "separation", "time_limit"):
        assert f"<code>{key}</code>" in mission, key
    assert not (site / "hooks.py").exists()


def test_the_readme_is_a_front_page_with_the_two_commands() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").strip().splitlines()[-1]
    assert ci.strip() in text  # the test command, exactly as .ci/run runs it
    assert "git clone" in text and "python3 -m venv .venv" in text
    assert "ntg solve missions/lian_murray_2003.toml" in text


def test_the_changelog_names_this_version() -> None:
    version = importlib.metadata.version("ntg")
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert re.search(rf"^## \[{re.escape(version)}\] - \d{{4}}-\d{{2}}-\d{{2}}$", text, re.M)
