"""``warpcat bench``: throughput of the Warp drivers by batch size, next to the SciPy reference.

Each measurement runs `steps` time steps of a batch after a warm-up that compiles the
kernels; rates are ratios within one run, so a noisy machine shifts all of them together.
Two cases per integrator:

- ``speed-spread``: the design with the speeds spread over the batch (200..300 km/h);
- ``monte-carlo``: the design at 250 km/h with every dropper's unstressed length off by a
  N(0, 5 mm) error, every variant its own draw (fixed seed), so every variant has its own
  static state. Its full-run time for MONTE_CARLO_BATCH variants is projected from the
  measured setup time and throughput.
- ``tolerance``: the Monte Carlo case with both tensions off by up to +-2 % (uniform), as
  sweeps/dropper_tolerance_mc.toml: every variant its own matrix group. Newmark runs it in
  mixed packs and, for comparison, a variant a thread (packing 'scalar').
"""

from __future__ import annotations

import math
import os

import numpy as np

from warpcat.checks import check_count
from warpcat.design.presets import preset
from warpcat.device import get_device
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import DEFAULT_ELEMENTS, SCHEMES
from warpcat.dynamics.integrators import NAMES as INTEGRATORS
from warpcat.errors import DesignError
from warpcat.post.window import answer_steps
from warpcat.publish.tables import markdown_table
from warpcat.reference.scipy_newmark import reference_run
from warpcat.studies import ceiling

CASES = ("speed-spread", "monte-carlo", "tolerance")
"""The benchmark cases, in the order they are measured."""

SPEED_SPREAD_KMH = (200.0, 300.0)
"""Speed range of the speed-spread case (one variant: 250 km/h)."""

MONTE_CARLO_SPEED_KMH = 250.0
MONTE_CARLO_SIGMA_M = 0.005
"""Standard deviation of the dropper-length errors of the Monte Carlo case [m]."""
MONTE_CARLO_SEED = 50318
MONTE_CARLO_BATCH = 1024
"""Batch size whose full Monte Carlo run time the benchmark projects."""
WARMUP_BATCH = 16
"""Largest batch of the warm-up runs (every packing of a case appears from 16 variants on)."""
RECORDED_MASTS = "analysis"
"""The recorder of the measured batches holds the CW at the analysis section's masts, as a
study's does (warpcat sweep): the statistics need no others."""
TENSION_DRIFT = 0.02
"""Half-width of the tension drift of the tolerance case [-]."""

FORMAT = 2
"""Version of the results file (1: the first, without cases; still rendered)."""


def default_batches(is_cuda: bool) -> list[int]:
    """Batch sizes measured when none are given."""
    return [1, 16, 256, 1024] + ([10_000] if is_cuda else [])


def monte_carlo_overrides(design, nv: int, seed: int = MONTE_CARLO_SEED) -> dict:
    """The Monte Carlo case: N(0, 5 mm) dropper-length errors, one draw per dropper and
    variant, at 250 km/h. The same seed gives the same first variants at every batch size."""
    nd = design.catenary.line().n_droppers
    rng = np.random.default_rng(seed)
    return {"dropper_offset": rng.normal(0.0, MONTE_CARLO_SIGMA_M, (nv, nd)), "speed_kmh": [MONTE_CARLO_SPEED_KMH]}


def tolerance_overrides(design, nv: int, seed: int = MONTE_CARLO_SEED) -> dict:
    """The tolerance case: the Monte Carlo case with the CW and MW tensions times (1 + x),
    x uniform in [-TENSION_DRIFT, TENSION_DRIFT], every variant its own draw."""
    ov = monte_carlo_overrides(design, nv, seed)
    rng = np.random.default_rng(seed + 1)
    c = design.catenary
    ov["cw_tension"] = c.contact_wire.tension * (1 + rng.uniform(-TENSION_DRIFT, TENSION_DRIFT, nv))
    ov["mw_tension"] = c.messenger_wire.tension * (1 + rng.uniform(-TENSION_DRIFT, TENSION_DRIFT, nv))
    return ov


def speed_spread_overrides(nv: int) -> dict:
    """The speed-spread case: speeds evenly over SPEED_SPREAD_KMH (one variant: 250 km/h)."""
    return {"speed_kmh": list(np.linspace(*SPEED_SPREAD_KMH, nv)) if nv > 1 else [250.0]}


