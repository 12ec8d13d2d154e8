"""Draw the GeoJSON that ``ntg export --format geojson`` writes for missions/geo_airfield.toml, as a GIS would show it:
longitude and latitude axes, each feature from the exported file alone (docs/figures/geo_airfield.png).

Usage: python docs/figures/geo_airfield.py
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import ntgdsl  # noqa: E402
from ntgdsl.io.export.formats import ExportFormat, export_log  # noqa: E402
from ntgdsl.io.mcap_ import write_mcap  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    sol = ntgdsl.solve(ntgdsl.load_mission(ROOT / "missions" / "geo_airfield.toml"))
    with tempfile.TemporaryDirectory() as tmp:
        log = write_mcap(sol, Path(tmp) / "geo_airfield.mcap")
        export_log(log, Path(tmp) / "plan.geojson", ExportFormat.GEOJSON)
        doc = json.loads((Path(tmp) / "plan.geojson").read_text(encoding="utf-8"))
    fig, ax = plt.subplots(figsize=(8, 7))
    for f in doc["features"]:
        g, p = f["geometry"], f["properties"]
        if g["type"] == "Polygon":
            lon, lat = zip(*g["coordinates"][0], strict=True)
            ax.fill(lon, lat, color=p["fill"], alpha=0.25, lw=0)
            ax.plot(lon, lat, color=p["stroke"], lw=1.2)
            above = (0, 12) if p["kind"] == "target" else (0, 0)
            centre = (sum(lon) / len(lon), sum(lat) / len(lat))
            ax.annotate(p["name"], centre, xytext=above, textcoords="offset points", ha="center", fontsize=9)
        elif g["type"] == "LineString":
            lon, lat = zip(*g["coordinates"], strict=True)
            ax.plot(lon, lat, color=p["stroke"], lw=2, label=p["robot"])
        elif g["type"] == "Point":
            ax.plot(*g["coordinates"], "s", color=p["marker-color"], ms=7)
    lat0 = doc["origin"]["lat"]
    ax.set_aspect(1.0 / math.cos(math.radians(lat0)))  # a degree of longitude is shorter by cos(latitude)
    ax.set_xlabel("longitude [deg]")
    ax.set_ylabel("latitude [deg]")
    ax.ticklabel_format(useOffset=False)
    ax.set_title("geo_airfield exported as GeoJSON (WGS 84)")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "geo_airfield.png", dpi=110)


if __name__ == "__main__":
    main()
