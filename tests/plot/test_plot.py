"""Pictures of a plan: map and timeline from a Solution, from an MCAP log, and through `ntg plot`."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import matplotlib
import pytest
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl.errors import MissionError
from ntgdsl.io.mcap_ import McapLog, read_mcap, write_mcap
from ntgdsl.mission import load_mission
from ntgdsl.plot.picture import default_times, plot_log, plot_solution
from ntgdsl.solution.solution import Solution
from ntgdsl.solve import solve

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "missions" / "lian_murray_2003.toml"
runner = CliRunner()


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> tuple[Solution, Path]:
    """The paper mission solved with piqp and logged."""
    sol = solve(load_mission(PAPER), "piqp")
    return sol, write_mcap(sol, tmp_path_factory.mktemp("plot") / "lian_murray_2003.mcap")


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) [px] of a PNG file, after checking its signature and IHDR chunk."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    assert data[12:16] == b"IHDR"
    w, h = struct.unpack(">II", data[16:24])
    assert data.rstrip(b"\x00")[-8:-4] == b"IEND"
    return w, h


def _svg_text(path: Path) -> str:
    return re.sub(r"\s+", " ", path.read_text(encoding="utf-8"))


@pytest.mark.slow
def test_plot_solution_writes_a_png(paper, tmp_path: Path) -> None:
    """plot_solution writes a valid, non-empty PNG (parent directories created)."""
    sol, _ = paper
    out = plot_solution(sol, tmp_path / "a" / "plan.png", at=[17.45, 26.5])
    w, h = png_size(out)
    assert w > 800 and h > 800 and out.stat().st_size > 20_000


@pytest.mark.slow
def test_plot_shows_targets_relations_activities_and_positions(paper, tmp_path: Path) -> None:
    """The figure names every target, robot base and activity, both relations, and annotates positions at the chosen
    times."""
    sol, _ = paper
    with matplotlib.rc_context({"svg.fonttype": "none"}):  # keep text as text
        out = plot_solution(sol, tmp_path / "plan.svg", at=[17.45, 26.5])
    svg = _svg_text(out)
    for name in ("a", "b", "c", "d", "e"):
        assert f">{name}<" in svg, name
    for name in (
        "look_a",
        "look_b",
        "strike_c",
        "strike_b",
        "hold_d",
        "patrol_e",
        "uav1 base",
        "before",
        "equals",
        "Activity timeline",
        "transit",
        "action",
    ):
        assert name in svg, name
    pos = sol.sample([17.45])
    x, y = pos["uav1"]["x"][0], pos["uav1"]["y"][0]
    assert f"t = 17.45 s, uav1 = ({x:.1f}, {y:.1f})" in svg
    assert svg.count("t = 26.50 s, ") == 3


@pytest.mark.slow
def test_plot_log_matches_the_solution(paper, tmp_path: Path) -> None:
    """plot_log draws from the log alone; positions at ticks equal the solution's."""
    sol, path = paper
    log = read_mcap(path)
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        out = plot_log(log, tmp_path / "log.svg", at=[17.4])
    svg = _svg_text(out)
    p = sol.sample([17.4])["uav2"]
    assert f"t = 17.40 s, uav2 = ({p['x'][0]:.1f}, {p['y'][0]:.1f})" in svg
    assert "before" in svg and "equals" in svg
    png_size(plot_log(log, tmp_path / "log.png"))