def full_run_steps(design, speed_kmh: float, dt: float) -> int:
    """Time steps of one variant's whole run (pantograph from x0 to x1)."""
    x0, x1 = design.span_range()
    return int(math.ceil((x1 - x0) / (speed_kmh / 3.6 * dt)))


def check_options(batches, steps, threads, cases, integrators) -> None:
    """Refuse bad options, naming the option, the value and the allowed range (steps None: full runs)."""
    """DesignError naming the option, the value and what is allowed."""
    if steps is not None:
        check_count("--steps", steps)
    for nv in batches or []:
        check_count("--batches", nv, each=True)
    check_count("--threads", threads)
    for option, given, allowed in (("--cases", cases, CASES), ("--integrators", integrators, INTEGRATORS)):
        if given is not None and len(given) == 0:
            raise DesignError(option, [], f"must name at least one of {', '.join(allowed)}")
        for x in given or []:
            if x not in allowed:
                raise DesignError(option, x, f"each must be one of {', '.join(allowed)}")


def _reset_peak_memory() -> None:
    """Start a new high-water mark of the process's resident memory (Linux; elsewhere a no-op)."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass


def _peak_memory_GiB() -> float | None:
    """The process's peak resident memory since the last reset [GiB] (Linux VmHWM; None elsewhere)."""
    try:
        with open("/proc/self/status") as fh:
            kib = next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:"))
    except (OSError, StopIteration, ValueError):
        return None
    return kib / 2**20


def _finite(x):
    """x as a float, or None where it is not a finite number (strict JSON)."""
    x = float(x)
    return x if math.isfinite(x) else None


