"""``warpcat report DIR``: what a campaign found, as report.md and PNG plots beside its table.

It reads whatever chunks are finished, so it works on a campaign that is still running or
was interrupted (the report says how many variants it covers). Statistics are taken over the
rows that have them (status ok or not_converged; the count of each status is shown).
"""

from __future__ import annotations

import json
import math
from datetime import datetime
from pathlib import Path

import numpy as np

from . import en50318 as en
from .campaign import STATISTICS
from .fields import LENGTH_ERROR
from .sweep import LOG, read_manifest, read_table

LABELS = {key: f"{label} [{unit}]" for key, label, unit in en.QUANTITIES}
LABELS["sigma_over_fm"] = "sigma / Fm [-]"
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
CRITERIA = (("sigma_over_fm", "sigma / Fm < 0.3", lambda r: r["sigma_over_fm"] < 0.3),
            ("stat_min_N", "Fm - 3 sigma > 0 N", lambda r: r["stat_min_N"] > 0.0),
            ("contact_loss_pct", "no contact loss", lambda r: r["contact_loss_pct"] == 0.0))
"""The usual quality criteria of a contact-force record: key, wording, test on the columns."""
TARGETS = ("sigma_over_fm", "stat_min_N", "max_N", "uplift_mm")
"""Statistics whose rank correlation with every input is reported."""
FIXED = {"campaign", "variant", "grid_point", "sample", "chunk", "status", "message", "en50318_pass", "integrator",
         "dt_s", "elements", "max_iterations", "static_contact_force_N", *STATISTICS}


def _columns(table) -> dict[str, np.ndarray]:
    out = {}
    for name in table.column_names:
        col = table.column(name).to_pylist()
        if col and isinstance(next((c for c in col if c is not None), None), list):
            out[name] = np.array([c if c is not None else [] for c in col], dtype=float)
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
            out[f"{p} (rms of the line)"] = np.sqrt(np.mean(x ** 2, axis=1))
            for j in range(x.shape[1]):
                out[f"{p}[{j}]"] = x[:, j]
        else:
            out[p] = x
    return {k: v for k, v in out.items() if np.nanstd(v) > 0}


def spearman(inputs: dict[str, np.ndarray], y: np.ndarray) -> list[tuple[str, float, float]]:
    """(input, Spearman rho, p-value) for every input, largest |rho| first."""
    from scipy import stats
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
    import tomllib
    j = int(name[len(LENGTH_ERROR) + 1:-1])
    pos = tomllib.loads(manifest["design_toml"])["catenary"]["droppers"]["positions"]
    span = tomllib.loads(manifest["design_toml"])["catenary"]["span_length"]
    s, i = divmod(j, len(pos))
    return f"dropper {j} (span {s + 1}, x = {s * span + pos[i]:g} m)"


def _md_table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _f(x: float, nd: int = 2) -> str:
    return "–" if not np.isfinite(x) else f"{x:.{nd}f}"


def _timing(out: Path) -> tuple[float, float, int] | None:
    """(computing seconds summed over chunks, first-to-last wall span [s], chunks) from the log."""
    p = out / LOG
    if not p.exists():
        return None
    done = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
    done = [e for e in done if e["status"] in ("done", "failed")]
    if not done:
        return None
    t = sorted(datetime.fromisoformat(e["time"]).timestamp() - e["seconds"] for e in done)
    end = max(datetime.fromisoformat(e["time"]).timestamp() for e in done)
    return sum(e["seconds"] for e in done), end - t[0], len(done)


