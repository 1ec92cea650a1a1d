"""Command line: ``warpcat validate | run | design show | formfind | convergence | sensitivity |
formfind-study | bench | sweep | report | view``.

Each command imports the modules it needs inside its function: the engine loads Warp, SciPy
and rerun (seconds on a small machine), so ``warpcat --help``, ``design show`` and the usage
errors answer at once, and a command pays only for what it uses.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
import time
from pathlib import Path

from warpcat import __version__
from warpcat.checks import check_count, check_writable_dir, check_writable_file
from warpcat.design.presets import ASSUMED, PRESETS, preset
from warpcat.dynamics.integrators import NAMES as INTEGRATORS
from warpcat.errors import DesignError, OutputError, SolveError
from warpcat.post import en50318 as en


def _load(args):
    from warpcat.design.io import load_design

    if getattr(args, "design", None):
        return load_design(args.design), args.design
    name = getattr(args, "preset", None) or "en50318-2002"
    return preset(name), name


def _common(p: argparse.ArgumentParser, speed: bool = False) -> None:
    p.add_argument("--design", metavar="FILE.toml", help="a design file (default: the preset)")
    p.add_argument("--integrator", choices=list(INTEGRATORS), help="time integrator")
    p.add_argument("--dt", type=float, help="time step [s] (default: the integrator's)")
    p.add_argument("--elements", type=int, help="elements between droppers (default: the integrator's)")
    p.add_argument("--device", default="cpu", help="Warp device, e.g. cpu or cuda:0")
    _rerun_options(p)


def _rerun_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("rerun recording")
    g.add_argument("--rrd", metavar="FILE.rrd", help="log traces, wire geometry and statistics to a rerun recording")
    g.add_argument("--spawn", action="store_true", help="open the rerun viewer and stream the run to it live")
    g.add_argument(
        "--rrd-fps", type=float, default=25.0, metavar="F", help="geometry frames per simulated second (default 25)"
    )
    g.add_argument(
        "--rrd-window",
        type=float,
        default=150.0,
        metavar="M",
        help="width of the wire view around the pantograph [m]; 0: the whole line (default 150)",
    )
    g.add_argument(
        "--rrd-vscale",
        type=float,
        default=None,
        metavar="K",
        help="vertical exaggeration of the wire view (default: the one that fills the panel, e.g. 20 for 150 m)",
    )


def _recording(args, design, labels: dict[int, str]):
    """The rerun Recording asked for on the command line (--rrd and/or --spawn), or None."""
    if not (args.rrd or args.spawn):
        return None
    from warpcat.viz.recording import Recording

    return Recording(labels, path=args.rrd, spawn=args.spawn, settings=_geometry_settings(args), design=design)


def _geometry_settings(args):
    """The --rrd-* options, checked (an error names the option)."""
    from warpcat.viz.geometry import GeometrySettings

    settings = GeometrySettings(fps=args.rrd_fps, window_m=args.rrd_window, vscale=args.rrd_vscale)
    try:
        settings.check()
    except DesignError as e:
        raise DesignError("--" + e.field.replace("_", "-"), e.value, e.allowed) from None
    return settings


def _close_recording(rec, result, tables: dict[int, str] | None = None) -> None:
    if rec is None:
        return
    rec.log_result(result, tables)
    rec.close()
    if rec.path is not None:
        print(f"wrote {rec.path} ({rec.path.stat().st_size / 1e6:.1f} MB)", file=sys.stderr)


OPTION_FIELDS = {
    "run.integrator": "--integrator",
    "run.dt": "--dt",
    "run.elements_between_droppers": "--elements",
    "run.speed_kmh": "--speed",
}
"""Design fields that command-line options set: a bad value is reported under the option's name."""


def _apply(design, args):
    """The design with the run options of the command line applied, validated."""
    if getattr(args, "pantograph", None):
        from warpcat.design.pantographs import pantograph

        try:
            models = [pantograph(args.pantograph, p.contact_stiffness) for p in design.train]
            for m, p in zip(models, design.train):
                m.offset = p.offset
                if p.uplift_force == 0.0:  # a lowered pantograph stays lowered
                    m.uplift_force = 0.0
            if design.pantographs is None:
                design.pantograph = models[0]
            else:
                design.pantographs = models
        except DesignError as e:
            raise DesignError("--pantograph", e.value, e.allowed) from None
    run, given = design.run, set()
    for field, option in OPTION_FIELDS.items():
        value = getattr(args, option[2:], None)
        if value is not None:
            setattr(run, field.split(".", 1)[1], value)
            given.add(field)
    try:
        return design.validate()
    except DesignError as e:
        if e.field in given:
            raise DesignError(OPTION_FIELDS[e.field], e.value, e.allowed) from None
        raise