def bench(
    design=None,
    batches: list[int] | None = None,
    steps: int | None = 200,
    device: str = "cpu",
    reference: bool = True,
    threads: int | None = None,
    cases: list[str] | None = None,
    integrators: list[str] | None = None,
    log=None,
    with_ceiling: bool = True,
) -> dict:
    """Measure and return the results-file content: one row per integrator, case and batch,
    the SciPy reference, the projected Monte Carlo run and (`with_ceiling`, on a CPU with gcc) the
    plain-C ceiling. `log(str)` gets a line per measurement (progress)."""

    threads = (os.cpu_count() or 1) if threads is None else threads
    check_options(batches, steps, threads, cases, integrators)
    cases = [c for c in CASES if c in (cases or CASES)]
    integrators = [i for i in INTEGRATORS if i in (integrators or INTEGRATORS)]
    batches = list(dict.fromkeys(batches)) if batches else None
    log = log or (lambda s: None)
    dev = get_device(device)
    if batches is None:
        batches = default_batches(dev.is_cuda)
    design = design or preset("en50318-2002")

    ref = None
    if reference:
        r = reference_run(design, max_steps=steps)
        n = int(np.sum(r.nsteps))
        rate = n / r.wall_s
        ref = {
            "integrator": "scipy-reference (newmark)",
            "case": "reference",
            "batch": 1,
            "speed_kmh": float(r.speed_kmh[0]),
            "elements": r.mesh.elements_between_droppers,
            "dt_s": r.dt,
            "steps": n,
            "wall_s": r.wall_s,
            "variant_steps_per_s": rate,
            "sim_s_per_wall_s": rate * r.dt,
            "setup_s": r.prepare_s,
            "threads": 1,
        }
        log(f"bench: scipy reference: {n} steps in {r.wall_s:.2f} s")

    def overrides(case: str, nv: int) -> dict:
        return {
            "speed-spread": lambda: speed_spread_overrides(nv),
            "monte-carlo": lambda: monte_carlo_overrides(design, nv),
            "tolerance": lambda: tolerance_overrides(design, nv),
        }[case]()

    rows = []
    for integ in integrators:
        configs = [
            (c, nv, lanes)
            for c in cases
            for nv in batches
            for lanes in ([None, 1] if c == "tolerance" and SCHEMES[integ].mixes(design) and nv > 1 else [None])
        ]
        # compile / load every kernel the measurements use (the packing depends on the case and on
        # whether the batch is a lone variant), so no timed loop includes a compilation
        for case, lanes in dict.fromkeys((c, lanes) for c, _, lanes in configs):
            for nv in sorted({min(nv, WARMUP_BATCH) for c, nv, la in configs if (c, la) == (case, lanes)}):
                run_batch(
                    design,
                    overrides(case, nv),
                    integrator=integ,
                    max_steps=2,
                    device=device,
                    threads=threads,
                    lanes=lanes,
                    masts=RECORDED_MASTS,
                )
        for case, nv, lanes in configs:
            ov = overrides(case, nv)
            _reset_peak_memory()
            r = run_batch(
                design,
                ov,
                integrator=integ,
                max_steps=steps,
                device=device,
                threads=threads,
                lanes=lanes,
                masts=RECORDED_MASTS,
            )
            n = int(np.sum(r.nsteps))  # variants refused by the checks run no steps
            rate = n / r.wall_s if r.wall_s > 0 else float("inf")
            rows.append(
                {
                    "integrator": integ,
                    "case": case,
                    "packing": r.packing,
                    "batch": nv,
                    "elements": r.mesh.elements_between_droppers,
                    "dt_s": r.dt,
                    "steps": int(np.max(r.nsteps)),
                    # steps the runs did not take because their answers were complete
                    "steps_saved": int(np.sum(r.line_steps) - np.sum(r.nsteps)) if steps is None else None,
                    "variants_run": int(np.count_nonzero(r.nsteps)),
                    "wall_s": r.wall_s,
                    "variant_steps_per_s": _finite(rate),
                    "sim_s_per_wall_s": _finite(rate * r.dt),
                    "setup_s": r.prepare_s,
                    "setup_per_variant_ms": 1e3 * r.prepare_s / nv,
                    "memory_per_variant_KiB": r.device_bytes / nv / 1024,
                    "host_peak_GiB": _peak_memory_GiB(),
                    "vs_scipy": _finite(rate * r.dt / ref["sim_s_per_wall_s"]) if ref else None,
                    # host threads the batch is split over (a GPU runs it from one)
                    "threads": min(threads, nv) if dev.is_cpu else None,
                }
            )
            log(
                f"bench: {integ} {case} batch {nv} ({r.packing}): setup {r.prepare_s:.2f} s, time loop {r.wall_s:.2f} s"
            )
            del r  # its traces would stay in memory through the next row (and in its host peak)

    projection = []
    for integ, case, packing in [
        (i, c, p) for i in integrators for c in ("monte-carlo", "tolerance") for p in ("group", "mixed", "scalar")
    ]:
        of_case = [r for r in rows if r["integrator"] == integ and r["case"] == case and r["variant_steps_per_s"]]
        if any(r["batch"] > 1 for r in of_case):  # a lone variant only when nothing larger was measured
            of_case = [r for r in of_case if r["batch"] > 1]
        mc = [r for r in of_case if r.get("packing") == packing]
        if not mc:
            continue
        # the measured batch nearest MONTE_CARLO_BATCH from below (else the smallest above)
        below = [r for r in mc if r["batch"] <= MONTE_CARLO_BATCH]
        src = max(below, key=lambda r: r["batch"]) if below else min(mc, key=lambda r: r["batch"])
        line = full_run_steps(design, MONTE_CARLO_SPEED_KMH, src["dt_s"])
        full = int(
            answer_steps(design.run, design.catenary, design.behind, MONTE_CARLO_SPEED_KMH, src["dt_s"])
        )  # a run stops there
        setup = (
            src["setup_s"]
            if src["batch"] == MONTE_CARLO_BATCH
            else src["setup_per_variant_ms"] * 1e-3 * MONTE_CARLO_BATCH
        )
        loop = full / src["variant_steps_per_s"] * MONTE_CARLO_BATCH
        projection.append(
            {
                "integrator": integ,
                "case": case,
                "packing": packing,
                "batch": MONTE_CARLO_BATCH,
                "from_batch": src["batch"],
                "speed_kmh": MONTE_CARLO_SPEED_KMH,
                "dt_s": src["dt_s"],
                "full_run_steps": full,
                "line_steps": line,
                "setup_s": setup,
                "time_loop_s": loop,
                "total_s": setup + loop,
                "projected": True,
            }
        )

    ceiling = _ceiling(design, log) if (with_ceiling and dev.is_cpu and "newmark" in integrators) else None
    return {
        "format": FORMAT,
        "device": f"{dev.alias} ({dev.name})",
        "steps": steps,
        "threads": threads,
        "ceiling": ceiling,
        "cpu_count": os.cpu_count(),
        "batches": batches,
        "cases": cases,
        "integrators": integrators,
        "monte_carlo": {"sigma_m": MONTE_CARLO_SIGMA_M, "seed": MONTE_CARLO_SEED, "speed_kmh": MONTE_CARLO_SPEED_KMH},
        "reference": ref,
        "rows": rows,
        "projection": projection,
        "recorded_masts": RECORDED_MASTS,
        "stops": "answer",  # runs stop where their answers are complete (older files: the line's end)
    }


