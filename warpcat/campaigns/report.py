"""``warpcat report DIR``: what a campaign found, as report.md and PNG plots beside its table.

It reads whatever chunks are finished, so it works on a campaign that is still running or
was interrupted (the report says how many variants it covers). Statistics are taken over the
rows that have them (status ok or not_converged; the count of each status is shown).
"""

from __future__ import annotations

import json
import math
import sys
import tomllib
from datetime import datetime
from pathlib import Path

import numpy as np
from scipy import stats

from warpcat.campaigns import compliance, pce
from warpcat.campaigns import repeats as rp
from warpcat.campaigns.runner import LOG, read_manifest, read_table
from warpcat.campaigns.sampling import uniforms
from warpcat.campaigns.sobol import indices
from warpcat.design.io import design_from_dict
from warpcat.design.paths import LENGTH_ERROR
from warpcat.errors import DesignError
from warpcat.post import en50318 as en
from warpcat.post.row import FIELDS as ROW_FIELDS
from warpcat.post.row import STATISTICS
from warpcat.post.spectrum import GRID_HZ
from warpcat.post.statistics import CRITERIA, EN50318, ONE_SIDED
from warpcat.post.statistics import STATISTICS as STAT
from warpcat.publish.results import save
from warpcat.publish.tables import markdown_table

LABELS = {key: s.titled for key, s in STAT.items()}


def _statistic_label(key: str) -> str:
    """A statistic's label, 'pantograph_Q_KEY' as 'PQ: label'."""
    if key.startswith("pantograph_"):
        q, rest = key[len("pantograph_") :].split("_", 1)
        return f"P{q}: {LABELS.get(rest, rest)}"
    return LABELS.get(key, key)


"""Each statistic's label with its unit (warpcat.post.statistics)."""
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
TARGETS = ("sigma_over_fm", "stat_min_N", "max_N", "uplift_mm")
"""Statistics whose rank correlation with every input is reported."""
FIXED = {"campaign", "variant", "grid_point", "sample", "chunk", *ROW_FIELDS, *STATISTICS}
"""Columns that are not inputs: where a row is, and the row's fields (warpcat.post.row)."""


def _columns(table) -> dict[str, np.ndarray]:
    out = {}
    for name in table.column_names:
        col = table.column(name).to_pylist()
        if col and isinstance(next((c for c in col if c is not None), None), list):
            width = max(len(c) for c in col if c is not None)
            out[name] = np.full((len(col), width), math.nan)  # a null list: a row of NaN
            for i, c in enumerate(col):
                if c is not None:
                    out[name][i, : len(c)] = c
        elif name in FIXED and name not in ("campaign", "status", "message", "integrator", "en50318_pass"):
            out[name] = np.array([math.nan if c is None else c for c in col], dtype=float)
        else:
            out[name] = np.array(col, dtype=object)
            try:
                out[name] = out[name].astype(float)
            except (TypeError, ValueError):
                pass
    return out


def inputs_of(cols: dict, manifest: dict) -> dict[str, np.ndarray]:
    """Every varied input as a scalar column: per-dropper draws one column per dropper, plus
    their root mean square."""
    out = {}
    paths = [g["path"] for g in manifest.get("grid", [])] + [v["path"] for v in manifest.get("vary", [])]
    for p in paths:
        x = cols.get(p)
        if x is None or x.dtype == object:
            continue
        if x.ndim == 2:
            out[f"{p} (rms of the line)"] = np.sqrt(np.mean(x**2, axis=1))
            for j in range(x.shape[1]):
                out[f"{p}[{j}]"] = x[:, j]
        else:
            out[p] = x
    return {k: v for k, v in out.items() if np.nanstd(v) > 0}


def spearman(inputs: dict[str, np.ndarray], y: np.ndarray) -> list[tuple[str, float, float]]:
    """(input, Spearman rho, p-value) for every input, largest |rho| first."""
    rows = []
    ok = np.isfinite(y)
    for name, x in inputs.items():
        m = ok & np.isfinite(x)
        if m.sum() < 3 or np.ptp(x[m]) == 0 or np.ptp(y[m]) == 0:
            continue
        r = stats.spearmanr(x[m], y[m])
        rows.append((name, float(r.statistic), float(r.pvalue)))
    return sorted(rows, key=lambda t: -abs(t[1]))


