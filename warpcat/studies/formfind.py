"""Form-finding figures of the README (``warpcat formfind-study``): BFGS runs, adjoint against
finite differences, the linear model against the nonlinear state by mesh, the analytic
dropper lengths against the FE, and the batched step-1 statics."""

from __future__ import annotations

import copy
import sys

import numpy as np

from warpcat.design.spec import Design
from warpcat.design.variants import make_variants, variant_data
from warpcat.fem.mesh import CW, MW, build_mesh, dof
from warpcat.publish.tables import markdown_table
from warpcat.statics import linear as lin
from warpcat.statics import nonlinear as nl
from warpcat.statics.batched import static_states
from warpcat.statics.formfind import analytic_lengths, formfind, linear_check
from warpcat.statics.own_droppers import with_own_droppers

PRESAGS = (0.0, 0.055)
"""Pre-sags of the study [m]."""


def _run_row(r) -> dict:
    return {
        "iterations": r.iterations,
        "nfev": r.nfev,
        "njev": r.njev,
        "wall_s": r.wall_s,
        "max_error_mm": r.max_error_mm,
        "errors_mm": r.errors_mm,
    }


def _analytic_gap(design: Design, r) -> dict:
    """Largest |FE - analytic| geometric dropper length [mm], with and without the bending corrections."""
    q, dn = r.state.q, r.model.mesh.dropper_nodes
    geo = q[nl.ndof(dn, MW, 1)] - q[nl.ndof(dn, CW, 1)]
    plain = analytic_lengths(design, r.model.vd, bending=False)
    return {
        "corrected_mm": 1000 * float(np.max(np.abs(geo - r.analytic.geometric))),
        "plain_mm": 1000 * float(np.max(np.abs(geo - plain.geometric))),
    }


def formfind_study(
    design: Design,
    elements: int = 30,
    fine: int = 60,
    gap_meshes=(4, 8, 16, 30),
    fd: bool = False,
    fd_elements: int = 8,
    progress: bool = True,
) -> dict:
    """Run the form-finding study; returns the results-file content. `fd` adds the
    finite-difference run (one nonlinear solve per variable per gradient: minutes)."""

    def log(msg):
        if progress:
            print(f"  formfind study: {msg}", file=sys.stderr, flush=True)

    def at(presag):
        d = copy.deepcopy(design)
        d.catenary.set_presag(presag)
        d.catenary.droppers.unstressed_lengths = None
        return d

    data = {"elements": elements, "fine": fine, "runs": [], "gap": [], "analytic": [], "gradient": []}
    found = {}
    for presag in PRESAGS:
        for n in sorted(set(gap_meshes) | {elements, fine}):
            log(f"pre-sag {1000 * presag:g} mm, {n} elements")
            r = formfind(at(presag), "adjoint", elements=n)
            found[presag, n] = r
            lc = linear_check(r)
            if n in gap_meshes or n == elements:
                data["gap"].append({"presag_m": presag, "elements": n, **lc})
            if n in (elements, fine):
                data["analytic"].append({"presag_m": presag, "elements": n, **_analytic_gap(at(presag), r)})
            if n == elements:
                data["runs"].append({"presag_m": presag, "elements": n, "targets": "design", **_run_row(r)})
    log(f"paper targets, {elements} elements")
    r = formfind(at(0.0), "adjoint", elements=elements, targets="paper")
    data["runs"].append({"presag_m": 0.0, "elements": elements, "targets": "paper", **_run_row(r)})
    for gradient in ("adjoint",) + (("fd",) if fd else ()):
        log(f"{gradient} gradient, {fd_elements} elements")
        r = formfind(at(0.0), gradient, elements=fd_elements)
        data["gradient"].append({"gradient": gradient, "elements": fd_elements, **_run_row(r)})
    data["batch_statics"] = _batch_statics(at(0.0), found[0.0, elements], elements)
    return data


