"""``warpcat formfind``: nonlinear form-finding of the dropper lengths (BFGS), the lengths of one
span beside the analytic method's, the linear model's check, and optionally the design file
with the form-found lengths."""

from __future__ import annotations

import argparse
import copy
import sys

import numpy as np

from warpcat.cli import common
from warpcat.design.io import design_to_toml
from warpcat.design.presets import ASSUMED, PRESETS
from warpcat.errors import DesignError
from warpcat.fem.mesh import CW, MW
from warpcat.statics import nonlinear as nl
from warpcat.statics.formfind import analytic_lengths, formfind_sections, linear_check


def add_arguments(p: argparse.ArgumentParser) -> None:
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


def _presag_mm(c) -> str:
    """The pre-sag in mm: one value, or each span type's."""
    mm = sorted({round(1000 * float(p), 6) for p in c.layout().presags})
    return "/".join(f"{p:g}" for p in mm)


def run(args) -> int:
    design, source = common.load(args)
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
    n = common.elements_option(args.elements)
    print(
        f"warpcat formfind: {source}, pre-sag {_presag_mm(design.catenary)} mm, gradient {args.gradient}, "
        f"{n} elements between droppers, targets: {args.targets}",
        file=sys.stderr,
    )
    results = formfind_sections(design, gradient=args.gradient, elements=n, targets=args.targets)
    for s, r in enumerate(results):
        if len(results) > 1:
            sec = design.catenary.line().sections[s]
            print(f"tension section {s + 1} of {len(results)}, from {sec.x0:g} m to {sec.masts[-1]:g} m:")
        report(r)
    if args.out:
        _write_design(args.out, design, results, n, source)
    return 0


def report(r) -> None:
    """One line's (or one section's) form-finding: the lengths of one span beside the analytic
    method's, the optimiser's summary, the target errors and the linear model's check."""
    part = r.model.design  # the line, or the section as a line of its own
    c = part.catenary
    lay = c.layout()
    k = min(4, lay.n_spans - 1)  # span 5 of the reference line: far from the ends
    pos = lay.positions[k]
    nd = len(pos)
    j0 = int(np.searchsorted(lay.dropper_span, k))
    a = r.analytic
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
    unstressed = a.unstressed(c.droppers.stiffnesses(len(a.force)))
    for i in range(min(5, nd)):
        j = j0 + i
        print(
            f"{i + 1:7d} {pos[i]:7.2f} {1000 * a.geometric[j]:9.2f} {1000 * geo[j]:9.2f} "
            f"{1000 * (geo[j] - a.geometric[j]):7.2f} {1000 * unstressed[j]:9.2f} "
            f"{1000 * r.lengths[j]:9.2f} {forces[j]:9.2f}"
        )
    print(
        f"BFGS ({r.gradient} gradient): {r.iterations} iterations, {r.nfev} function and {r.njev} gradient "
        f"evaluations, {r.wall_s:.1f} s; {r.message}"
    )
    print(f"largest target error: {r.max_error_mm:.2e} mm")
    for name, v in r.errors_mm.items():
        print(f"  {name:30s} {v:10.2e} mm")
    lc = linear_check(r)
    print(
        f"linear vertical model vs nonlinear statics with these lengths: CW heights within "
        f"{lc['cw_height_mm']:.2f} mm, dropper forces within {lc['dropper_force_pct']:.2f} %"
    )
    plain = analytic_lengths(part, mesh_model.vd, bending=False, lift=mesh_model.mesh.mast_lift)
    print(
        f"FE minus analytic dropper lengths: largest {1000 * np.max(np.abs(geo - a.geometric)):.2f} mm "
        f"(strings with the messenger's bending corrections; the plain string method: "
        f"{1000 * np.max(np.abs(geo - plain.geometric)):.2f} mm)"
    )


def _write_design(path: str, design, results: list, n: int, source: str) -> None:
    """The design file with the form-found unstressed lengths (each section's in turn), its first
    line naming how."""
    out = copy.deepcopy(design)
    out.catenary.droppers.unstressed_lengths = [float(x) for r in results for x in r.lengths]
    r = results[0]
    worst = max(x.max_error_mm for x in results)
    text = design_to_toml(out, ASSUMED if source == "en50318-2002" else None)
    with open(path, "w") as fh:
        fh.write(
            f"# form-found by warpcat formfind ({r.gradient}, {n} elements between droppers), "
            f"largest target error {worst:.2e} mm\n"
        )
        fh.write(text)
    print(f"wrote {path}")
