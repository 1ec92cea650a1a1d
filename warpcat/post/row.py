"""One run's row: the names of its settings, status and statistics, the same in `warpcat run
--json`, each row of `warpcat validate --json` and of its results files, and each row of a
campaign table. FIELDS documents every name once (docs/results.md shows it, schema() gives it as
JSON Schema); row() builds a row from a BatchResult."""

from __future__ import annotations

from warpcat.kernels.common import structs as ks
from warpcat.post import en50318 as en
from warpcat.post import statistics as st
from warpcat.publish.tables import markdown_table

STATUSES = ("ok", "not_converged", "diverged", "invalid", "failed")
"""ok; not_converged (statistics given, a Newmark step missed its tolerances); diverged;
invalid (refused input or a failed static solve); failed (a campaign chunk raised twice)."""

STATISTICS = tuple(st.STATISTICS)
"""The statistic fields (warpcat.post.statistics): the eight EN 50318 quantities and sigma / Fm."""

FIELDS: dict[str, tuple[str, str, str]] = {
    "speed_kmh": ("number", "km/h", "pantograph speed"),
    "integrator": ("string", "", "newmark or explicit"),
    "dt_s": ("number", "s", "time step"),
    "elements_between_droppers": ("integer", "", "beam elements between two droppers"),
    "record_dt_s": ("number", "s", "interval of the recorded contact force"),
    "static_contact_force_N": ("number", "N", "contact force of the static state (step 2)"),
    "newmark_max_iterations": ("integer", "", "most fixed-point iterations of a Newmark step (0: explicit)"),
    "status": ("string", "", "one of " + ", ".join(STATUSES)),
    "status_bits": ("integer", "", "the kernels' status flags (0: none)"),
    "message": ("string|null", "", "why the run is flagged, or null"),
    **{k: ("number|null", s.unit, s.meaning) for k, s in st.STATISTICS.items()},
    "en50318_pass": ("boolean|null", "", "all eight quantities inside the EN 50318:2002 ranges (null: no range)"),
}
"""Every field of a row: JSON type, unit, meaning. null where the run gave no statistics."""

EXTRA: dict[str, dict[str, tuple[str, str, str]]] = {
    "run and validate": {
        "ranges": ("object|null", "", "per quantity [low, high, passed] (null: no range at this speed)"),
        "first_unconverged_step": ("integer|null", "", "first Newmark step that missed its tolerances"),
    },
    "run": {
        "design": ("string", "", "the preset or design file"),
        "spectrum": (
            "object",
            "",
            "PSD of the filtered force over the analysis section: frequency_hz, psd_N2_per_hz, span_passing_hz, "
            "dropper_passing_hz, integral_N2, variance_N2 (warpcat.post.spectrum)",
        ),
        "pantographs": (
            "array",
            "",
            "one entry per pantograph of the train, first first: pantograph, offset_m, static_contact_force_N, the "
            "statistics under the names above (uplift_mm: the whole train's), en50318_pass, ranges, spectrum; the "
            "top level is the first pantograph's",
        ),
    },
    "campaign": {
        "campaign, variant, grid_point, sample, chunk": ("", "", "where the row is in its campaign"),
        "<input path>": ("", "", "each varied input's value, by its dotted path"),
        "pantograph_Q_<statistic>": (
            "number",
            "",
            "a train's trailing pantograph Q (2, 3, ...): its static_contact_force_N and statistics (NaN where none)",
        ),
        "spectrum_psd_N2_per_hz": (
            "array",
            "N²/Hz",
            "the first pantograph's force PSD over the analysis section (warpcat.post.spectrum) at 0, 0.25, ... 25 Hz "
            "(the table's metadata spectrum_grid_hz), float32; null where the run did not reach the section's end",
        ),
        "repeat_runs": ("integer", "", "[repeats]: runs behind the row's ranges, itself included (0: not repeated)"),
        "undecided": (
            "string|null",
            "",
            "[repeats]: the statistics one run does not decide, comma-separated (pantograph_Q_ before a trailing "
            "pantograph's); empty: all decided; null: not repeated or no uncertainty stated",
        ),
        "repeat_ranges": (
            "string|null",
            "",
            "[repeats]: JSON, per pantograph (1, 2, ...) and statistic [smallest, largest, uncertainty] over the runs",
        ),
    },
}
"""Fields that only some outputs have."""


def status_of(result, v: int) -> str:
    """Variant v's status word (STATUSES)."""
    if not result.ran(v):
        return "diverged" if result.status[v] & ks.STATUS_DIVERGED else "invalid"
    return "ok" if result.ok(v) else "not_converged"