def _ceiling(design, log, steps: int = 200) -> dict | None:
    """The plain-C Newmark step (warpcat.studies.ceiling, gcc -O3 -march=native) on one core, scalar and
    in a pack of 8, next to the Warp kernel on one thread with the same work: one variant
    (scalar) and one pack of 8 at 250 km/h, `steps` steps, the best of 3 runs."""
    if ceiling.unavailable() is not None:
        return None
    out = {}
    for lanes in (8, 1):
        c = ceiling.measure(design, elements=DEFAULT_ELEMENTS["newmark"], dt=SCHEMES["newmark"].default_dt, lanes=lanes)
        ov = {"speed_kmh": [250.0] * lanes}
        run_batch(design, ov, integrator="newmark", max_steps=2, threads=1, lanes=lanes)  # compile
        # best of 3: one short run is at the mercy of the machine's other work
        wall = min(
            run_batch(design, ov, integrator="newmark", max_steps=steps, threads=1, lanes=lanes).wall_s
            for _ in range(3)
        )
        warp_ns = 1e9 * wall / (lanes * steps)
        out[f"lanes_{lanes}"] = {
            "c_ns_per_variant_step": c["ns_per_variant_step"],
            "warp_ns_per_variant_step": warp_ns,
            "warp_share_of_c": c["ns_per_variant_step"] / warp_ns,
            "flops_per_variant_step": c["flops_per_variant_step"],
            "bytes_per_variant_step": c["bytes_per_variant_step"],
            "c_share_of_peak": c["share_of_peak"],
            "warp_share_of_peak": ceiling.share_of_peak(c["flops_per_variant_step"] / warp_ns, c["fma_peak_gflops"]),
            "fma_peak_gflops": c["fma_peak_gflops"],
            "fma_peak_build": c["fma_peak_build"],
            "warp_gb_per_s": c["bytes_per_variant_step"] / warp_ns,
            "bandwidth_gbs": ceiling.bandwidth_gbs(),
            "compiler": c["compiler"],
            "flags": c["flags"],
        }
        log(
            f"bench: C ceiling, {lanes} lanes: C {c['ns_per_variant_step']:.0f}, Warp {warp_ns:.0f} ns per variant-step"
        )
    return out


def _num(x, spec: str) -> str:
    return "–" if x is None or x != x else format(x, spec)


def full_run_name(integrators: list[str]) -> str:
    """Results file of a --full-run: bench-full-INTEGRATOR for one integrator, else bench-full."""
    return f"bench-full-{integrators[0]}" if len(integrators) == 1 else "bench-full"