def _dropper_label(name: str, manifest: dict) -> str:
    """'catenary.droppers.length_error[42]' -> with its span and position, from the design."""
    if not name.startswith(LENGTH_ERROR + "["):
        return name
    j = int(name[len(LENGTH_ERROR) + 1 : -1])
    lay = design_from_dict(tomllib.loads(manifest["design_toml"])).catenary.line()
    return f"dropper {j} (span {lay.dropper_span[j] + 1}, x = {lay.dropper_x[j]:g} m)"


def _dropper_label_of(name: str, data: dict) -> str:
    """An input's label in a report already summarised (its drivers carry the dropper's span and x)."""
    return data.get("labels", {}).get(name, name)


def _f(x: float, nd: int = 2) -> str:
    return "–" if not np.isfinite(x) else f"{x:.{nd}f}"


def _dur(seconds: float) -> str:
    return f"{seconds:.1f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def _timing(out: Path) -> tuple[float, float, int] | None:
    """(computing seconds summed over chunks, first-to-last wall span [s], chunks) from the log."""
    p = out / LOG
    if not p.exists():
        return None
    done = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
    done = [e for e in done if e["status"] in ("done", "failed")]
    if not done:
        return None
    ends = [datetime.fromisoformat(e["time"]).timestamp() for e in done]
    start = min(t - e["seconds"] for t, e in zip(ends, done))
    return sum(e["seconds"] for e in done), max(ends) - start, len(done)


def summarize(out: str | Path) -> tuple[dict, dict | None, dict]:
    """The figures of a campaign directory (JSON-able), its columns (None before the first
    chunk) and its manifest."""
    out = Path(out)
    manifest = read_manifest(out)
    if manifest is None:
        raise DesignError("DIR", str(out), "is not a campaign directory (no manifest.json): give the --out of a sweep")
    data = {
        "campaign": manifest["campaign"],
        "description": manifest.get("description", ""),
        "source": manifest["source"],
        "digest": manifest["digest"],
        "warpcat": manifest["warpcat"],
        "variants": manifest["variants"],
        "finished": 0,
    }
    table = read_table(out)
    if table is None:
        return data, None, manifest
    cols = _columns(table)
    n = len(cols["variant"])
    status = cols["status"]
    data["finished"] = n
    data["status"] = {s: int(np.sum(status == s)) for s in dict.fromkeys(status.tolist())}
    timing = _timing(out)
    if timing:
        data["chunk_seconds"], data["span_seconds"], data["chunks_logged"] = timing
    has = np.isfinite(cols["std_N"])
    ns = data["with_statistics"] = int(has.sum())
    data["quantiles"] = {key: (np.quantile(cols[key][has], QUANTILES).tolist() if ns else None) for key in STATISTICS}
    sub = {k: cols[k][has] for k in STATISTICS}
    fails_any = np.zeros(ns, dtype=bool)
    data["criteria"] = []
    for key in CRITERIA:
        c = STAT[key].criterion
        fail = ~c.passes(sub[key])
        fails_any |= fail
        data["criteria"].append([c.wording, int(fail.sum())])
    data["criteria"].append(["any of them", int(fails_any.sum())])

    speed = cols.get("run.speed_kmh")
    if speed is None or speed.dtype == object:
        speed = np.full(n, float(tomllib.loads(manifest["design_toml"])["run"]["speed_kmh"]))
    data["en50318"] = {}
    for s_tab in en.RANGES_2002:
        m = has & (np.abs(speed - s_tab) < 1e-9)
        if not m.any():
            continue
        inside_all = np.ones(int(m.sum()), dtype=bool)
        shares = {}
        for key in EN50318:
            lo, hi = en.RANGES_2002[s_tab][key]
            inside = (cols[key][m] >= lo - 1e-9) & (cols[key][m] <= hi + 1e-9)
            inside_all &= inside
            shares[key] = int(inside.sum())
        shares["all"] = int(inside_all.sum())
        data["en50318"][str(s_tab)] = {"variants": int(m.sum()), "inside": shares}

    inputs = inputs_of({k: v[has] for k, v in cols.items()}, manifest)
    data["repeats"] = rp.summary(cols, has)
    lost = [k for k in cols if k.endswith("contact_loss_pct")]  # the first pantograph's and pantograph_Q_'s
    data["losing_contact"] = int(np.any([rp.losing(cols[k][has]) for k in lost], axis=0).sum()) if lost else 0
    acc = compliance.assess(cols, has, manifest, inputs)
    if acc is not None:
        data["acceptance"] = acc
        data["labels"] = {d["input"]: _dropper_label(d["input"], manifest) for d in acc["drivers"]}
    data["spearman"] = {}
    if inputs and ns >= 3:
        for key in TARGETS:
            data["spearman"][key] = [
                [_dropper_label(a, manifest), r, p] for a, r, p in spearman(inputs, cols[key][has])[:12]
            ]
    data["maps"] = []
    grid = manifest.get("grid", [])
    if len(grid) >= 2 and ns:
        ax_y, ax_x = sorted(sorted(range(len(grid)), key=lambda i: -len(grid[i]["values"]))[:2])
        gy, gx = grid[ax_y], grid[ax_x]
        for key in ONE_SIDED:
            z = np.full((len(gy["values"]), len(gx["values"])), math.nan)
            yv, xv = cols[gy["path"]], cols[gx["path"]]
            for i, a in enumerate(gy["values"]):
                for j, b in enumerate(gx["values"]):
                    m = has & (yv == a) & (xv == b)
                    if m.any():
                        z[i, j] = np.median(cols[key][m])
            data["maps"].append(
                {
                    "key": key,
                    "rows": gy["path"],
                    "columns": gx["path"],
                    "row_values": gy["values"],
                    "column_values": gx["values"],
                    "median": z.tolist(),
                    "over_others": len(grid) > 2 or bool(manifest.get("vary")),
                }
            )
    data["flagged"] = [
        [int(v), s, str(msg or "")] for v, s, msg in zip(cols["variant"], status, cols["message"]) if s != "ok"
    ]
    data["train"] = _train(cols, manifest)
    data["sobol"] = _sobol(cols, manifest)
    data["pce"] = _pce(cols, manifest)
    return data, cols, manifest