@pytest.mark.slow
def test_plot_log_without_a_usable_mission_still_draws(paper, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """If the stored mission TOML is unusable, the paths and timeline are still drawn (no relations)."""
    _, path = paper
    log = read_mcap(path)

    def broken(self, without_user_terms=False):  # noqa: ANN001, ANN202
        raise MissionError(str(path), [])

    monkeypatch.setattr(McapLog, "mission", broken)
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        svg = _svg_text(plot_log(log, tmp_path / "x.svg"))
    assert "look_b" in svg and "equals" not in svg


def test_default_times_are_mid_mission_and_end(paper) -> None:
    """Without --at, positions are marked mid-mission and at the horizon."""
    sol, _ = paper
    assert default_times(sol.horizon) == [round(sol.horizon / 2, 2), sol.horizon]


@pytest.mark.parametrize("at", [[-1.0], [float("nan")], [float("inf")]])
def test_plot_rejects_bad_times(paper, tmp_path: Path, at: list[float]) -> None:
    """Negative or non-finite times are a ValueError; nothing is written."""
    sol, _ = paper
    with pytest.raises(ValueError, match="times"):
        plot_solution(sol, tmp_path / "x.png", at=at)
    assert not (tmp_path / "x.png").exists()


@pytest.mark.slow
def test_cli_plot_from_mcap(paper, tmp_path: Path) -> None:
    """`ntg plot FILE.mcap -o out.png --at 17.45,26.5` writes a valid PNG."""
    _, path = paper
    out = tmp_path / "from_log.png"
    r = runner.invoke(app, ["plot", str(path), "-o", str(out), "--at", "17.45,26.5"])
    assert r.exit_code == 0, r.output
    assert f"wrote {out}" in r.stdout
    w, h = png_size(out)
    assert w > 0 and h > 0 and out.stat().st_size > 0


@pytest.mark.slow
def test_cli_plot_from_toml_solves_first(tmp_path: Path) -> None:
    """`ntg plot MISSION.toml -o out.png` solves the mission (piqp) and writes a valid PNG."""
    out = tmp_path / "from_toml.png"
    r = runner.invoke(app, ["plot", str(PAPER), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert png_size(out)[0] > 0


@pytest.mark.parametrize(
    "case",
    ["missing_mcap", "junk_mcap", "bad_suffix", "bad_at", "negative_at", "bad_output", "bad_toml", "bad_backend"],
)
def test_cli_plot_bad_input_exits_2(paper, tmp_path: Path, case: str) -> None:
    """Bad input to `ntg plot` exits 2 with a message, and writes no image."""
    _, path = paper
    out = tmp_path / "out.png"
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x00" * 100)
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text("[mission]\nname = 'x'\n[[robots]]\nname = 'r'\n")
    args = {
        "missing_mcap": [str(tmp_path / "missing.mcap"), "-o", str(out)],
        "junk_mcap": [str(junk), "-o", str(out)],
        "bad_suffix": [str(REPO / "pyproject.toml").replace(".toml", ".txt"), "-o", str(out)],
        "bad_at": [str(path), "-o", str(out), "--at", "17.45,soon"],
        "negative_at": [str(path), "-o", str(out), "--at", "-1"],
        "bad_output": [str(path), "-o", str(tmp_path / "out.gif")],
        "bad_toml": [str(bad_toml), "-o", str(out)],
        "bad_backend": [str(PAPER), "-o", str(out), "--backend", "no_such_backend"],
    }[case]
    r = runner.invoke(app, ["plot", *args])
    assert r.exit_code == 2, r.output
    assert "error" in r.stderr
    assert not out.exists()


# --------------------------------------------------------------------------- any team size (issue 20)

DATA = REPO / "tests" / "data"
PICTURES = {  # name -> (how to get the plan, --at times; None: the defaults)
    "paper": ("paper", [17.45, 26.5]),
    "mixed4_six_times": (DATA / "mixed4.toml", [5.0, 10.0, 15.0, 20.0, 25.0, 30.0]),
    "formation": (REPO / "missions" / "formation.toml", [8.0, 16.0, 28.0]),
    "infeasible": (DATA / "infeasible.toml", [6.0, 13.0]),
    "swap16": (16, None),
    "swap64": (64, None),
}


@pytest.fixture(scope="module")
def plans(paper) -> dict[str, Solution]:
    """The plans the issue asks to look at: solved missions, and swaps of 16 and 64 robots at their initial guess."""
    from unsolved import guessed

    from ntgdsl.mission.scenarios import swap

    out = {}
    for name, (src, _) in PICTURES.items():
        if src == "paper":
            out[name] = paper[0]
        elif isinstance(src, int):
            out[name] = guessed(swap(src))
        else:
            out[name] = solve(load_mission(src), "piqp")
    return out


@pytest.fixture(scope="module")
def drawn(plans, tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[str, list[str]]]:
    """Each picture drawn once, as SVG with its text kept as text, with warnings as errors: the SVG text and
    what matplotlib logged at WARNING or above (a warning raised fails the drawing itself)."""
    import logging
    import warnings

    class Keep(logging.Handler):
        def __init__(self) -> None:
            super().__init__(logging.WARNING)
            self.lines: list[str] = []

        def emit(self, record: logging.LogRecord) -> None:
            self.lines.append(record.getMessage())

    out = {}
    folder = tmp_path_factory.mktemp("pictures")
    mpl_log = logging.getLogger("matplotlib")
    for name, (_, at) in PICTURES.items():
        keep = Keep()
        mpl_log.addHandler(keep)
        try:
            with warnings.catch_warnings(), matplotlib.rc_context({"svg.fonttype": "none"}):
                warnings.simplefilter("error")
                svg = _svg_text(plot_solution(plans[name], folder / f"{name}.svg", at=at))
        finally:
            mpl_log.removeHandler(keep)
        out[name] = (svg, keep.lines)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PICTURES))
def test_pictures_raise_no_matplotlib_warning(drawn, name: str) -> None:
    """The paper mission, 4 mixed robots at 6 times, a formation, an infeasible plan and swaps of 16 and 64
    robots draw without any warning (warnings are errors there) and without matplotlib logging one."""
    svg, logged = drawn[name]
    assert logged == []
    assert svg.startswith("<?xml") and "Activity timeline" in svg


def test_a_large_team_has_no_per_robot_legend_but_named_paths(drawn) -> None:
    """64 robots: no legend entry per robot, every path named at its end, coordinates left out and the page says so."""
    svg, _ = drawn["swap64"]
    assert "(thick: action)" in svg and "r5 (thick: action)" not in svg
    assert "64 robots' paths" in svg
    named = sum(svg.count(f">r{i}<") >= 2 for i in range(64))  # at its path's end and on its timeline row
    assert named >= 60, named
    assert "are not labelled" in svg and "ntg export" in svg


def test_four_robots_six_times_labels_stay_apart(plans, drawn) -> None:
    """4 robots at 6 times: one label per robot and place (a parked robot lists its times), every marked time
    labelled once along the timeline, the relations named, target and zone names shown."""
    sol = plans["mixed4_six_times"]
    svg, _ = drawn["mixed4_six_times"]
    for t in (5, 10, 15, 20, 25, 30):
        assert svg.count(f">{t:.2f} s<") == 1, t  # the timeline's label of that time
    for name in ("meets", "equals", "before", "t1", "t2", "t3", "t4", "sam"):
        assert f">{name}<" in svg, name
    labels = re.findall(r"t = ([0-9., ]+) s, (uav\d) = \(", svg)
    assert len({r for _, r in labels}) == 4
    assert len(labels) == len(set(labels))  # no stacked duplicates
    finished = [r for r in sol.robots() if r.segments[-1].end < 25.0]
    assert finished
    for r in finished:  # parked at 25 and 30 s: one label for both times
        assert any(r.name == who and "25.00" in ts and "30.00" in ts for ts, who in labels), r.name


def test_formation_and_violations_are_drawn(plans, drawn) -> None:
    """A formation's member links are in the legend at the marked times; an infeasible plan's worst violation is
    marked V1 on the map and the timeline and listed in mission terms."""
    svg, _ = drawn["formation"]
    assert "formation 'wedge': member links at the marked times" in svg and ">wedge<" in svg
    sol = plans["infeasible"]
    assert not sol.converged and sol.result.violations
    svg, _ = drawn["infeasible"]
    assert svg.count(">V1<") >= 2  # map and timeline
    assert "V1 " + sol.result.violations[0].split(":")[0] in svg  # whitespace collapsed


def test_timeline_rows_stay_legible_for_3_and_64_robots() -> None:
    """Row pitch shrinks with the team but never below 0.17 in; the panel grows instead."""
    from ntgdsl.plot.timeline_panel import timeline_geometry

    (p3, h3), (p64, h64) = timeline_geometry(3), timeline_geometry(64)
    assert p3 == pytest.approx(0.45) and p64 == pytest.approx(0.17)
    assert h64 > 64 * 0.17 > h3


def test_robot_colours_avoid_zone_red_target_green_and_violation_yellow() -> None:
    """No robot colour, for any team size up to 64, has a hue near the zones' red, the targets' green or the
    violations' yellow; up to 8 robots the colours are the fixed palette, 64 robots get 64 distinct colours."""
    import colorsys

    from ntgdsl.io.palette import ROBOT_COLORS, robot_colors

    def hue(c: str) -> float:
        r, g, b = (int(c[i : i + 2], 16) / 255 for i in (1, 3, 5))
        h, _, s = colorsys.rgb_to_hls(r, g, b)
        return 360 * h if s > 0.45 else -1.0  # greys and browns are no red, green or yellow

    for n in (3, 8, 16, 64):
        cols = robot_colors([f"r{i}" for i in range(n)])
        assert len(set(cols.values())) == n
        for c in cols.values():
            h = hue(c)
            assert h < 0 or not (h < 20 or h > 340 or 50 < h < 160), (n, c, h)
    assert list(robot_colors(["a", "b", "c"]).values()) == list(ROBOT_COLORS[:3])


def test_placed_labels_never_overlap() -> None:
    """The placer hands out boxes that overlap no other placed box, stay in the frame and cover no marked point;
    a label with no free place gets none."""
    import numpy as np

    from ntgdsl.plot.labels import Box, Placer, ring

    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 300, (40, 2))
    placer = Placer(Box(0, 0, 300, 300), points=pts, soft=rng.uniform(0, 300, (500, 2)))
    got = [placer.choose(ring(x, y, 40, 10, [6, 14, 24]), own=(x, y)) for x, y in pts]
    boxes = [b for b in got if b is not None]
    assert 10 < len(boxes) < 40  # some placed, some left out
    for i, a in enumerate(boxes):
        assert a.within(placer.frame)
        assert not any(a.overlaps(b) for b in boxes[i + 1 :])