def _save(args, name: str, data: dict) -> None:
    """With --results DIR: write the results file NAME.json and its tables there."""
    if args.results:
        from warpcat.publish.results import save

        for path in save(args.results, name, data):
            print(f"wrote {path}", file=sys.stderr)


def _check_elements(n):
    """The --elements option, refused outside its range."""
    from warpcat.design.spec import check_elements

    check_elements("--elements", n)
    return n


def _warn_flagged(result, labels) -> bool:
    """Print a warning for every flagged variant (naming it and, for Newmark, the step); True
    when there was one."""
    bad = result.flagged()
    for v, why in bad.items():
        print(f"warpcat: warning: {labels[v]}: {why}", file=sys.stderr)
    return bool(bad)


def cmd_validate(args) -> int:
    from warpcat.dynamics.batch import run_batch
    from warpcat.post.en50318 import SPEEDS
    from warpcat.studies.validation import validation_data

    design, source = _load(args)
    design = _apply(design, args)
    t0 = time.perf_counter()
    print(f"warpcat validate: {source}, integrator {design.run.integrator}, both speeds in one batch", file=sys.stderr)
    rec = _recording(args, design, {k: f"{s:g}_kmh" for k, s in enumerate(SPEEDS)})
    x0, _ = design.span_range()
    result = run_batch(
        design,
        {"speed_kmh": list(SPEEDS)},
        device=args.device,
        progress=True,
        snapshots=rec.snapshots(x0) if rec else None,
    )
    labels = [f"{s:g} km/h" for s in SPEEDS]
    flagged = _warn_flagged(result, labels)
    data = validation_data(result, source)
    tables, all_pass, missing = [], not flagged, False
    shown = {}  # the recording's tables (Markdown)
    for v, row in enumerate(data["rows"]):
        if row["mean_N"] is None:
            print(f"warpcat: {labels[v]}: no statistics: {row['message']}", file=sys.stderr)
            all_pass, missing = False, True
            continue
        all_pass &= all(ok for _, _, ok in row["ranges"].values())
        paper = en.PAPER_250 if row["speed_kmh"] == 250 and source == "en50318-2002" else None
        stats = {k: row[k] for k, _, _ in en.QUANTITIES}
        tables.append(en.format_table(row["speed_kmh"], stats, paper))
        shown[v] = en.statistics_table(row["speed_kmh"], stats, paper)
    if args.json:
        print(json.dumps(data["rows"], indent=2))
    else:
        for t in tables:
            print(t)
            print()
        print(
            f"integrator {result.integrator}, dt {result.dt:.3g} s, "
            f"{result.mesh.elements_between_droppers} elements between droppers, "
            f"{result.mesh.ndof} dofs; step 3 took {result.wall_s:.1f} s, "
            f"total {time.perf_counter() - t0:.1f} s"
        )
        if source == "en50318-2002":
            print("assumed inputs (docs/model.md §3): " + ", ".join(sorted(ASSUMED)))
    _save(args, f"validation-{result.integrator}", data)
    _close_recording(rec, result, shown if not missing else None)
    if missing:
        return 2
    return 1 if (args.strict and not all_pass) else 0


def pantograph_entry(result, q: int) -> dict:
    """Pantograph q's entry of `run --json`: its offset, statistics (the top level's names),
    ranges and spectrum (variant 0)."""
    from warpcat.post.row import ranges, statistics
    from warpcat.post.spectrum import run_spectrum

    r = result.pantograph(q)
    stats = en.run_statistics(r, 0)
    checks = en.check_ranges(stats, float(r.speed_kmh[0]))
    return (
        {"pantograph": q + 1, "offset_m": float(result.design.train[q].offset)}
        | {"static_contact_force_N": float(r.static_contact_force[0])}
        | statistics(stats)
        | {
            "en50318_pass": None if checks is None else all(c.passed for c in checks),
            "ranges": ranges(stats, float(r.speed_kmh[0])),
            "spectrum": run_spectrum(r, 0),
        }
    )