SOBOL_OUTPUTS = ("std_N", "sigma_over_fm", "stat_min_N", "min_N", "uplift_mm")
"""The statistics whose Sobol indices a Saltelli campaign's report gives."""
SOBOL_PLOTTED = "sigma_over_fm"
"""The statistic whose Sobol indices the report plots (at the first grid point)."""
SOBOL_POINTS = 4
"""Grid points whose indices the report gives (the first ones)."""


def _sobol(cols: dict, manifest: dict) -> dict | None:
    """First-order and total indices of each group at each of the first SOBOL_POINTS grid
    points (warpcat.campaigns.sobol); None unless the campaign is a finished Saltelli plan."""
    spec = manifest.get("sobol")
    if not spec:
        return None
    n, names = spec["samples"], spec["groups"]
    per_point = n * (len(names) + 2)
    points = []
    for gp in sorted(set(cols["grid_point"].astype(int).tolist()))[:SOBOL_POINTS]:
        m = cols["grid_point"] == gp
        if int(m.sum()) != per_point:
            continue  # not finished
        order = np.argsort(cols["sample"][m])
        values = {g["path"]: cols[g["path"]][m][0] for g in manifest.get("grid", [])}
        points.append(
            {
                "grid_point": gp,
                "values": {k: (v.item() if hasattr(v, "item") else v) for k, v in values.items()},
                "indices": {key: indices(cols[key][m][order], n, len(names), seed=gp) for key in SOBOL_OUTPUTS},
            }
        )
    return {"samples": n, "groups": names, "runs_per_point": per_point, "points": points}


def _pce(cols: dict, manifest: dict) -> dict | None:
    """Sobol indices of each group from a sparse polynomial chaos expansion of each output
    (warpcat.campaigns.pce), at the first grid point; None unless the campaign is a finished
    polynomial chaos plan."""
    spec = manifest.get("pce")
    if not spec:
        return None
    m = cols["grid_point"] == 0
    n = spec["samples"]
    if int(m.sum()) != n:
        return None  # not finished
    u = np.concatenate(uniforms("pce", spec["seed"], n, spec["dims"]), axis=1)
    kinds = [k for k, d in zip(spec["kinds"], spec["dims"]) for _ in range(d)]
    # each input in its standard form: u itself (Legendre in 2u - 1) or its normal score (Hermite)
    x = np.column_stack([u[:, j] if k == "uniform" else stats.norm.ppf(u[:, j]) for j, k in enumerate(kinds)])
    variables = [
        pce.Variable("uniform", 0.0, 1.0) if k == "uniform" else pce.Variable("normal", 0.0, 1.0) for k in kinds
    ]
    rows = cols["sample"][m].astype(int)
    groups = [np.asarray(c) for c in spec["columns"]]
    out = {}
    for i, key in enumerate(SOBOL_OUTPUTS):
        print(
            f"  polynomial chaos expansion {i + 1} of {len(SOBOL_OUTPUTS)} ({LABELS[key]}, {x.shape[1]} inputs, "
            f"{n} runs)",
            file=sys.stderr,
        )
        y = np.full(n, np.nan)
        y[rows] = cols[key][m]
        out[key] = pce.indices(x, y, variables, groups, seed=0)
    return {
        "samples": n,
        "groups": spec["groups"],
        "degrees": [min(pce.DEGREES), max(pce.DEGREES)],
        "interaction": pce.interaction_order(len(variables)),
        "bootstrap": pce.BOOTSTRAP,
        "indices": out,
    }


