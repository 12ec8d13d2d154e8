"""The example missions that ship with ntg: the repository's ``missions/`` folder, installed as ``ntgdsl.examples``.

:func:`examples` lists them by name (a file's stem), :func:`example` finds one, :func:`summary` is the first line
of its header comment, and :func:`copy_examples` writes them (with the events files they use) into a folder.
"""

from __future__ import annotations

import difflib
import os
import shutil
from importlib import resources
from pathlib import Path

EVENTS = "events"
"""The sub-folder of the events files (``ntg simulate --events``) some examples use."""


def examples_dir() -> Path:
    """The folder of the example missions: inside the installed package, or the repository's ``missions/`` for a
    checkout (an editable install maps the package there without a folder of that name)."""
    installed = Path(str(resources.files("ntgdsl"))) / "examples"
    if installed.is_dir():
        return installed
    return Path(__file__).resolve().parents[2] / "missions"


def examples() -> dict[str, Path]:
    """Every example mission: name (the file's stem) -> its file, by name."""
    folder = examples_dir()
    return {p.stem: p for p in sorted(folder.glob("*.toml"))} if folder.is_dir() else {}


def example(name: str) -> Path | None:
    """The example mission called ``name`` (with or without ``.toml``), or None."""
    return examples().get(name.removesuffix(".toml"))


def close_examples(name: str, n: int = 3) -> list[str]:
    """The names of up to ``n`` examples that look like ``name`` (a mistyped or misplaced mission file)."""
    return difflib.get_close_matches(Path(name).stem, list(examples()), n=n, cutoff=0.6)


def summary(path: Path) -> str:
    """The first line of a mission file's header comment ('' without one)."""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
        if line.strip():
            break
    return ""


def copy_examples(folder: str | os.PathLike[str], overwrite: bool = False) -> list[Path]:
    """Copy every example mission, the files they read (GeoJSON zones) and the events files into ``folder`` (made
    if needed); the files written.

    A file already there is kept unless ``overwrite``: the list says what was written. Each file is written next to
    its place and then renamed, so no half-written mission is left behind.
    """
    target = Path(folder)
    source = examples_dir()
    written = []
    data = sorted(source.glob("*.geojson"))
    for path in [*examples().values(), *data, *sorted((source / EVENTS).glob("*.toml"))]:
        dest = target / path.relative_to(source)
        if dest.exists() and not overwrite:
            continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        part = dest.with_name(dest.name + ".part")
        shutil.copyfile(path, part)
        part.replace(dest)
        written.append(dest)
    return written


__all__ = ["EVENTS", "close_examples", "copy_examples", "example", "examples", "examples_dir", "summary"]