def cmd_run(args) -> int:
    from warpcat.dynamics.batch import run_batch
    from warpcat.post.row import ranges, row
    from warpcat.post.spectrum import run_spectrum

    design, source = _load(args)
    design = _apply(design, args)
    speed = design.run.speed_kmh
    rec = _recording(args, design, {0: f"{speed:g}_kmh"})
    x0, _ = design.span_range()
    result = run_batch(design, device=args.device, progress=not args.json, snapshots=rec.snapshots(x0) if rec else None)
    if not result.ran(0):
        print(f"warpcat: run failed: {result.messages.get(0)}", file=sys.stderr)
        return 2
    flagged = _warn_flagged(result, [f"{speed:g} km/h"])
    stats = en.run_statistics(result, 0)
    checks = en.check_ranges(stats, speed)
    if args.json:
        bad = None if result.bad_step is None or result.bad_step[0] < 0 else int(result.bad_step[0])
        out = row(result, 0, stats) | {"ranges": ranges(stats, speed), "first_unconverged_step": bad, "design": source}
        out["spectrum"] = run_spectrum(result, 0)
        out["pantographs"] = [pantograph_entry(result, q) for q in range(result.npanto)]
        print(json.dumps(out, indent=2))
    else:
        for q in range(result.npanto):
            if result.npanto > 1:
                print(f"pantograph {q + 1} of {result.npanto}, {design.train[q].offset:g} m behind the first:")
            print(en.format_table(speed, stats if q == 0 else en.run_statistics(result.pantograph(q), 0)))
        print(
            f"integrator {result.integrator}, dt {result.dt:.3g} s, "
            f"{result.mesh.elements_between_droppers} elements between droppers; "
            f"step 3 took {result.wall_s:.1f} s"
        )
    if args.trace:
        write_trace(result, 0, args.trace)
    if args.plot:
        from warpcat.post.spectrum import plot

        plot(result, 0, args.plot, f"{source}, {speed:g} km/h, {result.integrator}")
        print(f"wrote {args.plot}", file=sys.stderr)
        for q in range(1, result.npanto):  # a train: each trailing pantograph's beside it
            stem = Path(args.plot)
            path = stem.with_name(f"{stem.stem}-pantograph{q + 1}{stem.suffix}")
            title = f"{source}, {speed:g} km/h, {result.integrator}, pantograph {q + 1}"
            plot(result.pantograph(q), 0, path, title)
            print(f"wrote {path}", file=sys.stderr)
    _close_recording(rec, result)
    outside = checks is not None and not all(c.passed for c in checks)
    return 1 if (args.strict and (flagged or outside)) else 0


def write_trace(result, v: int, path: str) -> None:
    """CSV of one variant's record: time, the first pantograph's position, its contact force
    raw/filtered, every stage of the train, and each trailing pantograph's force raw/filtered."""
    n = result.nrec(v)
    fs, cut = 1.0 / result.record_dt, result.design.run.filter_hz
    filt = en.lowpass(result.fc[v, :n], fs, cut)
    x = result.sample_x(v)
    ns = result.panto.shape[2]
    more = [result.pantograph(q).fc[v, :n] for q in range(1, result.npanto)]
    more_filt = [en.lowpass(f, fs, cut) for f in more]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["t_s", "x_m", "contact_force_N", "contact_force_filtered_N"]
            + [f"stage{k}_y_m" for k in range(ns)]
            + [f"pantograph{q + 2}_{c}" for q in range(len(more)) for c in ("contact_force_N", "filtered_N")]
        )
        for j in range(n):
            w.writerow(
                [f"{(j + 0.5) * result.record_dt:.6f}", f"{x[j]:.4f}", f"{result.fc[v, j]:.4f}", f"{filt[j]:.4f}"]
                + [f"{result.panto[v, j, k]:.6f}" for k in range(ns)]
                + [f"{series[j]:.4f}" for pair in zip(more, more_filt) for series in pair]
            )


def cmd_design(args) -> int:
    from warpcat.design.io import design_to_toml, load_design
    from warpcat.design.spans import LIST_PATHS, as_list

    design = load_design(args.design) if args.design else preset(args.name or "en50318-2002")
    comments = {}
    if not args.design:
        from warpcat.design.presets import ASSUMED_BY
        from warpcat.studies.assumptions import design_comments

        name = args.name or "en50318-2002"
        if name == "en50318-2002":
            print(f"# warpcat design: preset {name}; values marked 'assumed' are documented in docs/model.md §3")
            print("\n".join(design_comments()))
        else:
            print(f"# warpcat design: preset {name}; every value assumed, its source beside it (docs/line-55m.md)")
        comments = dict(ASSUMED_BY.get(name, {}))
    if args.spans:
        shorthand = design.catenary.spans is None
        as_list(design.catenary)
        if shorthand:
            comments = {LIST_PATHS.get(k, k): v for k, v in comments.items()}
    print(design_to_toml(design, comments), end="")
    return 0


def _presag_mm(c) -> str:
    """The pre-sag in mm: one value, or each span type's."""
    mm = sorted({round(1000 * float(p), 6) for p in c.layout().presags})
    return "/".join(f"{p:g}" for p in mm)


