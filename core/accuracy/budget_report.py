"""Writing the error budget: `budget.json`, `budget.md`, `budget.html` (Table 2 per clip) and `budget_route.csv`
(the combined 1-sigma at every trajectory epoch inside a clip)."""
from __future__ import annotations

import csv
import html
import io
import math
from pathlib import Path

from core.accuracy.budget import Budget, ClipBudget
from core.fileio import atomic_write_json, atomic_write_text
from core.fileio.staging import StagedFolder
from core.timing.utc import iso_utc_ms

BUDGET_JSON = "budget.json"
BUDGET_MD = "budget.md"
BUDGET_HTML = "budget.html"
BUDGET_ROUTE = "budget_route.csv"
BUDGET_FILES = (BUDGET_JSON, BUDGET_MD, BUDGET_HTML, BUDGET_ROUTE)


def _cm_range(low: float, high: float) -> str:
    if not (math.isfinite(low) and math.isfinite(high)):
        return "n/a"
    if abs(high - low) < 0.0005:
        return f"{100 * low:.1f} cm"
    return f"{100 * low:.1f}-{100 * high:.1f} cm"


def _rows(clip: ClipBudget) -> list[list[str]]:
    rows = [[t.name, _cm_range(t.low_m, t.high_m), t.source, t.notes] for t in clip.terms]
    low, high = clip.combined
    rows.append(["Combined (RSS)", _cm_range(low, high), "", "root sum of squares of the available terms"])
    return rows


def _observed_line(budget: Budget) -> str:
    o = budget.observed
    if not o:
        return ""
    return (f"Check points show a 3D RMSE of {100 * o['rmse_3d']:.1f} cm (3D residuals {100 * o['range_3d'][0]:.1f}-"
            f"{100 * o['range_3d'][1]:.1f} cm over {o['n']} points): compare with the combined 1-sigma (3D) of each "
            "clip below.")


def budget_document(budget: Budget) -> dict:
    return {
        "format": "georig-budget", "version": 1, "warnings": budget.warnings, "observed": budget.observed,
        "range_m": list(budget.inputs.range_m),
        "clips": [{"name": c.clip.name, "start_utc": c.clip.start_utc, "end_utc": c.clip.end_utc,
                   "frame_interval_s": c.clip.frame_interval_s, "epochs": c.epochs, "speed_mps": list(c.speed_mps),
                   "terms": [{"name": t.name, "low_m": t.low_m, "high_m": t.high_m, "source": t.source,
                              "notes": t.notes} for t in c.terms],
                   "combined_m": list(c.combined)} for c in budget.clips],
        "route": {"epochs": int(len(budget.route.t_utc)), "constant_m": budget.route.constant_m,
                  "combined_median_m": float(_median(budget.route.combined_m)),
                  "combined_max_m": float(max(budget.route.combined_m, default=math.nan))},
    }


def _median(values) -> float:
    values = sorted(values)
    if not values:
        return math.nan
    mid = len(values) // 2
    return values[mid] if len(values) % 2 else 0.5 * (values[mid - 1] + values[mid])


def markdown_budget(budget: Budget) -> str:
    parts = ["# Error budget", ""]
    parts += [f"- {w}" for w in budget.warnings]
    line = _observed_line(budget)
    if line:
        parts.append(f"- {line}")
    r = budget.route
    if len(r.t_utc):
        parts.append(f"- Along the route ({len(r.t_utc)} epochs): combined 1-sigma median "
                     f"{100 * _median(r.combined_m):.1f} cm, max {100 * max(r.combined_m):.1f} cm "
                     f"(lever, boresight, calibration, PnP at {0.5 * sum(budget.inputs.range_m):g} m: "
                     f"{100 * r.constant_m:.1f} cm); per epoch in {BUDGET_ROUTE}.")
    for clip in budget.clips:
        parts += ["", f"## {clip.clip.name}", "",
                  f"{clip.epochs} trajectory epochs, speed median {clip.speed_mps[0]:.1f} m/s, 95th percentile "
                  f"{clip.speed_mps[1]:.1f} m/s.", "",
                  "| Error source | Magnitude (1-sigma) | From | Notes |", "|---|---|---|---|"]
        parts += ["| " + " | ".join(row) + " |" for row in _rows(clip)]
    return "\n".join(parts) + "\n"


def html_budget(budget: Budget) -> str:
    body = []
    items = [*budget.warnings, *([_observed_line(budget)] if budget.observed else [])]
    if items:
        body.append("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in items) + "</ul>")
    for clip in budget.clips:
        rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in _rows(clip))
        body.append(f"<h2>{html.escape(clip.clip.name)}</h2><table><thead><tr><th>Error source</th>"
                    f"<th>Magnitude (1-sigma)</th><th>From</th><th>Notes</th></tr></thead><tbody>{rows}</tbody>"
                    "</table>")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>Error budget</title><style>"
            "body{font-family:sans-serif;margin:2em;max-width:70em}table{border-collapse:collapse}"
            "td,th{border:1px solid #bbb;padding:.2em .6em}th{background:#eee}</style></head><body>"
            "<h1>Error budget</h1>" + "".join(body) + "</body></html>\n")


def route_csv_text(budget: Budget) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["utc", "clip", "lat", "lon", "speed_mps", "gnss_m", "sync_m", "rolling_shutter_m",
                     "constant_m", "combined_m"])
    r = budget.route
    for k in range(len(r.t_utc)):
        writer.writerow([iso_utc_ms(r.t_utc[k]), r.clip[k], f"{r.lat[k]:.9f}", f"{r.lon[k]:.9f}", f"{r.speed_mps[k]:.3f}",
                         f"{r.gnss_m[k]:.4f}", f"{r.sync_m[k]:.4f}", f"{r.rolling_m[k]:.4f}", f"{r.constant_m:.4f}",
                         f"{r.combined_m[k]:.4f}"])
    return buf.getvalue()


def write_budget(budget: Budget, out_dir: str | Path) -> dict[str, Path]:
    """Write the four budget files into `out_dir`, all or none (a staging folder moved into place)."""
    out = Path(out_dir)
    names = {"json": BUDGET_JSON, "markdown": BUDGET_MD, "html": BUDGET_HTML, "route": BUDGET_ROUTE}
    with StagedFolder(out) as stage:
        atomic_write_json(stage.path / BUDGET_JSON, budget_document(budget))
        atomic_write_text(stage.path / BUDGET_MD, markdown_budget(budget))
        atomic_write_text(stage.path / BUDGET_HTML, html_budget(budget))
        atomic_write_text(stage.path / BUDGET_ROUTE, route_csv_text(budget))
        stage.commit()
    return {kind: out / name for kind, name in names.items()}
