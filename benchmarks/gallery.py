"""The viewer gallery: every shipped mission's log as Foxglove Studio shows it, for the docs' gallery page.

Usage: python benchmarks/gallery.py [--viewer ../shared/viewer] [--out docs/gallery] [--jobs 2] [--no-live]
                                    [MISSION.toml ...]

Per mission (default every ``missions/*.toml``): solve it, write its MCAP log and the layout ``ntg layout`` builds
from the log, and take the headless viewer's pictures (``shot.sh``: Foxglove Studio 1.48 in chromium) at the plan's
start, middle and end, at the viewer's 1600 x 1000 px (downscaled, the labels lost letters). Then two live views
(``live_shot.sh``): ``ntg solve --live`` of the paper mission and ``ntg simulate --live`` of the pop-up threat, each
two pictures on one connection, which must differ (the scene moves). Writes the pictures to ``--out`` and the page
``docs/gallery.md``. Exits 1 if a picture's page logged a console error (the count ``shot.sh`` prints), a shot
failed, or a live view's two pictures are the same; the page is written either way, so what failed can be looked
at.

Needs the viewer set up once (``../shared/viewer/setup.sh``, about a minute); takes about 45 s a picture (two at a
time with ``--jobs 2``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from PIL import Image

import ntgdsl
from ntgdsl.io.mcap_ import foxglove_layout, log_layout, write_mcap

ROOT = Path(__file__).resolve().parents[1]
EPOCH = dt.datetime(2026, 1, 1, tzinfo=dt.UTC)
"""Mission time 0 in an ntg log."""
OFFLINE = (
    r"\[error\] Failed to load resource: net::ERR_NAME_NOT_RESOLVED|\[reqfail\] https?://\S+ net::ERR_NAME_NOT_RESOLVED"
)
"""The console lines (as the viewer's driver writes them, each counted as an error) of a resource on another host
that a machine without a network cannot look up (the Map panel's tiles): not counted as the log's errors, but said
on the page."""


@dataclass
class Shot:
    """One picture: what it shows and how taking it went."""

    mission: str
    moment: str
    t: float
    png: Path
    errors: int = -1
    """Console errors of the viewer's page (-1: the shot failed), less :attr:`offline`."""
    offline: int = 0
    """Console errors that were map tiles the viewer could not fetch (:data:`OFFLINE`: no network here)."""
    message: str = ""


def seek(t: float) -> str:
    """The viewer's RFC 3339 seek time of mission time t [s]."""
    return (EPOCH + dt.timedelta(seconds=t)).isoformat().replace("+00:00", "Z")


def take(viewer: Path, log: Path, layout: Path, shot: Shot) -> Shot:
    """Take ``shot`` of ``log`` with ``layout``; save it (as the viewer drew it); read its console error count."""
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "shot.png"
        args = ["sh", str(viewer / "shot.sh"), str(log), str(raw), seek(shot.t) if shot.t > 0 else "", str(layout)]
        run = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, check=False)
        found = re.search(r"(\d+) console lines \((\d+) errors?\)", run.stdout + run.stderr)
        if run.returncode != 0 or not raw.exists() or found is None:
            shot.message = (run.stdout + run.stderr).strip()[-2000:]
            return shot
        shot.errors = int(found.group(2))
        if shot.errors:
            console = raw.with_suffix(".console.txt")
            text = console.read_text(errors="replace") if console.exists() else ""
            offline = len(re.findall(OFFLINE, text))
            # a geographic log's Map panel asks for map tiles, which this machine cannot fetch: not the log's fault
            shot.errors -= offline
            shot.offline = offline
            shot.message = text[:2000] if shot.errors else ""
        shot.png.parent.mkdir(parents=True, exist_ok=True)
        Image.open(raw).save(shot.png, optimize=True)
    return shot


def mission_shots(mission_path: Path, out: Path, work: Path) -> tuple[list[Shot], Path, Path, str]:
    """Solve a mission, log it, build its layout; the shots to take (start, middle, end) and a caption."""
    sol = ntgdsl.solve(mission_path)
    name = mission_path.stem
    log = write_mcap(sol, work / f"{name}.mcap")
    layout = work / f"{name}.json"
    layout.write_text(json.dumps(log_layout(log)))
    h = float(sol.horizon)
    shots = [
        Shot(name, moment, t, out / f"{name}-{moment}.png")
        for moment, t in (("start", 0.0), ("middle", h / 2), ("end", max(h - 0.1, 0.0)))
    ]
    robots = ", ".join(r.name for r in sol.mission.robots)
    caption = (
        f"{counted(len(sol.mission.robots), 'robot')} ({robots}), {counted(len(sol.mission.targets), 'target')}, "
        f"{counted(len(sol.mission.zones), 'zone')}; {sol.status.value}, cost {sol.cost:.6g}, horizon {h:.2f} s"
    )
    return shots, log, layout, caption


def counted(n: int, noun: str) -> str:
    """``n`` and the noun, plural unless n is 1 ("1 zone", "2 zones")."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


LIVE_VIEWS = (
    ("solve", ROOT / "missions" / "lian_murray_2003.toml"),
    ("simulate", ROOT / "missions" / "popup_threat.toml"),
)
"""The live views shot: ``ntg solve --live`` of the paper mission and ``ntg simulate --live`` of the pop-up threat."""


def live_view(viewer: Path, out: Path, work: Path, command: str, mission: Path) -> tuple[list[Path], str]:
    """``ntg COMMAND MISSION --live``, shot twice on one connection, 6 s of wall time apart; (pictures, what went
    wrong)."""
    ntg = shutil.which("ntg") or "ntg"
    layout = work / f"live-{command}.json"
    layout.write_text(json.dumps(foxglove_layout(ntgdsl.load_mission(mission))))
    port = 8800 if command == "solve" else 8801
    server = subprocess.Popen(
        [ntg, command, str(mission), "-o", str(work / f"live-{command}.mcap"), "--live", str(port), "--linger", "60"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
    )
    try:
        raw = work / f"live-{command}.png"
        run = subprocess.run(
            ["sh", str(viewer / "live_shot.sh"), str(port), str(raw), str(layout), "6000"],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env={**os.environ, "AGAIN_MS": "6000"},
            check=False,
        )
    finally:
        server.terminate()
        server.wait(timeout=30)
    pictures = [raw, raw.with_name(f"live-{command}-2.png")]
    if run.returncode != 0 or not all(p.exists() for p in pictures):
        return [], (run.stdout + run.stderr).strip()[-2000:]
    found = re.search(r"\((\d+) errors?\)", run.stdout + run.stderr)
    errors = int(found.group(1)) if found else 0
    digests = {hashlib.sha256(p.read_bytes()).hexdigest() for p in pictures}
    saved = []
    for i, p in enumerate(pictures):
        target = out / f"live-{command}-{i + 1}.png"
        Image.open(p).save(target, optimize=True)
        saved.append(target)
    problem = "" if len(digests) == 2 else "the two pictures are the same: the scene did not move"
    if errors:
        problem = (problem + "; " if problem else "") + f"{errors} console errors"
    return saved, problem


def page(out: Path, captions: dict[str, str], shots: list[Shot], live: list[Path]) -> str:
    """The gallery page (Markdown): per mission its caption and its three pictures, then the live view."""
    rel = os.path.relpath(out, ROOT / "docs")
    lines = [
        "# Gallery",
        "",
        "Every shipped mission's log as Foxglove Studio 1.48 shows it with the layout `ntg layout LOG` builds: the",
        "map (paths, targets, keep-out zones, robots with their separation discs), the SQP's cost and violation per",
        "iteration, every robot's speed and the activity log; at the plan's start, middle and end. Made by",
        "`python benchmarks/gallery.py` (the headless viewer of the project's tools), which fails on any console",
        "error of the viewer's page, but for map tiles it cannot fetch: this machine has no network, so a geographic",
        "mission's Map panel (beside the log) shows its robots' paths on an empty map.",
        "",
    ]
    for name, caption in captions.items():
        lines += [f"## {name}", "", caption, ""]
        for s in (s for s in shots if s.mission == name):
            status = "" if s.errors == 0 else " (shot failed)" if s.errors < 0 else f" ({s.errors} console errors)"
            status += " (the map tiles not fetched: no network here)" if s.offline else ""
            lines += [
                f"![{name} at the {s.moment}, t = {s.t:.1f} s]({rel}/{s.png.name})",
                "",
                f"*{s.moment.capitalize()}: t = {s.t:.1f} s{status}.*",
                "",
            ]
    if live:
        lines += [
            "## Live views",
            "",
            "`ntg solve missions/lian_murray_2003.toml --live` and `ntg simulate missions/popup_threat.toml --live`,",
            "each seen in the viewer twice on one connection, 6 s of wall time apart (the plots' clocks are mission",
            "time): the robots move between the two pictures.",
            "",
        ]
        lines += [f"![{p.stem}]({rel}/{p.name})" for p in live] + [""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("missions", nargs="*", type=Path, default=sorted((ROOT / "missions").glob("*.toml")))
    ap.add_argument("--viewer", type=Path, default=ROOT.parent / "shared" / "viewer")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "gallery")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-live", action="store_true", help="leave out the live view")
    args = ap.parse_args()
    if not (args.viewer / "shot.sh").exists():
        print(f"gallery: no viewer at {args.viewer} (its setup.sh sets it up)", file=sys.stderr)
        return 2
    out = args.out.resolve()
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        todo, captions = [], {}
        for m in args.missions:
            shots, log, layout, captions[m.stem] = mission_shots(m.resolve(), out, work)
            todo += [(log, layout, s) for s in shots]
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            done = list(pool.map(lambda job: take(args.viewer.resolve(), *job), todo))
        for s in done:
            print(f"{s.mission} {s.moment} (t = {s.t:.1f} s): " + ("failed" if s.errors < 0 else f"{s.errors} errors"))
            if s.errors != 0:
                failures.append(f"{s.mission} {s.moment}: {s.message}")
        live: list[Path] = []
        for command, mission in () if args.no_live else LIVE_VIEWS:
            pictures, problem = live_view(args.viewer.resolve(), out, work, command, mission)
            live += pictures
            print(f"live view of ntg {command}: " + (problem or "two pictures, the scene moved"))
            if problem:
                failures.append(f"live view of ntg {command}: {problem}")
    (ROOT / "docs" / "gallery.md").write_text(page(out, captions, done, live) + "\n", encoding="utf-8")
    for f in failures:
        print(f, file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