def cmd_formfind(args) -> int:
    import copy

    import numpy as np

    from warpcat.design.io import design_to_toml
    from warpcat.statics.formfind import formfind, linear_check

    design, source = _load(args)
    design = copy.deepcopy(design)
    if args.presag is not None:
        design.catenary.set_presag(args.presag)
    design.catenary.droppers.unstressed_lengths = None
    try:
        design.validate()
    except DesignError as e:
        if e.field.startswith("catenary.") and e.field.endswith("presag") and args.presag is not None:
            raise DesignError("--presag", e.value, e.allowed) from None
        raise
    n = _check_elements(args.elements)
    print(
        f"warpcat formfind: {source}, pre-sag {_presag_mm(design.catenary)} mm, gradient {args.gradient}, "
        f"{n} elements between droppers, targets: {args.targets}",
        file=sys.stderr,
    )
    r = formfind(design, gradient=args.gradient, elements=n, targets=args.targets)
    c = design.catenary
    lay = c.layout()
    k = min(4, lay.n_spans - 1)  # span 5 of the reference line: far from the ends
    pos = lay.positions[k]
    nd = len(pos)
    j0 = int(np.searchsorted(lay.dropper_span, k))
    a = r.analytic
    from warpcat.fem.mesh import CW, MW
    from warpcat.statics import nonlinear as nl

    q = r.state.q
    mesh_model = r.model
    forces = nl.dropper_forces(mesh_model, q, r.lengths)
    dn = mesh_model.mesh.dropper_nodes
    geo = q[nl.ndof(dn, MW, 1)] - q[nl.ndof(dn, CW, 1)]
    print(f"dropper lengths of span {k + 1} (its first {min(5, nd)} of {nd} droppers), mm")
    print(
        f"{'dropper':>7s} {'x [m]':>7s} {'analytic':>9s} {'FE':>9s} {'diff':>7s} {'analytic':>9s} {'FE':>9s} "
        f"{'force [N]':>9s}"
    )
    print(f"{'':7s} {'':7s} {'length':>9s} {'length':>9s} {'':7s} {'unstr.':>9s} {'unstr.':>9s}")
    for i in range(min(5, nd)):
        j = j0 + i
        print(
            f"{i + 1:7d} {pos[i]:7.2f} {1000 * a.geometric[j]:9.2f} {1000 * geo[j]:9.2f} "
            f"{1000 * (geo[j] - a.geometric[j]):7.2f} {1000 * a.unstressed(c.droppers.stiffness)[j]:9.2f} "
            f"{1000 * r.lengths[j]:9.2f} {forces[j]:9.2f}"
        )
    print(
        f"BFGS ({r.gradient} gradient): {r.iterations} iterations, {r.nfev} function and {r.njev} gradient "
        f"evaluations, {r.wall_s:.1f} s; {r.message}"
    )
    print(f"largest target error: {r.max_error_mm:.2e} mm")
    for name, v in r.errors_mm.items():
        print(f"  {name:30s} {v:10.2e} mm")
    lc = linear_check(design, r, elements=n)
    print(
        f"linear vertical model vs nonlinear statics with these lengths: CW heights within "
        f"{lc['cw_height_mm']:.2f} mm, dropper forces within {lc['dropper_force_pct']:.2f} %"
    )
    from warpcat.statics.formfind import analytic_lengths

    plain = analytic_lengths(design, mesh_model.vd, bending=False)
    print(
        f"FE minus analytic dropper lengths: largest {1000 * np.max(np.abs(geo - a.geometric)):.2f} mm "
        f"(strings with the messenger's bending corrections; the plain string method: "
        f"{1000 * np.max(np.abs(geo - plain.geometric)):.2f} mm)"
    )
    if args.out:
        out = copy.deepcopy(design)
        out.catenary.droppers.unstressed_lengths = [float(x) for x in r.lengths]
        from warpcat.design.presets import ASSUMED

        text = design_to_toml(out, ASSUMED if source == "en50318-2002" else None)
        with open(args.out, "w") as fh:
            fh.write(
                f"# form-found by warpcat formfind ({r.gradient}, {n} elements between droppers), "
                f"largest target error {r.max_error_mm:.2e} mm\n"
            )
            fh.write(text)
        print(f"wrote {args.out}")
    return 0


def cmd_bench(args) -> int:
    if args.train_cost:
        from warpcat.studies.train_cost import measure
        from warpcat.studies.train_cost import render as render_train

        data = measure(log=lambda line: print(line, file=sys.stderr))
        _save(args, "train-cost", data)
        print(json.dumps(data, indent=1) if args.json else render_train(data))
        return 0
    if args.rerun_cost:
        from warpcat.studies.rerun_cost import measure
        from warpcat.studies.rerun_cost import render as render_cost

        design, _ = _load(args)
        data = measure(design, log=lambda line: print(line, file=sys.stderr))
        _save(args, "rerun-cost", data)
        print(json.dumps(data, indent=1) if args.json else render_cost(data))
        return 0
    from warpcat.studies.bench import bench, check_options, full_run_name, render

    steps = None if args.full_run else args.steps
    if args.name is not None and not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", args.name):
        raise DesignError("--name", args.name, "must be a file name of letters, digits, '_', '.' and '-'")
    check_options(args.batches, steps, args.threads, args.cases, args.integrators)  # before loading
    design, _ = _load(args)
    data = bench(
        design,
        batches=args.batches,
        steps=steps,
        device=args.device,
        reference=not args.no_reference,
        threads=args.threads,
        cases=args.cases,
        integrators=args.integrators,
        log=lambda line: print(line, file=sys.stderr),
        with_ceiling=not args.no_ceiling,
    )
    name = args.name or (full_run_name(data["integrators"]) if args.full_run else "bench")
    _save(args, name, data)  # the figures first
    if args.json:
        from warpcat.publish.results import command_line, provenance

        print(json.dumps({"provenance": provenance(command_line()), **data}, indent=1, allow_nan=False))
    else:
        print(render(data))
    return 0