def render(data: dict) -> str:
    """The throughput table and the projected Monte Carlo run."""
    if data.get("format", 1) < 2:
        return _render_v1(data)
    mc = data["monte_carlo"]
    head = [
        "integrator",
        "case",
        "packing",
        "batch",
        "threads",
        "elements",
        "dt [s]",
        "wall s",
        "variant-steps/s",
        "sim s / wall s",
        "vs scipy",
        "setup s",
        "setup ms / variant",
        "memory KiB / variant",
        "host peak GiB",
    ]
    early = data.get("stops") == "answer"
    per = (
        f"whole runs (every variant {'until its answer is complete' if early else 'to the end of the line'})"
        if data["steps"] is None
        else f"{data['steps']} steps per measurement"
    )
    cpu = (data.get("provenance") or {}).get("processor")
    lines = [
        f"`warpcat bench` on {data['device']}{f', {cpu}' if cpu else ''}, {per}, up to {data['threads']} threads:",
        "",
    ]
    rows = []
    ref = data.get("reference")
    if ref:
        rows.append(
            [
                f"{ref['integrator']}",
                f"{ref['case']}",
                "–",
                "1",
                "1",
                f"{ref['elements']}",
                f"{ref['dt_s']:.2e}",
                f"{ref['wall_s']:.3g}",
                f"{ref['variant_steps_per_s']:.0f}",
                f"{ref['sim_s_per_wall_s']:.3f}",
                "1.0",
                f"{ref['setup_s']:.3g}",
                f"{1e3 * ref['setup_s']:.0f}",
                "–",
                "–",
            ]
        )
    for r in data["rows"]:
        rows.append(
            [
                f"{r['integrator']}",
                f"{r['case']}",
                f"{r.get('packing', '–')}",
                f"{r['batch']}",
                _num(r["threads"], "d"),
                f"{r['elements']}",
                f"{r['dt_s']:.2e}",
                f"{r['wall_s']:.3g}",
                _num(r["variant_steps_per_s"], ".0f"),
                _num(r["sim_s_per_wall_s"], ".3f"),
                _num(r["vs_scipy"], ".1f"),
                f"{r['setup_s']:.3g}",
                f"{r['setup_per_variant_ms']:.1f}",
                f"{r['memory_per_variant_KiB']:.0f}",
                _num(r.get("host_peak_GiB"), ".2f"),
            ]
        )
    lines.append(markdown_table(head, rows))
    lines += [
        "",
        "wall s: the time loop; setup s: statics, matrices and device arrays (`prepare_s`); "
        "vs scipy: simulated seconds per wall second relative to the SciPy reference (each "
        "integrator on its own default mesh and step); speed-spread: speeds "
        f"{SPEED_SPREAD_KMH[0]:.0f}..{SPEED_SPREAD_KMH[1]:.0f} km/h over the batch; monte-carlo: "
        f"{mc['speed_kmh']:.0f} km/h, every dropper length off by N(0, {1e3 * mc['sigma_m']:.0f} mm), "
        f"every variant its own draw (seed {mc['seed']}); tolerance: the same with both tensions "
        f"off by up to ±{100 * TENSION_DRIFT:.0f} % (every variant its own matrix group); packing: "
        "group (packs of 8 of one matrix group), mixed (packs of 8 of any groups) or scalar (a "
        "variant a thread)."
        + (
            " memory: the batch's device arrays per variant, the recorder holding the CW at the "
            "analysis section's masts only, as a study's does."
            if data.get("recorded_masts") == "analysis"
            else ""
        )
        + (
            " host peak: the process's peak resident memory while the row was set up and run "
            "(Linux VmHWM, reset before each row; on a CPU it includes the device arrays)."
            if any(r.get("host_peak_GiB") is not None for r in data["rows"])
            else ""
        ),
    ]
    if data.get("projection"):
        ph = [
            "integrator",
            "case",
            "packing",
            "variants",
            "from batch",
            "steps per variant (to the line's end)" if early else "steps per variant",
            "setup s",
            "time loop s",
            "total (projected)",
        ]
        lines += [
            "",
            (
                "Projected full Monte Carlo run (every variant until its answer is complete, "
                "warpcat.post.window; from the measured setup time per variant and throughput of the "
                "batch named):"
                if early
                else "Projected full Monte Carlo run (whole line, from the measured setup time per variant "
                "and throughput of the batch named):"
            ),
            "",
            markdown_table(
                ph,
                [
                    [
                        f"{p['integrator']}",
                        f"{p.get('case', 'monte-carlo')}",
                        f"{p.get('packing', 'group')}",
                        f"{p['batch']}",
                        f"{p['from_batch']}",
                        f"{p['full_run_steps']} ({p['line_steps']})" if "line_steps" in p else f"{p['full_run_steps']}",
                        f"{p['setup_s']:.0f}",
                        f"{p['time_loop_s']:.0f}",
                        _duration(p["total_s"]),
                    ]
                    for p in data["projection"]
                ],
            ),
        ]
    if data.get("ceiling"):
        ch = [
            "lanes",
            "flops / variant-step",
            "bytes / variant-step",
            "C ns / variant-step",
            "Warp ns / variant-step",
            "C / Warp",
            "C / peak",
            "Warp / peak",
            "Warp GB/s",
        ]
        c0 = next(iter(data["ceiling"].values()))
        lines += [
            "",
            f"Ceiling: the same Newmark step in plain C ({c0['compiler']}, `{c0['flags']}`) on one "
            f"core; fp64 FMA peak measured {c0['fma_peak_gflops']:.1f} GFLOP/s per core"
            + (
                f" ({c0['fma_peak_build']['isa']}, {c0['fma_peak_build']['width']} doubles a vector, "
                f"{c0['fma_peak_build']['chains']} chains)"
                if "fma_peak_build" in c0
                else ""
            )
            + (
                "; streaming bandwidth (triad, one core) "
                + ", ".join(f"{k} {v:.0f} GB/s" for k, v in c0["bandwidth_gbs"].items())
                if "bandwidth_gbs" in c0
                else ""
            )
            + ". A share of peak above 1 would mean the peak measurement failed; it is shown as "
            "'peak failed'. Warp: the "
            "Newmark kernel on one thread, one variant (scalar) or one pack of 8. Flops and bytes "
            "are the C step's, counted from its loops (element-by-element rhs + forward pass, "
            "backward pass + update, contact window; bytes read and written, the Warp GB/s is "
            "them over the Warp step's time); the Warp kernel forms the rhs from the "
            "six nonzero entries of each row of M, does not fuse multiply-adds, and also "
            "resolves droppers and contact lane by lane.",
            "",
            markdown_table(
                ch,
                [
                    [
                        f"{k.split('_')[1]}",
                        f"{c['flops_per_variant_step']:.3g}",
                        f"{c['bytes_per_variant_step']:.3g}",
                        f"{c['c_ns_per_variant_step']:.0f}",
                        f"{c['warp_ns_per_variant_step']:.0f}",
                        f"{c['warp_share_of_c']:.2f}",
                        _share(c["c_share_of_peak"]),
                        _share(c["warp_share_of_peak"]),
                        _num(c.get("warp_gb_per_s"), ".0f"),
                    ]
                    for k, c in data["ceiling"].items()
                ],
            ),
        ]
    return "\n".join(lines)