TRAIN_KEYS = ("mean_N", "std_N", "min_N", "max_N", "contact_loss_pct")
"""Each pantograph's statistics in a train campaign's table (report)."""
TRAIN_ROWS = 200
"""Most variants the per-pantograph table lists."""


def _train(cols: dict, manifest: dict) -> dict | None:
    """A train campaign's statistics, pantograph by pantograph, variant by variant (the first
    TRAIN_ROWS); None when the rows hold one pantograph."""
    npanto = 1
    while f"pantograph_{npanto + 1}_std_N" in cols:
        npanto += 1
    if npanto == 1:
        return None
    paths = [g["path"] for g in manifest.get("grid", [])] + [v["path"] for v in manifest.get("vary", [])]
    paths = [p for p in paths if p in cols and cols[p].dtype != object]
    rows = []
    for k in np.argsort(cols["variant"], kind="stable")[:TRAIN_ROWS]:
        row = [float(cols[p][k]) for p in paths]
        for q in range(npanto):
            pre = "" if q == 0 else f"pantograph_{q + 1}_"
            row += [float(cols[pre + key][k]) for key in TRAIN_KEYS]
        row.append(float(cols["uplift_mm"][k]))
        rows.append(row)
    return {"npanto": npanto, "inputs": paths, "keys": list(TRAIN_KEYS), "rows": rows}