def statistics(stats: dict | None) -> dict:
    """The statistics fields of a row from run_statistics (None: all null)."""
    if stats is None:
        return dict.fromkeys(STATISTICS)
    return {k: stats[k] for k in st.EN50318} | {"sigma_over_fm": st.sigma_over_fm(stats)}


def row(result, v: int, stats: dict | None = None) -> dict:
    """Variant v of a BatchResult as a row (statistics computed unless given; None when the
    variant did not run)."""
    if stats is None and result.ran(v):
        stats = en.run_statistics(result, v)
    speed = float(result.speed_kmh[v])
    checks = None if stats is None else en.check_ranges(stats, speed)
    out = {
        "speed_kmh": speed,
        "integrator": result.integrator,
        "dt_s": result.dt,
        "elements_between_droppers": result.mesh.elements_between_droppers,
        "record_dt_s": result.record_dt,
        "static_contact_force_N": float(result.static_contact_force[v]),
        "newmark_max_iterations": int(result.max_iterations[v]),
        "status": status_of(result, v),
        "status_bits": int(result.status[v]),
        "message": result.messages.get(v),
    }
    out |= statistics(stats)
    out["en50318_pass"] = None if checks is None else all(c.passed for c in checks)
    return out


TRAIN_STATISTICS = ("static_contact_force_N",) + STATISTICS
"""What a campaign row holds of each trailing pantograph (train_columns)."""


def _prefix(q: int) -> str:
    return "" if q == 0 else f"pantograph_{q + 1}_"


def train_columns(design) -> list[str]:
    """Campaign columns of the trailing pantographs, pantograph_Q_<statistic> for Q = 2 .. npanto,
    and with a second analysis section (run.second_analysis) every pantograph's statistics there,
    second_<statistic> (pantograph_Q_second_<statistic>)."""
    out = [f"{_prefix(q)}{k}" for q in range(1, len(design.train)) for k in TRAIN_STATISTICS]
    if design.run.second_analysis is not None:
        out += [f"{_prefix(q)}second_{k}" for q in range(len(design.train)) for k in STATISTICS]
    return out


def train_row(result, v: int) -> dict:
    """Variant v's train_columns (NaN where it did not run)."""
    out = {}
    for q in range(1, result.npanto):
        r = result.pantograph(q)
        stats = statistics(en.run_statistics(r, v)) if result.ran(v) else dict.fromkeys(STATISTICS)
        stats["static_contact_force_N"] = float(r.static_contact_force[v])
        for k in TRAIN_STATISTICS:
            out[f"{_prefix(q)}{k}"] = float("nan") if stats[k] is None else stats[k]
    second = result.design.run.second_analysis
    if second is not None:
        for q in range(result.npanto):
            r = result.pantograph(q)
            ok = result.ran(v)
            stats = statistics(en.section_statistics(r, v, *second)) if ok else dict.fromkeys(STATISTICS)
            for k in STATISTICS:
                out[f"{_prefix(q)}second_{k}"] = float("nan") if stats[k] is None else stats[k]
    return out


def ranges(stats: dict, speed_kmh: float) -> dict | None:
    """Per quantity [low, high, passed], or None at a speed without ranges."""
    checks = en.check_ranges(stats, speed_kmh)
    return None if checks is None else {c.key: [c.low, c.high, c.passed] for c in checks}


def schema() -> dict:
    """FIELDS as a JSON Schema of a row."""

    def json_type(t: str):
        kinds = t.split("|")
        return kinds[0] if len(kinds) == 1 else kinds

    props = {}
    for name, (t, unit, what) in FIELDS.items():
        props[name] = {"type": json_type(t), "description": what + (f" [{unit}]" if unit else "")}
        if name == "status":
            props[name]["enum"] = list(STATUSES)
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "warpcat run row",
        "type": "object",
        "properties": props,
        "required": list(FIELDS),
    }


def markdown() -> str:
    """FIELDS and EXTRA as the tables of docs/results.md."""
    lines = [
        markdown_table(
            ["field", "type", "unit", "meaning"],
            [[f"`{k}`", t.replace("|", " or "), u or "–", w] for k, (t, u, w) in FIELDS.items()],
        ),
        "",
        "Fields only some outputs have:",
        "",
        markdown_table(
            ["output", "field", "type", "meaning"],
            [
                [where, f"`{k}`", t.replace("|", " or ") or "–", w]
                for where, fields in EXTRA.items()
                for k, (t, _, w) in fields.items()
            ],
        ),
    ]
    return "\n".join(lines)
