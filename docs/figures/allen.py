"""Draw Allen's thirteen relations as ntg names them (docs/figures/allen.png): X above Y for each ``X rel Y``,
with example intervals checked against the relations' endpoint definitions before they are drawn.

Usage: python docs/figures/allen.py
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ntgdsl.mission.relations import ALLEN_RELATIONS  # noqa: E402
from ntgdsl.temporal.network import ALLEN_DEFINITIONS  # noqa: E402

EXAMPLES = {  # X, Y as (start, end)
    "before": ((0, 2), (3, 6)),
    "after": ((4, 6), (0, 3)),
    "meets": ((0, 3), (3, 6)),
    "met_by": ((3, 6), (0, 3)),
    "overlaps": ((0, 3), (2, 6)),
    "overlapped_by": ((2, 6), (0, 3)),
    "starts": ((0, 3), (0, 6)),
    "started_by": ((0, 6), (0, 3)),
    "during": ((2, 4), (0, 6)),
    "contains": ((0, 6), (2, 4)),
    "finishes": ((3, 6), (0, 6)),
    "finished_by": ((0, 6), (3, 6)),
    "equals": ((0, 6), (0, 6)),
}


def holds(name: str, x: tuple[int, int], y: tuple[int, int]) -> bool:
    """Whether X name Y by the network's own definition of the relation."""
    at = {"X-": x[0], "X+": x[1], "Y-": y[0], "Y+": y[1]}
    return all(at[a] < at[b] if op == "<" else at[a] == at[b] for a, op, b in ALLEN_DEFINITIONS[name])


def main() -> None:
    assert set(EXAMPLES) == set(ALLEN_RELATIONS)
    fig, axes = plt.subplots(len(ALLEN_RELATIONS), 1, figsize=(6.0, 0.62 * len(ALLEN_RELATIONS)), sharex=True)
    for ax, name in zip(axes, ALLEN_RELATIONS, strict=True):
        x, y = EXAMPLES[name]
        assert holds(name, x, y), name
        ax.broken_barh([(x[0], x[1] - x[0])], (1.1, 0.8), color="tab:blue")
        ax.broken_barh([(y[0], y[1] - y[0])], (0.1, 0.8), color="tab:orange")
        ax.text(-0.3, 1.5, "X", ha="right", va="center", fontsize=8)
        ax.text(-0.3, 0.5, "Y", ha="right", va="center", fontsize=8)
        ax.text(6.4, 1.0, f'X "{name}" Y', va="center", fontsize=9, family="monospace")
        ax.set_xlim(-0.8, 10.5)
        ax.set_ylim(0, 2)
        ax.axis("off")
    fig.suptitle('Allen\'s relations (relation = "..." in [[relations]])', fontsize=10)
    out = Path(__file__).with_suffix(".png")
    fig.savefig(out, dpi=110, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