def render(data: dict, top: int = 12) -> str:
    """The report's Markdown (without the plots) from summarize()'s figures; `top` inputs per
    statistic in the rank-correlation tables."""
    md = []
    total, n = data["variants"], data["finished"]
    if not n:
        return f"{data['campaign']}: no chunk finished yet (0 of {total} variants)\n"
    md.append(
        f"{n} of {total} variants finished"
        + ("" if n == total else " (partial: the campaign is still running or was interrupted)")
        + "; status "
        + ", ".join(f"{k} {v}" for k, v in data["status"].items())
        + "."
    )
    if data.get("span_seconds"):
        md.append(
            f"{data['chunks_logged']} chunks in the log: {_dur(data['chunk_seconds'])} of chunk time; "
            f"{_dur(data['span_seconds'])} from the first chunk's start to the last one's end, "
            f"{n / data['span_seconds']:.3f} variants/s."
        )
    md.append("")
    ns = data["with_statistics"]
    qrows = []
    for key in STATISTICS:
        q = data["quantiles"][key] or [math.nan] * len(QUANTILES)
        qrows.append([LABELS[key], str(ns)] + [_f(v, STAT[key].digits) for v in q])
    md += [
        "**Statistics over the variants**\n",
        markdown_table(["statistic", "n", "min", "5 %", "25 %", "median", "75 %", "95 %", "max"], qrows),
        "",
    ]
    md += [
        f"**Quality criteria** (variants failing, of the {ns} with statistics)\n",
        markdown_table(
            ["criterion", "failing", "share"],
            [[w, str(k), f"{100 * k / ns:.1f} %" if ns else "–"] for w, k in data["criteria"]],
        ),
        "",
    ]
    if data.get("acceptance"):
        md += compliance.render(data["acceptance"], lambda name: _dropper_label_of(name, data))
    if data.get("repeats"):
        md += rp.render(data["repeats"], _statistic_label)
    elif data.get("losing_contact"):
        md += [
            f"{data['losing_contact']} variant(s) lose contact: there one run's extremes are one draw of a "
            "distribution (docs/acceptance.md); a [repeats] table in the campaign file repeats them and says which "
            "statistics one run decides.",
            "",
        ]
    if data["en50318"]:
        for s_tab, e in data["en50318"].items():
            rows = [
                [
                    LABELS[key],
                    "{:g} – {:g}".format(*en.RANGES_2002[int(s_tab)][key]),
                    f"{100 * e['inside'][key] / e['variants']:.1f} %",
                ]
                for key in EN50318
            ]
            rows.append(["all eight", "", f"{100 * e['inside']['all'] / e['variants']:.1f} %"])
            md += [
                f"**EN 50318:2002 ranges at {s_tab} km/h** ({e['variants']} variants): share inside\n",
                markdown_table(["quantity", "range", "inside"], rows),
                "",
            ]
    else:
        md.append("No variant ran at 250 or 300 km/h, the only speeds EN 50318:2002 tabulates.\n")
    if data["spearman"]:
        md.append(
            f"**Inputs that matter** (Spearman rank correlation; |rho| below about "
            f"{2 / math.sqrt(max(ns - 1, 1)):.2f} arises by chance with {ns} variants; p: two-sided p-value "
            "of no correlation)\n"
        )
        for key, ranked in data["spearman"].items():
            md += [
                f"{LABELS[key]}:\n",
                markdown_table(["input", "rho", "p"], [[a, f"{r:+.3f}", f"{p:.2g}"] for a, r, p in ranked[:top]]),
                "",
            ]
    sob = data.get("sobol")
    if sob:
        md.append(
            f"**Sobol indices** ({sob['samples']} base samples, {sob['runs_per_point']} runs a grid point; first "
            "order S and total ST with 95 % bootstrap intervals; S is the share of the variance an input explains "
            "alone, ST with all its interactions)\n"
        )
        for p in sob["points"]:
            where = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in p["values"].items())
            for key, ix in p["indices"].items():
                if ix is None:
                    md.append(f"{LABELS[key]}{' at ' + where if where else ''}: a variant has no statistics\n")
                    continue
                half = pce.top_half_width(ix["total"], ix["total_ci"])
                verdict = (
                    f"the ranking resolves (the intervals of its {pce.TOP} largest totals within ±{half:.3f})"
                    if half <= pce.HALF_WIDTH
                    else f"**the ranking does not resolve** (a top-{pce.TOP} interval is ±{half:.3f}, wider than "
                    f"±{pce.HALF_WIDTH:g})"
                )
                md += [
                    f"{LABELS[key]}{' at ' + where if where else ''}: {verdict}\n",
                    _indices_table(sob["groups"], ix),
                    "",
                ]
    pc = data.get("pce")
    if pc:
        md.append(
            f"**Sobol indices from a polynomial chaos expansion** ({pc['samples']} runs on a scrambled Sobol' plan; "
            f"sparse expansion, its total degree p chosen in {pc['degrees'][0]}..{pc['degrees'][1]} by the smallest "
            f"cross-validated error, at most {pc['interaction']} inputs a term, terms "
            f"chosen by least-angle regression; first order S and total ST with 95 % intervals over "
            f"{pc['bootstrap']} bootstrap resamples of the runs; CV: the 5-fold cross-validated error over the "
            "variance, each fold choosing its own terms; LOO: the leave-one-out error of the refit, optimistic where "
            "the terms were chosen from many candidates)\n"
        )
        for key, ix in pc["indices"].items():
            if ix is None:
                md.append(f"{LABELS[key]}: a variant has no statistics\n")
                continue
            cv = ix.get("cv_error")
            verdict = (
                ""
                if cv is None
                else " The ranking resolves."
                if ix.get("resolved")
                else f" **The ranking does not resolve**: the expansion misses {100 * cv:.0f} % of the variance on "
                "runs it has not seen"
                + (
                    f" (at most {100 * pce.RESOLVED_ERROR:.0f} % for a ranking)"
                    if cv > pce.RESOLVED_ERROR
                    else f", and a top-{pce.TOP} interval is wider than ±{pce.HALF_WIDTH:g}"
                )
                + "."
            )
            md += [
                f"{LABELS[key]} ("
                + ("" if cv is None else f"CV error {cv:.3f}, ")
                + f"LOO error {ix['loo_error']:.3f}, degree {ix.get('degree', '–')}, "
                f"{ix['terms']} of {ix['candidates']} terms):{verdict}\n",
                _indices_table(pc["groups"], ix),
                "",
            ]
    t = data.get("train")
    if t:
        head = [f"`{p}`" for p in t["inputs"]]
        for q in range(t["npanto"]):
            head += [f"P{q + 1} {STAT[k].column}" for k in t["keys"]]
        head.append(STAT["uplift_mm"].column)
        md += [
            "**Each pantograph** (P1 the first; statistics over the analysis section while each is in it; uplift "
            "at the section's masts from the whole train)"
            + ("" if len(t["rows"]) < TRAIN_ROWS else ", the first variants")
            + "\n",
            markdown_table(
                head,
                [[f"{x:g}" for x in r[: len(t["inputs"])]] + [_f(x) for x in r[len(t["inputs"]) :]] for r in t["rows"]],
            ),
            "",
        ]
    for m in data["maps"]:
        digits = STAT[m["key"]].map_digits
        rows = [[f"{a:g}"] + [_f(z, digits) for z in zrow] for a, zrow in zip(m["row_values"], m["median"])]
        md += [
            f"**{LABELS[m['key']]}** over the grid, rows `{m['rows']}`, columns `{m['columns']}`"
            + (" (median over the other inputs)" if m["over_others"] else "")
            + ":\n",
            markdown_table([""] + [f"{b:g}" for b in m["column_values"]], rows),
            "",
        ]
    return "\n".join(md)