def cmd_refcheck(args) -> int:
    from warpcat.checks import check_count
    from warpcat.studies.reference_check import check, render

    check_count("--steps", args.steps)
    data = check(args.preset, steps=args.steps, log=lambda line: print(line, file=sys.stderr))
    _save(args, f"refcheck-{args.preset}", data)
    print(render(data))
    return 0


def cmd_convergence(args) -> int:
    from warpcat.studies.convergence import (
        convergence_study,
        derive,
        render_dt,
        render_gap,
        render_mesh,
        render_uncertainty,
    )

    if args.rederive:
        import json
        from pathlib import Path

        data = json.loads(Path(args.rederive).read_text())
        made = data.pop("provenance", {})
        data = derive(data)
        data.setdefault("runs_made_by", made)
    else:
        design, _ = _load(args)
        data = convergence_study(
            design, speeds=args.speeds, integrators=args.integrators, meshes=args.meshes, newmark_dts=args.dts
        )
    name = "convergence" if getattr(args, "preset", None) in (None, "en50318-2002") else f"convergence-{args.preset}"
    _save(args, name, data)  # the figures first: a long study is never lost to a table
    for render in (render_mesh, render_dt, render_uncertainty, render_gap):
        print(render(data))
        print()
    return 0


def cmd_sensitivity(args) -> int:
    from warpcat.studies.sensitivity import render, sensitivity_study

    design, _ = _load(args)
    data = sensitivity_study(design, elements=_check_elements(args.elements))
    _save(args, "sensitivity", data)  # the figures first: a long study is never lost to a table
    print(render(data))
    return 0


def cmd_formfind_study(args) -> int:
    from warpcat.studies.formfind import formfind_study, render_gradient, render_linear, render_runs

    design, _ = _load(args)
    data = formfind_study(design, fd=args.fd)
    _save(args, "formfind", data)
    for render in (render_runs, render_gradient, render_linear):
        print(render(data))
        print()
    return 0


def cmd_sweep(args) -> int:
    from warpcat.campaigns.runner import describe, sweep

    if args.rrd is not None or args.spawn:
        _geometry_settings(args)  # refused before the campaign runs
        check_count("--rrd-worst", args.rrd_worst, low=0)
    s = sweep(
        args.file,
        args.out,
        resume=args.resume,
        workers=args.workers,
        scheduler=args.scheduler,
        device=args.device,
        retry_failed=args.retry_failed,
        progress=not args.quiet,
        plan=True,
        plan_only=args.plan,
        yes=args.yes,
    )
    if s.planned:
        return 0
    print(describe(s))
    if args.rrd is not None or args.spawn:
        from warpcat.campaigns.files import load
        from warpcat.viz.campaign import log_campaign

        path = (args.rrd or str(s.out / "campaign.rrd")) if args.rrd is not None else None
        settings = _geometry_settings(args)
        written = log_campaign(s.out, load(args.file), path, k=args.rrd_worst, spawn=args.spawn, settings=settings)
        if written is not None:
            print(f"wrote {written} ({written.stat().st_size / 1e6:.1f} MB)", file=sys.stderr)
    return 0 if s.complete and not s.failed else 1


def cmd_optimise(args) -> int:
    from pathlib import Path

    from warpcat.campaigns.lock import DirectoryLock
    from warpcat.optimise import spec as ospec
    from warpcat.optimise.driver import Optimisation, check_gradient
    from warpcat.optimise.outputs import write_outputs  # also registers the results renderers

    spec = ospec.load(args.file)
    out = Path(args.out or f"optimise/{spec.name}")
    with DirectoryLock(out, command="warpcat optimise"):
        if args.check_gradient:
            data = check_gradient(spec, log=lambda m: print(m, file=sys.stderr))
            (out / "gradient-check.json").write_text(json.dumps(data, indent=1))
            _save(args, f"gradient-check-{spec.name}", data)
            return 0
        opt = Optimisation(spec, out, log=lambda m: print(m, file=sys.stderr), progress=not args.quiet)
        summary = opt.run()
        summary = write_outputs(opt.problem, summary, out, log=lambda m: print(m, file=sys.stderr), rrd=not args.no_rrd)
        _save(args, f"optimise-{spec.name}", summary)
        if args.results:  # the pictures beside the results file, for the docs
            import shutil

            plots = Path(args.results) / "plots"
            plots.mkdir(parents=True, exist_ok=True)
            for png in ("objective", "traces", "robustness"):
                if (out / f"{png}.png").exists():
                    shutil.copyfile(out / f"{png}.png", plots / f"optimise-{spec.name}-{png}.png")
        print(
            f"optimise: {spec.objective} {summary['f0']:.5g} -> {summary['f']:.5g}; "
            f"{out / 'optimised.toml'}, {out / 'report.md'}"
        )
    return 0