def _share(x) -> str:
    """A share of the FMA peak; None or above 1: the peak measurement failed."""
    return "peak failed" if x is None or x > 1.0 else f"{x:.2f}"


def _duration(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min" if s < 7200 else f"{s / 3600:.1f} h"


def _render_v1(data: dict) -> str:
    """A results file of the first format (speed spread only, memory of 1024 variants)."""
    head = ["integrator", "batch", "elements", "dt [s]", "variant-steps/s", "sim s / wall s", "vs scipy", "memory MiB"]
    rows = []
    for r in data["rows"]:
        ratio = "–" if r.get("vs_scipy") is None else f"{r['vs_scipy']:.1f}"
        mem = "–" if r["memory_MiB"] != r["memory_MiB"] else f"{r['memory_MiB']:.1f}"
        rows.append(
            [
                f"{r['integrator']}",
                f"{r['batch']}",
                f"{r['elements']}",
                f"{r['dt_s']:.2e}",
                f"{r['variant_steps_per_s']:.0f}",
                f"{r['sim_s_per_wall_s']:.3f}",
                ratio,
                mem,
            ]
        )
    lines = [
        f"`warpcat bench` on {data['device']}, {data['steps']} steps per measurement:",
        "",
        markdown_table(head, rows),
    ]
    m = data["memory_GiB"]
    lines += [
        "",
        "vs scipy: simulated seconds per wall second relative to the SciPy reference (each "
        "integrator on its own default mesh and step). Device memory of "
        f"{m['batch']} variants of the reference run at 250 km/h: Newmark {m['newmark']:.2f} GiB, "
        f"explicit {m['explicit']:.2f} GiB (the host copies made while setting up come on top).",
    ]
    return "\n".join(lines)