def report_dir(out: str | Path) -> str:
    """Write report.md and the plots into the campaign directory `out`; return the summary."""
    out = Path(out)
    manifest = read_manifest(out)
    if manifest is None:
        from .errors import DesignError
        raise DesignError("DIR", str(out), "is not a campaign directory (no manifest.json): give the --out of a sweep")
    table = read_table(out)
    md, summary = [], []
    name, total = manifest["campaign"], manifest["variants"]
    md.append(f"# Campaign `{name}`\n")
    if manifest.get("description"):
        md.append(manifest["description"] + "\n")
    md.append(f"From `{manifest['source']}` (digest {manifest['digest']}), warpcat {manifest['warpcat']}.\n")
    if table is None:
        text = f"{name}: no chunk finished yet (0 of {total} variants)"
        (out / "report.md").write_text("\n".join(md) + "\n" + text + "\n")
        return text
    cols = _columns(table)
    n = len(cols["variant"])
    status = cols["status"]
    counts = {s: int(np.sum(status == s)) for s in dict.fromkeys(status.tolist())}
    head = (f"{name}: {n} of {total} variants finished" + ("" if n == total else
            " (partial: the campaign is still running or was interrupted)")
            + "; status " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    summary.append(head)
    md.append(head + "\n")
    timing = _timing(out)
    if timing:
        busy, span, nchunk = timing
        line = (f"{nchunk} chunks in the log: {busy / 60:.1f} min of chunk time, {span / 60:.1f} min from the first "
                f"chunk's start to the last one's end, {n / span:.3f} variants/s" if span > 0 else "")
        if line:
            summary.append(line)
            md.append(line + "\n")
    has = np.isfinite(cols["std_N"])
    ns = int(has.sum())

    # quantiles
    qhead = ["statistic", "n", "min", "5 %", "25 %", "median", "75 %", "95 %", "max"]
    qrows = []
    for key in STATISTICS:
        x = cols[key][has]
        q = np.quantile(x, QUANTILES) if len(x) else [math.nan] * len(QUANTILES)
        nd = 3 if key == "sigma_over_fm" else 2
        qrows.append([LABELS[key], str(len(x))] + [_f(v, nd) for v in q])
    md += ["## Statistics over the variants\n", _md_table(qhead, qrows), ""]
    summary.append("")
    summary.append(f"{'statistic':34s} {'5 %':>9s} {'median':>9s} {'95 %':>9s}")
    for r in qrows:
        summary.append(f"{r[0]:34s} {r[3]:>9s} {r[5]:>9s} {r[7]:>9s}")

    # quality criteria
    crow = []
    fails_any = np.zeros(ns, dtype=bool)
    sub = {k: cols[k][has] for k in STATISTICS}
    for key, wording, test in CRITERIA:
        fail = ~test(sub)
        fails_any |= fail
        crow.append([wording, f"{int(fail.sum())}", f"{100 * fail.mean():.1f} %" if ns else "–"])
    crow.append(["any of them", f"{int(fails_any.sum())}", f"{100 * fails_any.mean():.1f} %" if ns else "–"])
    md += ["## Quality criteria\n", f"Variants failing each criterion, of the {ns} with statistics:\n",
           _md_table(["criterion", "failing", "share"], crow), ""]
    summary.append("")
    summary += [f"failing {r[0]}: {r[1]} ({r[2]})" for r in crow]

    # EN 50318 ranges where the speed has them
    speed = cols.get("run.speed_kmh")
    if speed is None or speed.dtype == object:
        import tomllib
        speed = np.full(n, float(tomllib.loads(manifest["design_toml"])["run"]["speed_kmh"]))
    md.append("## EN 50318:2002 ranges\n")
    en_lines = []
    for s_tab in en.RANGES_2002:
        m = has & (np.abs(speed - s_tab) < 1e-9)
        if not m.any():
            continue
        rows = []
        inside_all = np.ones(int(m.sum()), dtype=bool)
        for key, label, unit in en.QUANTITIES:
            lo, hi = en.RANGES_2002[s_tab][key]
            x = cols[key][m]
            inside = (x >= lo - 1e-9) & (x <= hi + 1e-9)
            inside_all &= inside
            rows.append([f"{label} [{unit}]", f"{lo:g} – {hi:g}", f"{100 * inside.mean():.1f} %"])
        rows.append(["all eight", "", f"{100 * inside_all.mean():.1f} %"])
        md += [f"At {s_tab} km/h ({int(m.sum())} variants), share inside each range:\n",
               _md_table(["quantity", "range", "inside"], rows), ""]
        en_lines.append(f"EN 50318:2002 at {s_tab} km/h: {100 * inside_all.mean():.1f} % of {int(m.sum())} variants "
                        f"inside all eight ranges")
    if not en_lines:
        md.append("No variant runs at 250 or 300 km/h, the only speeds the standard tabulates.\n")
    summary += [""] + en_lines if en_lines else []

    # what matters: Spearman rank correlation
    inputs = inputs_of({k: v[has] for k, v in cols.items()}, manifest)
    plots = out / "plots"
    plots.mkdir(exist_ok=True)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    md.append("## Inputs that matter (Spearman rank correlation)\n")
    if inputs and ns >= 3:
        md.append(f"Noise level for {ns} variants: |rho| about {2 / math.sqrt(max(ns - 1, 1)):.2f} (two standard "
                  "errors) arises by chance; p is the two-sided p-value of no correlation.\n")
        summary.append("")
        for key in TARGETS:
            ranked = spearman(inputs, cols[key][has])
            if not ranked:
                continue
            top = ranked[:12]
            md += [f"**{LABELS[key]}**\n", _md_table(["input", "rho", "p"],
                   [[_dropper_label(a, manifest), f"{r:+.3f}", f"{p:.2g}"] for a, r, p in top]), ""]
            if key in ("sigma_over_fm", "stat_min_N"):
                summary.append(f"inputs that matter most for {LABELS[key]}: " + ", ".join(
                    f"{_dropper_label(a, manifest)} ({r:+.2f})" for a, r, _ in top[:3]))
                fig, ax = plt.subplots(figsize=(7, 0.35 * len(top) + 1.2))
                lab = [_dropper_label(a, manifest) for a, _, _ in top][::-1]
                val = [r for _, r, _ in top][::-1]
                ax.barh(lab, val, color=["#c0392b" if v > 0 else "#2471a3" for v in val])
                ax.axvline(0, color="k", lw=0.8)
                lim = 2 / math.sqrt(max(ns - 1, 1))
                ax.axvspan(-lim, lim, color="0.85", zorder=0, label="chance level")
                ax.set_xlim(-1, 1)
                ax.set_xlabel(f"Spearman rho with {LABELS[key]}")
                ax.set_title(f"{name}: inputs ranked by |rho| ({ns} variants)")
                ax.legend(loc="lower right", fontsize=8)
                fig.tight_layout()
                fname = f"tornado_{key}.png"
                fig.savefig(plots / fname, dpi=110)
                plt.close(fig)
                md.append(f"![tornado {key}](plots/{fname})\n")
    else:
        md.append("No input varies among the finished variants.\n")

    # histograms
    if ns:
        fig, axes = plt.subplots(3, 3, figsize=(11, 8))
        for ax, key in zip(axes.flat, STATISTICS):
            ax.hist(cols[key][has], bins=min(40, max(5, ns // 10)), color="#5d6d7e")
            ax.set_xlabel(LABELS[key], fontsize=8)
            if key == "sigma_over_fm":
                ax.axvline(0.3, color="#c0392b", lw=1)
            if key == "stat_min_N":
                ax.axvline(0.0, color="#c0392b", lw=1)
        fig.suptitle(f"{name}: {ns} variants")
        fig.tight_layout()
        fig.savefig(plots / "histograms.png", dpi=100)
        plt.close(fig)
        md += ["## Histograms\n", "![histograms](plots/histograms.png)\n"]

    # maps over the grid
    grid = manifest.get("grid", [])
    if len(grid) >= 2 and ns:
        axes_ = sorted(range(len(grid)), key=lambda i: -len(grid[i]["values"]))[:2]
        ax_y, ax_x = sorted(axes_)
        gy, gx = grid[ax_y], grid[ax_x]
        md.append("## Maps over the grid\n")
        if len(grid) > 2 or manifest.get("vary"):
            md.append("Each cell is the median over the other grid axes and the samples.\n")
        for key, title, bad in (("sigma_over_fm", "sigma / Fm", lambda z: z >= 0.3),
                                ("stat_min_N", "Fm - 3 sigma [N]", lambda z: z <= 0.0)):
            z = np.full((len(gy["values"]), len(gx["values"])), math.nan)
            yv, xv = cols[gy["path"]], cols[gx["path"]]
            for i, a in enumerate(gy["values"]):
                for j, b in enumerate(gx["values"]):
                    m = has & (yv == a) & (xv == b)
                    if m.any():
                        z[i, j] = np.median(cols[key][m])
            fig, ax = plt.subplots(figsize=(max(6.5, 2.0 + 0.5 * len(gx["values"])),
                                            max(3.8, 1.8 + 0.42 * len(gy["values"]))))
            im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis_r" if key == "sigma_over_fm" else "viridis")
            ax.set_xticks(range(len(gx["values"])), [f"{v:g}" for v in gx["values"]], rotation=90, fontsize=7)
            ax.set_yticks(range(len(gy["values"])), [f"{v:g}" for v in gy["values"]], fontsize=7)
            ax.set_xlabel(gx["path"])
            ax.set_ylabel(gy["path"])
            for i in range(z.shape[0]):
                for j in range(z.shape[1]):
                    if np.isfinite(z[i, j]):
                        shade = (z[i, j] - np.nanmin(z)) / max(np.nanmax(z) - np.nanmin(z), 1e-300)
                        dark = shade > 0.5 if key == "sigma_over_fm" else shade < 0.5
                        label = f"{z[i, j]:.2f}" if key == "sigma_over_fm" else f"{z[i, j]:.0f}"
                        ax.text(j, i, label + ("*" if bad(z[i, j]) else ""), ha="center", va="center",
                                fontsize=6, color="w" if dark else "k",
                                fontweight="bold" if bad(z[i, j]) else "normal")
            fig.colorbar(im, ax=ax, label=title)
            ax.set_title(f"{name}: {title}\n* criterion failed; blank: not run yet", fontsize=9)
            fig.tight_layout()
            fname = f"map_{key}.png"
            fig.savefig(plots / fname, dpi=110)
            plt.close(fig)
            md.append(f"![map {key}](plots/{fname})\n")
            rows = [[f"{a:g}"] + [_f(z[i, j], 3 if key == "sigma_over_fm" else 1) for j in range(len(gx["values"]))]
                    for i, a in enumerate(gy["values"])]
            md += [f"{title}, rows {gy['path']}, columns {gx['path']}:\n",
                   _md_table([""] + [f"{b:g}" for b in gx["values"]], rows), ""]
    elif len(grid) == 1 and ns:
        g = grid[0]
        xv = cols[g["path"]]
        if xv.dtype != object:
            fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
            for a, (key, ref) in zip(ax, (("sigma_over_fm", 0.3), ("stat_min_N", 0.0))):
                vals = [v for v in g["values"] if np.any(has & (xv == v))]
                med = [np.median(cols[key][has & (xv == v)]) for v in vals]
                lo = [np.quantile(cols[key][has & (xv == v)], 0.05) for v in vals]
                hi = [np.quantile(cols[key][has & (xv == v)], 0.95) for v in vals]
                a.fill_between(vals, lo, hi, alpha=0.3, label="5-95 %")
                a.plot(vals, med, "o-", label="median")
                a.axhline(ref, color="#c0392b", lw=1)
                a.set_xlabel(g["path"])
                a.set_ylabel(LABELS[key])
            ax[0].legend()
            fig.tight_layout()
            fig.savefig(plots / "axis.png", dpi=100)
            plt.close(fig)
            md += ["## Along the grid axis\n", "![axis](plots/axis.png)\n"]

    bad = [(int(v), s, msg) for v, s, msg in zip(cols["variant"], status, cols["message"]) if s != "ok"]
    if bad:
        md.append("## Flagged variants\n")
        md.append(_md_table(["variant", "status", "message"], [[str(v), s, str(msg)] for v, s, msg in bad[:50]]))
        if len(bad) > 50:
            md.append(f"\n... and {len(bad) - 50} more (the table's status and message columns).")
        md.append("")
    (out / "report.md").write_text("\n".join(md) + "\n")
    summary.append("")
    summary.append(f"wrote {out / 'report.md'} and {plots}/")
    return "\n".join(summary)