def cmd_view(args) -> int:
    from warpcat.viz.view import merge, open_viewer

    if len(args.files) == 1 and not args.variants and not args.out:
        from pathlib import Path

        if not Path(args.files[0]).is_file():
            raise DesignError("FILE", args.files[0], "must be an existing .rrd recording")
        open_viewer(args.files[0]).wait()
        return 0
    out = args.out
    if out is None:
        import tempfile

        out = tempfile.mkstemp(suffix=".rrd", prefix="warpcat-view-")[1]
    names = merge(args.files, out, args.variants)
    print(f"wrote {out}: {', '.join(names)} aligned on the position_mm timeline", file=sys.stderr)
    if not args.no_viewer:
        open_viewer(out).wait()
    return 0


def cmd_report(args) -> int:
    if args.campaign:
        from warpcat.campaigns.report import report_dir

        print(report_dir(args.campaign, args.results))
        return 0
    from warpcat.publish import docs
    from warpcat.publish.results import RESULTS_DIR

    args.results = args.results or str(RESULTS_DIR)
    targets = [Path(p) for p in args.page] if args.page else docs.pages()
    if args.check:
        stale = [(page, name) for page in targets for name in docs.stale_blocks(page, args.results)]
        for page, name in stale:
            print(f"warpcat report: {page}: block '{name}' differs from {args.results}", file=sys.stderr)
        return 1 if stale else 0
    for page in targets:
        changed = docs.update(page, args.results)
        print(f"{page}: {len(changed)} block(s) rewritten" + (f": {', '.join(changed)}" if changed else ""))
    return 0


