"""Whether one run decides a statistic: the run repeated under imperceptible perturbations.

Where a pantograph loses contact, each loss and return amplifies round-off, and a run's extremes
are one draw of a distribution (docs/line-55m.md). The run is repeated in one batch with the
speed off by k x PERTURBATION relative (k = 0 .. repeats - 1; 1e-9 of 250 km/h moves the
pantograph 0.07 µm a second), and each statistic's spread (largest minus smallest over the
repeats) is set against its discretisation uncertainty, the total mesh-and-step uncertainty the
convergence study states for the line at the nearest of its speeds (results/convergence*.json).
A statistic whose spread exceeds it is not decided by one run: its ensemble (mean and spread) is
the answer, not one run's value."""

from __future__ import annotations

import functools
import json

import numpy as np

from warpcat.post import en50318 as en
from warpcat.post.statistics import STATISTICS, sigma_over_fm
from warpcat.publish.results import RESULTS_DIR
from warpcat.publish.tables import markdown_table

PERTURBATION = 1.0e-9
"""Relative speed offset between two repeats."""
REPEATS = 8
"""Runs of a repeated case, the unperturbed one included."""
LINES = {
    "line-55m": "convergence-line-55m",
    "line-55m-double": "convergence-line-55m",
    "section-55m": "convergence-section-55m",
}
"""The convergence results file of each preset whose uncertainty is stated; any other design
takes the reference line's (convergence.json)."""


def speeds(speed_kmh: float, repeats: int = REPEATS) -> list[float]:
    """The speeds of the repeats [km/h]: speed x (1 + k PERTURBATION)."""
    return [speed_kmh * (1.0 + k * PERTURBATION) for k in range(repeats)]


def uncertainty(
    source: str, integrator: str, speed_kmh: float, second: bool = False
) -> tuple[dict[str, float], str] | None:
    """(statistic -> total discretisation uncertainty, where it comes from) for a design source
    (preset name or file) at the convergence study's speed nearest `speed_kmh`; `second`: over
    its second analysis section (run.second_analysis), where the study states it. None where no
    results file states one (an installed package has no results/)."""
    name = LINES.get(source, "convergence")
    data = _convergence(name)
    if data is None:
        return None
    per_speed = data.get("second_uncertainty" if second else "uncertainty", {}).get(integrator)
    if not per_speed:
        return None
    k = int(np.argmin([abs(s - speed_kmh) for s in data["speeds"]]))
    over = ", over its second analysis section" if second else ""
    where = f"results/{name}.json at {data['speeds'][k]:g} km/h ({integrator}{over})"
    return {key: float(u["total"]) for key, u in per_speed[k].items()}, where


@functools.cache
def _convergence(name: str) -> dict | None:
    """results/NAME.json, read once (None where it does not exist)."""
    path = RESULTS_DIR / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def spread(stats: list[dict[str, float]], tolerance: dict[str, float] | None) -> dict[str, dict]:
    """Per statistic over the repeats: the first run's value, the ensemble's mean, smallest,
    largest and spread, the tolerance it is set against and whether one run decides it (None
    where no tolerance is stated)."""
    out = {}
    for key in STATISTICS:
        x = np.array([s.get(key) if s.get(key) is not None else np.nan for s in stats], dtype=float)
        if not np.isfinite(x).any():
            continue
        width = float(np.nanmax(x) - np.nanmin(x))
        tol = None if tolerance is None else tolerance.get(key)
        out[key] = {
            "value": float(x[0]),
            "mean": float(np.nanmean(x)),
            "min": float(np.nanmin(x)),
            "max": float(np.nanmax(x)),
            "spread": width,
            "tolerance": tol,
            "decided": None if tol is None else bool(width <= tol),
        }
    return out


def repeat_statistics(result, q: int, section: list[float] | None = None) -> list[dict[str, float]]:
    """Pantograph q's statistics in every variant of a batch of repeats; over `section` [start,
    end] [m] where given (en50318.section_statistics), else over the analysis section."""
    r = result if result.npanto == 1 else result.pantograph(q)
    out = []
    for v in range(result.nvariant):
        if not result.ran(v):
            out.append({})
            continue
        s = en.run_statistics(r, v) if section is None else en.section_statistics(r, v, *section)
        s["sigma_over_fm"] = sigma_over_fm(s)
        out.append(s)
    return out


def undecided(table: dict[str, dict]) -> list[str]:
    """The statistics one run does not decide."""
    return [k for k, e in table.items() if e["decided"] is False]


def _small(s, x: float) -> str:
    """A spread or an uncertainty in the statistic's format, or in two significant digits where
    that format would round it to zero (so the two can be compared in the table)."""
    text = s.format(x)
    return f"{x:.1e}" if x != 0 and float(text) == 0 else text


def render(table: dict[str, dict], where: str | None) -> str:
    """The spread table of one pantograph: value of the first run, ensemble mean and range,
    spread, tolerance, decided or not."""
    rows = []
    for key, e in table.items():
        s = STATISTICS[key]
        d = {True: "yes", False: "**no**", None: "–"}[e["decided"]]
        tol = "–" if e["tolerance"] is None else _small(s, e["tolerance"])
        rows.append(
            [s.short_label, s.format(e["value"]), s.format(e["mean"]), f"{s.format(e['min'])} – {s.format(e['max'])}"]
            + [_small(s, e["spread"]), tol, d]
        )
    head = ["statistic", "this run", "ensemble mean", "range", "spread", "uncertainty", "decided by one run"]
    note = (
        f"uncertainty: the discretisation uncertainty of {where}" if where else "no discretisation uncertainty stated"
    )
    return markdown_table(head, rows) + f"\n\n{note}.\n"