@pytest.mark.slow
def test_cli_plot_at_past_the_horizon_exits_2_naming_it(paper, tmp_path: Path) -> None:
    """`ntg plot LOG --at 200` on a 26.8-s plan exits 2, names the horizon, and writes no image."""
    sol, path = paper
    out = tmp_path / "late.png"
    r = runner.invoke(app, ["plot", str(path), "-o", str(out), "--at", "10,200"])
    assert r.exit_code == 2, r.output
    assert f"horizon is {sol.horizon:.2f} s" in r.stderr and "200" in r.stderr
    assert not out.exists()
    with pytest.raises(ValueError, match="horizon"):
        plot_solution(sol, out, at=[sol.horizon + 1])
    png_size(plot_solution(sol, out, at=[0.0, sol.horizon]))  # both ends are fine


@pytest.mark.slow
def test_timeline_shows_the_chosen_relations(tmp_path: Path) -> None:
    """A disjunctive statement is drawn as the relation the branch and bound chose, labelled '(chosen)', in the
    picture of the solution and in that of its log."""
    import missions as small
    from ntgdsl.mission import loads_mission

    sol = solve(loads_mission(small.shared_target_pair(), source=str(tmp_path / "pair.toml")))
    assert [c.relation for c in sol.choices] == ["before"]
    log = write_mcap(sol, tmp_path / "pair.mcap")
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        svgs = [
            _svg_text(plot_solution(sol, tmp_path / "plan.svg")),
            _svg_text(plot_log(read_mcap(log), tmp_path / "log.svg")),
        ]
    for svg in svgs:
        assert "before (chosen)" in svg and "after" not in svg