def _results(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--results",
        metavar="DIR",
        help="write the results file (JSON) and its Markdown tables into DIR (the README's: results/)",
    )


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="warpcat", description="Batched pantograph-catenary simulator")
    ap.add_argument("--version", action=VersionAction, help="print the version and, from a checkout, the commit")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="EN 50318:2002 Validation 1 at 250 and 300 km/h")
    _common(p)
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit status 1 when a quantity is outside its range or a variant is flagged",
    )
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    _results(p)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("run", help="one run")
    p.add_argument("--preset", choices=sorted(PRESETS), default=None)
    _common(p)
    p.add_argument("--speed", type=float, help="pantograph speed [km/h]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--strict", action="store_true", help="exit status 1 when a quantity is outside its range or the run is flagged"
    )
    p.add_argument("--trace", metavar="OUT.csv", help="write the recorded traces as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="plot the filtered force and its spectrum")
    p.add_argument(
        "--pantograph",
        metavar="NAME",
        help="a pantograph model of the library (two-stage-en50318, three-stage-benchmark); the contact "
        "stiffness stays the design's",
    )
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("design", help="design files")
    dsub = p.add_subparsers(dest="action", required=True)
    q = dsub.add_parser("show", help="print a preset or a design file as TOML")
    q.add_argument("name", nargs="?", choices=sorted(PRESETS))
    q.add_argument("--design", metavar="FILE.toml")
    q.add_argument(
        "--spans",
        action="store_true",
        help="write the line as its list of spans (catenary.spans and [[catenary.span_types]]); the same figures",
    )
    q.set_defaults(func=cmd_design)

    p = sub.add_parser("formfind", help="nonlinear form-finding of the dropper lengths (BFGS)")
    p.add_argument("--preset", choices=sorted(PRESETS), default=None)
    p.add_argument("--design", metavar="FILE.toml")
    p.add_argument("--presag", type=float, help="contact-wire pre-sag at mid-span [m]")
    p.add_argument("--gradient", choices=["adjoint", "fd"], default="adjoint")
    p.add_argument("--elements", type=int, default=30, help="elements between droppers (default 30)")
    p.add_argument(
        "--targets",
        choices=["design", "paper"],
        default="design",
        help="design: CW heights and all x; paper: also the MW and registration heights of the analytic method",
    )
    p.add_argument("--out", metavar="design.toml", help="write the design with the form-found lengths")
    p.set_defaults(func=cmd_formfind)

    import os

    p = sub.add_parser(
        "bench", help="variant-steps per second, setup time and memory for batch sizes, integrators and cases"
    )
    p.add_argument("--design", metavar="FILE.toml", help="a design file (default: the preset)")
    p.add_argument(
        "--batches", type=int, nargs="+", default=None, help="batch sizes (default 1 16 256 1024, +10000 on a GPU)"
    )
    p.add_argument("--steps", type=int, default=200, help="time steps per measurement (default 200)")
    p.add_argument(
        "--integrators", nargs="+", default=None, metavar="NAME", help="newmark and/or explicit (default both)"
    )
    p.add_argument(
        "--cases",
        nargs="+",
        default=None,
        metavar="CASE",
        help="speed-spread (speeds 200..300 km/h over the batch) and/or monte-carlo (dropper-length "
        "errors N(0, 5 mm), 250 km/h) (default both)",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=os.cpu_count() or 1,
        help=f"CPU threads a batch is split over (default all cores: {os.cpu_count() or 1})",
    )
    p.add_argument("--device", default="cpu")
    p.add_argument("--no-reference", action="store_true", help="skip the SciPy reference")
    p.add_argument(
        "--rerun-cost",
        action="store_true",
        help="only the cost of a rerun recording of the reference run: time and size, with and without "
        "geometry (results file rerun-cost)",
    )
    p.add_argument(
        "--train-cost",
        action="store_true",
        help="only the cost per variant-step of line-55m (20 spans) with one and two pantographs against the "
        "reference line (results file train-cost)",
    )
    p.add_argument(
        "--full-run",
        action="store_true",
        help="run every variant to the end of the line instead of --steps (results file "
        "bench-full-INTEGRATOR; bench-full for both)",
    )
    p.add_argument("--no-ceiling", action="store_true", help="skip the plain-C ceiling")
    p.add_argument(
        "--name",
        metavar="NAME",
        help="results file NAME.json (default bench, or bench-full-INTEGRATOR with --full-run; "
        "the README's 10 000-variant memory check: bench-10000)",
    )
    p.add_argument("--json", action="store_true", help="print the results file (JSON) instead of the tables")
    _results(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("convergence", help="mesh and time-step convergence, uncertainty of the defaults")
    p.add_argument("--design", metavar="FILE.toml")
    p.add_argument("--preset", choices=sorted(PRESETS), default=None)
    p.add_argument("--speeds", type=float, nargs="+", default=list(en.SPEEDS))
    p.add_argument("--integrators", nargs="+", choices=list(INTEGRATORS), default=list(INTEGRATORS))
    p.add_argument(
        "--meshes",
        type=int,
        nargs="+",
        default=[4, 8, 15, 30, 60, 120],
        help="elements between droppers (must include the defaults, 30 and 60)",
    )
    p.add_argument(
        "--dts",
        type=float,
        nargs="+",
        default=[5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5],
        help="Newmark time steps [s] (must include the default 1.25e-4)",
    )
    p.add_argument(
        "--rederive",
        metavar="FILE.json",
        help="recompute the uncertainty and the gap from the runs stored in a results file",
    )
    _results(p)
    p.set_defaults(func=cmd_convergence)

    p = sub.add_parser("refcheck", help="the kernels against the float64 references on a preset (every pantograph)")
    p.add_argument("--preset", choices=sorted(PRESETS), default="line-55m-double")
    p.add_argument(
        "--steps", type=int, default=16000, help="steps of each integrator (Newmark 0.25 ms, explicit its stable step)"
    )
    _results(p)
    p.set_defaults(func=cmd_refcheck)

    p = sub.add_parser("sensitivity", help="effect of the assumed inputs and modelling assumptions")
    p.add_argument("--design", metavar="FILE.toml")
    p.add_argument("--elements", type=int, help="elements between droppers (default: the Newmark default)")
    _results(p)
    p.set_defaults(func=cmd_sensitivity)

    p = sub.add_parser("formfind-study", help="the form-finding figures of the README")
    p.add_argument("--design", metavar="FILE.toml")
    p.add_argument("--fd", action="store_true", help="add the finite-difference gradient run (minutes)")
    _results(p)
    p.set_defaults(func=cmd_formfind_study)

    p = sub.add_parser("sweep", help="run a campaign file (grid or Monte Carlo) into a directory, resumable")
    p.add_argument("file", metavar="FILE.toml", help="a campaign file, e.g. sweeps/speed_tension.toml")
    p.add_argument("--out", metavar="DIR", help="campaign directory (default campaigns/NAME)")
    p.add_argument(
        "--resume", action="store_true", help="insist on resuming DIR (rerunning the same command resumes anyway)"
    )
    p.add_argument("--retry-failed", action="store_true", help="run the chunks recorded as failed again")
    p.add_argument("--workers", type=int, metavar="N", help="run on a local Dask cluster of N worker processes")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--device", default="cpu", help="Warp device of the runs, e.g. cpu or cuda:0")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--plan", action="store_true", help="print the plan (variants, chunks, estimated time) and stop")
    p.add_argument("--yes", action="store_true", help="start a campaign whose estimate is beyond 24 h")
    g = p.add_argument_group("rerun recording")
    g.add_argument(
        "--rrd",
        nargs="?",
        const="",
        metavar="FILE.rrd",
        help="when done: scatter plots of every variant and full traces of the worst, best and nominal "
        "ones (default file DIR/campaign.rrd)",
    )
    g.add_argument(
        "--rrd-worst",
        type=int,
        default=3,
        metavar="K",
        help="worst variants traced, by sigma and by the actual minimum (default 3)",
    )
    g.add_argument("--spawn", action="store_true", help="open the rerun viewer on the campaign when done")
    g.add_argument("--rrd-fps", type=float, default=25.0, metavar="F", help="geometry frames per simulated second")
    g.add_argument(
        "--rrd-window",
        type=float,
        default=150.0,
        metavar="M",
        help="width of the wire view around the pantograph [m]; 0: the whole line",
    )
    g.add_argument(
        "--rrd-vscale", type=float, default=None, metavar="K", help="vertical exaggeration (default: fills the panel)"
    )
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "optimise",
        help="optimise a line's dropper lengths, pre-sag and tensions for its contact force (resumable)",
    )
    p.add_argument("file", metavar="FILE.toml", help="the optimisation file")
    p.add_argument("--out", metavar="DIR", help="its directory (default optimise/NAME); rerunning resumes it")
    p.add_argument(
        "--check-gradient",
        action="store_true",
        help="only compare the gradient with central differences at two other step sizes",
    )
    p.add_argument("--no-rrd", action="store_true", help="no rerun recording of nominal against optimised")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--results", metavar="DIR", help="also write the summary as a results file (docs tables)")
    p.set_defaults(func=cmd_optimise)

    p = sub.add_parser(
        "view", help="open recordings in the rerun viewer; several are merged and aligned on the position_mm timeline"
    )
    p.add_argument("files", nargs="+", metavar="FILE.rrd")
    p.add_argument(
        "--variants",
        nargs="+",
        metavar="NAME",
        help="only these variants (their labels, e.g. 250_kmh, or FILESTEM_LABEL)",
    )
    p.add_argument("--out", metavar="FILE.rrd", help="write the merged recording here (default: a temporary file)")
    p.add_argument("--no-viewer", action="store_true", help="write the merged recording only")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser(
        "report",
        help="campaign report (with DIR), or copy the tables of the results files "
        "into README.md and docs/*.md (without)",
    )
    p.add_argument(
        "campaign",
        nargs="?",
        metavar="DIR",
        help="a campaign directory: write report.md and plots there and print the summary",
    )
    p.add_argument(
        "--page",
        action="append",
        metavar="FILE.md",
        help="only this page (repeatable; default: README.md and docs/*.md)",
    )
    p.add_argument(
        "--results",
        metavar="DIR",
        help="without DIR: the results files to copy (default results/); with a campaign DIR: also "
        "write the campaign's figures there as campaign-NAME.json (the README's: results)",
    )
    p.add_argument(
        "--check", action="store_true", help="exit status 1 when a page differs from what the results files render"
    )
    p.set_defaults(func=cmd_report)
    return ap


