"""The check-point report: `accuracy.json` (numbers), `report.md` and `report.html` (tables and statements),
`residuals.png` (residual vectors in plan, height residuals). Matplotlib through its Agg canvas only (no GUI
backend, no global state), so the CLI and the app's worker thread can both call it.
"""
from __future__ import annotations

import html
import io
import math
from pathlib import Path

import numpy as np

from core import schema
from core.accuracy.assessment import COMPONENTS, Assessment
from core.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from core.fileio.staging import StagedFolder

REPORT_JSON = "accuracy.json"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
REPORT_PNG = "residuals.png"
REPORT_FILES = (REPORT_JSON, REPORT_MD, REPORT_HTML, REPORT_PNG)

# accuracy.json as `assessment_document` writes it; `budget --accuracy` reads the figures it compares with.
_OPEN = schema.obj()
ACCURACY_SCHEMA = schema.obj({
    "format": schema.string(), "version": schema.integer(1), "n": schema.integer(0), "points": schema.array(),
    "stats": schema.obj({name: _OPEN for name in COMPONENTS}, required=("3D",)),
    "rmse_r": schema.ANY, "ratio": schema.ANY, "horizontal_95": schema.ANY, "vertical_95": schema.ANY,
    "range_3d": schema.array(schema.number(0.0), length=2), "nees": _OPEN, "biases": schema.ANY,
    "statements": schema.array(), "unmatched_measured": schema.array(), "unmatched_truth": schema.array(),
    "not_measured": schema.array(),
}, required=("n", "stats", "range_3d"))


def _m(value: float, digits: int = 3) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def assessment_document(a: Assessment) -> dict:
    return {
        "format": "georig-accuracy", "version": 1, "n": a.n,
        "points": [{"id": r.point_id, "status": r.status, "dE": r.d[0], "dN": r.d[1], "dU": r.d[2], "d2D": r.d2,
                    "d3D": r.d3, "nees": r.nees, "nees_h": r.nees_h, "measured": r.measured, "truth": r.truth}
                   for r in a.residuals],
        "stats": {k: vars(v) for k, v in a.stats.items()},
        "rmse_r": a.rmse_r, "ratio": a.ratio,
        "horizontal_95": {"value": a.horizontal_95, "method": a.horizontal_95_method,
                          "nssda_equal_1.7308": a.horizontal_95_equal,
                          "nssda_unequal_2.4477": a.horizontal_95_nssda_unequal,
                          "general_numerical": a.horizontal_95_general},
        "vertical_95": a.vertical_95, "range_3d": list(a.range_3d),
        "nees": vars(a.nees), "biases": a.biases, "statements": a.statements(),
        "unmatched_measured": a.unmatched_measured, "unmatched_truth": a.unmatched_truth,
        "not_measured": a.not_measured,
    }


def _point_rows(a: Assessment) -> list[list[str]]:
    return [[r.point_id, r.status, _m(r.d[0]), _m(r.d[1]), _m(r.d[2]), _m(r.d2), _m(r.d3), _m(r.nees, 2)]
            for r in a.residuals]


def _stat_rows(a: Assessment) -> list[list[str]]:
    return [[name, _m(a.stats[name].mean), _m(a.stats[name].std), _m(a.stats[name].rmse), _m(a.stats[name].min),
             _m(a.stats[name].max)] for name in COMPONENTS]


POINT_HEADER = ["id", "status", "dE (m)", "dN (m)", "dU (m)", "2D (m)", "3D (m)", "NEES"]
STAT_HEADER = ["component", "mean (m)", "std (m)", "RMSE (m)", "min (m)", "max (m)"]


def _nees_lines(a: Assessment) -> list[str]:
    s = a.nees
    if s.n == 0:
        return ["NEES: no covariances given, not computed."]
    return [f"NEES (3 dof) over {s.n} points: mean {s.mean:.2f} (expected 3; 95 % interval for the mean "
            f"{s.interval[0]:.2f} to {s.interval[1]:.2f}, for independent points; points seen in the same clip or by "
            f"the same rig camera share errors and scatter more): {s.verdict}.",
            f"{100 * s.share_within_95:.0f} % of points have NEES <= 7.81 (expected 95 %); horizontal NEES (2 dof) "
            f"mean {s.mean_h:.2f} (expected 2); Kolmogorov-Smirnov p = {_m(s.ks_pvalue, 3) or 'n/a'}."]


def _extras(a: Assessment) -> list[str]:
    lines = [f"3D residual range: {a.range_3d[0]:.3f} to {a.range_3d[1]:.3f} m over {a.n} check points; "
             f"RMSE_r {a.rmse_r:.3f} m; horizontal 95 % by NSSDA equal-components "
             f"{a.horizontal_95_equal:.3f} m, NSSDA unequal {a.horizontal_95_nssda_unequal:.3f} m, general "
             f"{a.horizontal_95_general:.3f} m."]
    if a.not_measured:
        lines.append("Not measured (no coordinates): " + ", ".join(a.not_measured) + ".")
    if a.unmatched_measured:
        lines.append("Measured without a check point: " + ", ".join(a.unmatched_measured) + ".")
    if a.unmatched_truth:
        lines.append("Check points not measured: " + ", ".join(a.unmatched_truth) + ".")
    return lines