def test_timeline_matches_choices_to_statements_by_their_activities() -> None:
    """After a re-solve that removed a robot, the plan's choices are fewer than the log mission's statements and
    their positions shift: each is drawn between its own activities (its label's anchors on their rows), and a
    statement the plan no longer has is not drawn."""
    import matplotlib.pyplot as plt

    from ntgdsl.plot.timeline_panel import BAR, TimelinePanel

    sol = solve(load_mission(REPO / "missions" / "shared_tower.toml"))
    plan = sol.to_dict()
    m = sol.mission
    kept = [k for k, rel in enumerate(m.relations) if "uav2" not in (rel.first + rel.second)]
    assert kept and kept[0] > 0  # the statements naming uav2 come first: the others' positions shift
    plan["choices"] = [dict(c.to_dict(), index=i) for i, c in enumerate(c for c in sol.choices if c.index in kept)]
    fig, ax = plt.subplots()
    try:
        panel = TimelinePanel(ax, plan, m, [], {r.name: "C0" for r in m.robots}, [], 0.45)
        panel.draw()
    finally:
        plt.close(fig)
    by_index = {c.index: c for c in sol.choices}
    assert [text for text, _ in panel.relation_labels] == [f"{by_index[k].relation} (chosen)" for k in kept]
    for (_, anchors), k in zip(panel.relation_labels, kept, strict=True):
        rows = {panel.row[m.relations[k].first.partition(".")[0]], panel.row[m.relations[k].second.partition(".")[0]]}
        assert all(min(abs(y - r) for r in rows) <= BAR + 0.26 for _, y in anchors), (k, anchors)