def _batch_statics(design: Design, found, elements: int, nvar: int = 4, offset_m: float = 0.01) -> dict:
    """The batched step-1 kernel against the host solve and the nonlinear statics, with
    uniform dropper-length offsets of +-offset_m."""
    rng = np.random.default_rng(5)
    nd = len(found.lengths)
    lengths = found.lengths[None] + rng.uniform(-offset_m, offset_m, (nvar, nd))
    y1, _, passes = static_states(design, lengths, elements=elements)
    mesh = build_mesh(design.catenary, elements)
    design = with_own_droppers(design)
    vd = variant_data(design, make_variants(design, nd), 0)
    model = nl.make_model(mesh, design, vd)
    nodes = np.arange(mesh.nnode)
    host, nonlin = 0.0, 0.0
    for v in range(nvar):
        y_host, _ = lin.step1(mesh, design.catenary, vd, lengths[v])
        host = max(host, float(np.max(np.abs(y1[v] - y_host))))
        q = nl.solve(model, lengths[v], found.L0, guess=found.state.q).q
        nonlin = max(nonlin, float(np.max(np.abs(y1[v][dof(nodes, CW)] - q[nl.ndof(nodes, CW, 1)]))))
    return {
        "variants": nvar,
        "offset_m": offset_m,
        "vs_host_m": host,
        "vs_nonlinear_mm": 1000 * nonlin,
        "active_set_passes": [int(p) for p in passes],
    }


RUN_COLUMNS = ["BFGS iterations", "f / grad evaluations", "wall s", "largest target error"]
"""The columns of a form-finding run, after those naming it (formfind-runs, formfind-gradient)."""


def _run_cells(r: dict) -> list[str]:
    """The RUN_COLUMNS cells of run `r`."""
    return [f"{r['iterations']}", f"{r['nfev']} / {r['njev']}", f"{r['wall_s']:.1f}", f"{r['max_error_mm']:.1e} mm"]


def render_runs(data: dict) -> str:
    lines = [
        markdown_table(
            ["case", "targets", *RUN_COLUMNS],
            [[f"pre-sag {1000 * r['presag_m']:g} mm", f"{r['targets']}", *_run_cells(r)] for r in data["runs"]],
        )
    ]
    paper = next((r for r in data["runs"] if r["targets"] == "paper"), None)
    lines += ["", f"{data['elements']} elements between droppers."]
    if paper:
        mw = paper["errors_mm"].get("MW dropper y (analytic)", float("nan"))
        cw = paper["errors_mm"].get("CW dropper y", float("nan"))
        lines[-1] += (
            f" With the paper's targets (MW and registration heights of the analytic method "
            f"fitted too) the largest error is {mw:.2f} mm on the MW heights and the CW sits "
            f"{cw:.2f} mm off its targets."
        )
    return "\n".join(lines)


def render_gradient(data: dict) -> str:
    lines = [
        markdown_table(
            ["gradient", "elements", *RUN_COLUMNS],
            [[f"{r['gradient']}", f"{r['elements']}", *_run_cells(r)] for r in data["gradient"]],
        )
    ]
    g = {r["gradient"]: r for r in data["gradient"]}
    if {"adjoint", "fd"} <= set(g):
        lines += ["", f"The adjoint run takes {g['fd']['wall_s'] / g['adjoint']['wall_s']:.0f}x less wall time."]
    else:
        lines += ["", "(the finite-difference run is `warpcat formfind-study --fd`)"]
    return "\n".join(lines)


def render_linear(data: dict) -> str:
    lines = [
        markdown_table(
            ["pre-sag", "elements", "CW height gap [mm]", "dropper force gap [%]"],
            [
                [
                    f"{1000 * r['presag_m']:g} mm",
                    f"{r['elements']}",
                    f"{r['cw_height_mm']:.2f}",
                    f"{r['dropper_force_pct']:.2f}",
                ]
                for r in data["gap"]
            ],
        )
    ]
    zero = [r for r in data["gap"] if r["presag_m"] == 0.0]
    orders = [
        np.log(a["cw_height_mm"] / b["cw_height_mm"]) / np.log(b["elements"] / a["elements"])
        for a, b in zip(zero[:-1], zero[1:])
    ]
    lines += [
        "",
        "Linearised vertical model with the form-found lengths against the nonlinear state (largest "
        "difference over all nodes). Observed orders of the CW gap with the mesh: "
        + ", ".join(f"{o:.2f}" for o in orders)
        + ".",
    ]
    a = data["analytic"]
    lines += [
        "",
        markdown_table(
            ["pre-sag", "elements", "FE − analytic (with bending corrections) [mm]", "FE − plain string method [mm]"],
            [
                [f"{1000 * r['presag_m']:g} mm", f"{r['elements']}", f"{r['corrected_mm']:.2f}", f"{r['plain_mm']:.2f}"]
                for r in a
            ],
        ),
    ]
    b = data["batch_statics"]
    lines += [
        "",
        f"Batched step-1 kernel, {b['variants']} variants with ±{1000 * b['offset_m']:g} mm dropper "
        f"offsets: {b['vs_host_m']:.1e} m from the host solve, {b['vs_nonlinear_mm']:.2f} mm from "
        f"the nonlinear statics.",
    ]
    return "\n".join(lines)