def markdown_report(a: Assessment, title: str = "Check-point accuracy") -> str:
    def table(header, rows):
        out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(row) + " |" for row in rows]
        return "\n".join(out)

    parts = [f"# {title}", "", *[f"- {s}" for s in a.statements()], "", *[f"- {s}" for s in _nees_lines(a)],
             *[f"- {s}" for s in _extras(a)], "", "## Statistics", "", table(STAT_HEADER, _stat_rows(a)), "",
             "## Check points", "", table(POINT_HEADER, _point_rows(a)), "", f"![residuals]({REPORT_PNG})", ""]
    return "\n".join(parts)


def html_report(a: Assessment, title: str = "Check-point accuracy") -> str:
    def table(header, rows):
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows)
        return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"

    items = "".join(f"<li>{html.escape(s)}</li>" for s in [*a.statements(), *_nees_lines(a), *_extras(a)])
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>"
            "body{font-family:sans-serif;margin:2em;max-width:60em}table{border-collapse:collapse;margin:1em 0}"
            "td,th{border:1px solid #bbb;padding:.2em .6em;text-align:right}th{background:#eee}"
            "</style></head><body>"
            f"<h1>{html.escape(title)}</h1><ul>{items}</ul><h2>Statistics</h2>{table(STAT_HEADER, _stat_rows(a))}"
            f"<h2>Check points</h2>{table(POINT_HEADER, _point_rows(a))}"
            f"<img src='{REPORT_PNG}' alt='residual vectors in plan and height residuals' style='max-width:100%'>"
            "</body></html>\n")


def residual_plot_png(a: Assessment) -> bytes:
    """Plan view of residual vectors (scaled, with a scale arrow) and a bar chart of the height residuals."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5), dpi=100)
    FigureCanvasAgg(fig)
    plan, heights = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    T = np.array([r.truth for r in a.residuals])
    D = np.array([r.d for r in a.residuals])
    origin = T[:, :2].mean(axis=0)
    xy = T[:, :2] - origin
    extent = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1.0)
    biggest = max(float(np.max(np.hypot(D[:, 0], D[:, 1]))), 1e-6)
    scale = 0.15 * extent / biggest  # the longest arrow is 15 % of the plot
    plan.scatter(xy[:, 0], xy[:, 1], s=12, color="black", zorder=3)
    plan.quiver(xy[:, 0], xy[:, 1], D[:, 0] * scale, D[:, 1] * scale, angles="xy", scale_units="xy", scale=1,
                color="tab:red", width=0.004)
    for r, (x, y) in zip(a.residuals, xy):
        plan.annotate(r.point_id, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ref = 10 ** math.floor(math.log10(biggest))
    x0, y0 = xy[:, 0].min(), xy[:, 1].min() - 0.1 * extent
    plan.quiver([x0], [y0], [ref * scale], [0], angles="xy", scale_units="xy", scale=1, color="tab:blue",
                width=0.004)
    plan.annotate(f"{100 * ref:g} cm", (x0, y0), fontsize=8, xytext=(0, -12), textcoords="offset points")
    plan.set_aspect("equal", adjustable="datalim")
    plan.set_xlabel(f"E - {origin[0]:.0f} (m)")
    plan.set_ylabel(f"N - {origin[1]:.0f} (m)")
    plan.set_title("Horizontal residuals (measured - truth), arrows scaled")
    plan.grid(True, alpha=0.3)
    index = np.arange(len(a.residuals))
    colors = ["tab:red" if v > 0 else "tab:blue" for v in D[:, 2]]
    heights.bar(index, D[:, 2] * 100, color=colors)
    heights.axhline(0, color="black", linewidth=0.8)
    heights.set_xticks(index, [r.point_id for r in a.residuals], rotation=90, fontsize=7)
    heights.set_ylabel("dU (cm)")
    heights.set_title(f"Height residuals (RMSE_z {100 * a.stats['U'].rmse:.1f} cm)")
    heights.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


def write_report(a: Assessment, out_dir: str | Path, title: str = "Check-point accuracy") -> dict[str, Path]:
    """Write the four report files into `out_dir` (created); returns their paths by kind."""
    out = Path(out_dir)
    names = {"json": REPORT_JSON, "markdown": REPORT_MD, "html": REPORT_HTML, "png": REPORT_PNG}
    with StagedFolder(out) as stage:  # all four files or none
        atomic_write_bytes(stage.path / REPORT_PNG, residual_plot_png(a))
        atomic_write_json(stage.path / REPORT_JSON, assessment_document(a))
        atomic_write_text(stage.path / REPORT_MD, markdown_report(a, title))
        atomic_write_text(stage.path / REPORT_HTML, html_report(a, title))
        stage.commit()
    return {kind: out / name for kind, name in names.items()}