OUTPUT_DIRS = {"sweep": ("out",), "optimise": ("out",), "report": ("campaign",)}
"""Per command, the options that name a directory written into (others name files)."""


def check_outputs(args) -> None:
    """Every output path of the command checked writable before anything runs (an error names
    the option and the path): --trace, --rrd, --results, --out, a campaign report's DIR."""
    dirs = OUTPUT_DIRS.get(args.command, ())
    for name in ("trace", "plot", "rrd", "out", "results", "campaign"):
        value = getattr(args, name, None)
        if not value:  # not asked for, or a default (sweep --rrd alone: DIR/campaign.rrd)
            continue
        if args.command == "report" and name == "results" and not getattr(args, "campaign", None):
            continue  # `warpcat report [--check]` reads the results files
        option = "DIR" if name == "campaign" else "--" + name
        if name == "results" or name in dirs:
            check_writable_dir(option, value)
        else:
            check_writable_file(option, value)


class VersionAction(argparse.Action):
    """`warpcat --version`: the version and, from a git checkout, the commit."""

    def __init__(self, option_strings, dest, **kw):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        from warpcat.publish.results import git_commit

        commit = git_commit()
        print(f"warpcat {__version__}" + (f" (commit {commit})" if commit else ""))
        parser.exit()


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_outputs(args)
        return args.func(args)
    except (DesignError, SolveError) as e:
        print(f"warpcat: error: {e}", file=sys.stderr)
        return 2
    except OutputError as e:
        print(f"warpcat: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("warpcat: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