def report_dir(out: str | Path, results: str | Path | None = None) -> str:
    """Write report.md and the plots into the campaign directory `out` (and, with `results`,
    the figures as results file campaign-NAME.json with its Markdown); return the summary."""
    out = Path(out)
    data, cols, manifest = summarize(out)
    name = data["campaign"]
    body = render(data)
    md = (
        [f"# Campaign `{name}`\n"]
        + ([data["description"] + "\n"] if data["description"] else [])
        + [f"From `{data['source']}` (digest {data['digest']}), warpcat {data['warpcat']}.\n", body]
    )
    images = plot(out, data, cols, manifest) if cols is not None else []
    md += [f"![{p.stem}](plots/{p.name})\n" for p in images]
    if data.get("flagged"):
        md.append("**Flagged variants**\n")
        md.append(
            markdown_table(["variant", "status", "message"], [[str(v), s, m] for v, s, m in data["flagged"][:50]])
        )
        if len(data["flagged"]) > 50:
            md.append(f"\n... and {len(data['flagged']) - 50} more (the table's status and message columns).")
    (out / "report.md").write_text("\n".join(md) + "\n")
    if results is not None:
        data = {k: v for k, v in data.items() if k != "flagged"} | {"flagged_count": len(data.get("flagged", []))}
        blocks = {f"campaign-{name}": render_block} if name in SHIPPED else None
        for p in save(results, f"campaign-{name}", data, blocks=blocks):
            print(f"wrote {p}", file=sys.stderr)
    return summary_text(data, out)


def summary_text(data: dict, out: Path) -> str:
    """The few lines `warpcat report DIR` prints."""
    n, total = data["finished"], data["variants"]
    if not n:
        return f"{data['campaign']}: no chunk finished yet (0 of {total} variants)"
    lines = [
        f"{data['campaign']}: {n} of {total} variants finished"
        + ("" if n == total else " (partial: the campaign is still running or was interrupted)")
        + "; status "
        + ", ".join(f"{k} {v}" for k, v in data["status"].items())
    ]
    if data.get("span_seconds"):
        lines.append(
            f"{data['chunks_logged']} chunks: {_dur(data['span_seconds'])} wall, "
            f"{n / data['span_seconds']:.3f} variants/s"
        )
    lines += ["", f"{'statistic':34s} {'5 %':>9s} {'median':>9s} {'95 %':>9s}"]
    for key in STATISTICS:
        q = data["quantiles"][key] or [math.nan] * len(QUANTILES)
        nd = STAT[key].digits
        lines.append(f"{LABELS[key]:34s} {_f(q[1], nd):>9s} {_f(q[3], nd):>9s} {_f(q[5], nd):>9s}")
    ns = data["with_statistics"]
    lines.append("")
    lines += [f"failing {w}: {k} of {ns}" for w, k in data["criteria"]]
    for s_tab, e in data["en50318"].items():
        lines.append(
            f"EN 50318:2002 at {s_tab} km/h: {e['inside']['all']} of {e['variants']} variants inside all eight ranges"
        )
    for key in ONE_SIDED:
        if key in data["spearman"]:
            lines.append(
                f"inputs that matter most for {LABELS[key]}: "
                + ", ".join(f"{a} ({r:+.2f})" for a, r, _ in data["spearman"][key][:3])
            )
    lines += ["", f"wrote {out / 'report.md'} and {out / 'plots'}/"]
    return "\n".join(lines)


def plot(out: Path, data: dict, cols: dict, manifest: dict) -> list[Path]:
    """The PNG plots of the report: tornado charts, histograms, maps or curves over the grid."""
    import matplotlib  # lazy: matplotlib only for the plots, not for the figures or warpcat report --check

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy, as above

    plots = out / "plots"
    plots.mkdir(exist_ok=True)
    name, ns = data["campaign"], data["with_statistics"]
    has = np.isfinite(cols["std_N"])
    written = []

    def save(fig, fname):
        fig.tight_layout()
        fig.savefig(plots / fname, dpi=110)
        plt.close(fig)
        written.append(plots / fname)

    for key in ONE_SIDED:
        top = data["spearman"].get(key)
        if not top:
            continue
        fig, ax = plt.subplots(figsize=(9, 0.35 * len(top) + 1.4))
        lab = [a for a, _, _ in top][::-1]
        val = [r for _, r, _ in top][::-1]
        ax.barh(lab, val, color=["#c0392b" if v > 0 else "#2471a3" for v in val])
        ax.axvline(0, color="k", lw=0.8)
        lim = 2 / math.sqrt(max(ns - 1, 1))
        ax.axvspan(-lim, lim, color="0.85", zorder=0, label="chance level")
        ax.set_xlim(-1, 1)
        ax.set_xlabel(f"Spearman rho with {LABELS[key]}")
        ax.set_title(f"{name}: inputs ranked by |rho|\n({ns} variants)", fontsize=10)
        ax.legend(loc="lower right", fontsize=8)
        save(fig, f"tornado_{key}.png")
    if ns:
        fig, axes = plt.subplots(3, 3, figsize=(11, 8))
        for ax, key in zip(axes.flat, STATISTICS):
            ax.hist(cols[key][has], bins=min(40, max(5, ns // 10)), color="#5d6d7e")
            ax.set_xlabel(LABELS[key], fontsize=8)
            if key in ONE_SIDED:
                ax.axvline(STAT[key].criterion.limit, color="#c0392b", lw=1)
        fig.suptitle(f"{name}: {ns} variants")
        save(fig, "histograms.png")
    for m in data["maps"]:
        key = m["key"]
        crit, digits = STAT[key].criterion, STAT[key].map_digits - 1
        z = np.array(m["median"], dtype=float)
        nx, ny = len(m["column_values"]), len(m["row_values"])
        fig, ax = plt.subplots(figsize=(max(6.5, 2.0 + 0.5 * nx), max(3.8, 1.8 + 0.42 * ny)))
        im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis_r" if crit.upper else "viridis")
        ax.set_xticks(range(nx), [f"{v:g}" for v in m["column_values"]], rotation=90, fontsize=7)
        ax.set_yticks(range(ny), [f"{v:g}" for v in m["row_values"]], fontsize=7)
        ax.set_xlabel(m["columns"])
        ax.set_ylabel(m["rows"])
        lo, hi = np.nanmin(z), np.nanmax(z)
        for i in range(ny):
            for j in range(nx):
                if np.isfinite(z[i, j]):
                    shade = (z[i, j] - lo) / max(hi - lo, 1e-300)
                    dark = shade > 0.5 if crit.upper else shade < 0.5
                    bad = not crit.passes(z[i, j])
                    ax.text(
                        j,
                        i,
                        f"{z[i, j]:.{digits}f}" + ("*" if bad else ""),
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="w" if dark else "k",
                        fontweight="bold" if bad else "normal",
                    )
        fig.colorbar(im, ax=ax, label=LABELS[key])
        ax.set_title(f"{name}: {LABELS[key]}\n* criterion failed; blank: not run yet", fontsize=9)
        save(fig, f"map_{key}.png")
    sob, key = data.get("sobol"), SOBOL_PLOTTED
    if sob and sob["points"] and sob["points"][0]["indices"].get(key):
        ix = sob["points"][0]["indices"][key]
        k = np.arange(len(sob["groups"]))
        fig, ax = plt.subplots(figsize=(9, 0.45 * len(k) + 1.6))
        for shift, what, color in ((-0.2, "first", "#2471a3"), (0.2, "total", "#c0392b")):
            v = np.array(ix[what])
            ci = np.array(ix[f"{what}_ci"])
            ax.barh(k + shift, v, height=0.38, color=color, label="first order S" if what == "first" else "total ST")
            ax.errorbar(v, k + shift, xerr=[v - ci[:, 0], ci[:, 1] - v], fmt="none", ecolor="k", lw=0.8)
        ax.set_yticks(k, sob["groups"], fontsize=7)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlabel(f"Sobol index of {LABELS[key]} (95 % bootstrap intervals)")
        ax.legend(fontsize=8)
        ax.set_title(f"{name}: variance of {STAT[key].label} by input", fontsize=10)
        save(fig, f"sobol_{key}.png")
    spectra = _spectra(cols, manifest)
    if spectra is not None:
        axis, curves = spectra
        fig, ax = plt.subplots(figsize=(9, 4))
        for value, psd in curves:
            ax.semilogy(GRID_HZ, np.maximum(psd, 1e-6), label=f"{value:g}" if axis else None)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD [N²/Hz]")
        ax.set_title(
            f"{name}: contact-force spectrum over the analysis section, median over the variants"
            + (f" of each {axis}" if axis else ""),
            fontsize=9,
        )
        if axis:
            ax.legend(title=axis, fontsize=7, ncol=2)
        save(fig, "spectrum.png")
    grid = manifest.get("grid", [])
    if len(grid) == 1 and ns and cols[grid[0]["path"]].dtype != object:
        g, xv = grid[0], cols[grid[0]["path"]]
        fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
        for a, key in zip(axs, ONE_SIDED):
            vals = [v for v in g["values"] if np.any(has & (xv == v))]
            y = [cols[key][has & (xv == v)] for v in vals]
            a.fill_between(
                vals, [np.quantile(q, 0.05) for q in y], [np.quantile(q, 0.95) for q in y], alpha=0.3, label="5-95 %"
            )
            a.plot(vals, [np.median(q) for q in y], "o-", label="median")
            a.axhline(STAT[key].criterion.limit, color="#c0392b", lw=1)
            a.set_xlabel(g["path"])
            a.set_ylabel(LABELS[key])
        axs[0].legend()
        save(fig, "axis.png")
    return written


def _spectra(cols: dict, manifest: dict, most: int = 6):
    """(axis, [(value, median PSD at GRID_HZ)]) for the report's spectrum plot: the median over
    the variants at each of up to `most` values of the numeric grid axis with the most values
    (None as axis: one median over all); None without spectra in the table."""
    psd = cols.get("spectrum_psd_N2_per_hz")  # at GRID_HZ (older tables are read onto it)
    if psd is None or psd.ndim != 2 or psd.shape[1] != len(GRID_HZ):
        return None
    ok = np.isfinite(psd[:, 0])
    if not ok.any():
        return None
    grid = [g for g in manifest.get("grid", []) if cols[g["path"]].dtype != object]
    if not grid:
        return None, [(None, np.median(np.stack([psd[k] for k in np.flatnonzero(ok)]), axis=0))]
    g = max(grid, key=lambda g: len(g["values"]))
    values = g["values"]
    pick = [values[i] for i in np.unique(np.linspace(0, len(values) - 1, min(most, len(values))).round().astype(int))]
    curves = []
    for value in pick:
        m = ok & (cols[g["path"]] == value)
        if m.any():
            curves.append((value, np.median(np.stack([psd[k] for k in np.flatnonzero(m)]), axis=0)))
    return g["path"], curves


def _indices_table(groups: list[str], ix: dict) -> str:
    """Each group's first-order and total Sobol index with its 95 % interval, as Markdown."""
    rows = [
        [name, f"{s:.3f}", f"[{a:.3f}, {b:.3f}]", f"{t:.3f}", f"[{c:.3f}, {d:.3f}]"]
        for name, s, (a, b), t, (c, d) in zip(groups, ix["first"], ix["first_ci"], ix["total"], ix["total_ci"])
    ]
    return markdown_table(["input", "S", "95 %", "ST", "95 %"], rows)


def render_block(data: dict) -> str:
    """Block campaign-NAME of the docs: the campaign's name, file and version above its tables."""
    return (
        f"Campaign `{data['campaign']}` (`sweeps/{Path(data['source']).name}`), warpcat {data['warpcat']}."
        f"\n\n" + render(data, top=5)
    )


def render_acceptance(data: dict) -> str:
    """Block acceptance-NAME of the docs: the probability of non-compliance of a campaign."""
    if not data.get("acceptance"):
        return f"Campaign `{data['campaign']}` names no [acceptance].\n"
    head = f"Campaign `{data['campaign']}` (`sweeps/{Path(data['source']).name}`), warpcat {data['warpcat']}.\n\n"
    return head + "\n".join(compliance.render(data["acceptance"], lambda name: _dropper_label_of(name, data)))


SHIPPED = (
    "speed_tension",
    "dropper_tolerance_mc",
    "line_55m_train",
    "sobol_tolerances",
    "sobol_pce",
    "sobol_pce_250",
    "sobol_saltelli_250",
)
"""The campaigns of sweeps/ whose figures docs/campaigns.md shows (results/campaign-NAME.json, block
campaign-NAME)."""
