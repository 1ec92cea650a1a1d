"""Host-side preparation of a batch: the mesh and the three tables of what variants share
(docs/model.md §5.4), each computed once per distinct input.

A matrix group (tensions, densities, dropper stiffness, steady-arm mass) holds K, M, the
loads and the dropper lengths before offsets (warpcat.statics.groups); a step-1 row (a group
plus the dropper offsets) the step-1 geometry, solved for all rows in one launch of the
batched static kernel; a step-2 row (a step-1 row plus the pantograph springs, uplift and
contact stiffness) the static state the transient starts from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.design.spec import Design
from warpcat.design.variants import (
    MATRIX_KEYS,
    STEP1_KEYS,
    STEP2_KEYS,
    VariantData,
    Variants,
    stage_first,
    variant_data,
)
from warpcat.errors import DesignError, SolveError
from warpcat.fem.mesh import Mesh, build_mesh
from warpcat.statics.batched import step1_rows
from warpcat.statics.groups import MatrixGroup, make_group
from warpcat.statics.linear import Factors, StaticState, step2


@dataclass
class Prepared:
    """Everything the host knows about a batch before the time loop, computed once and handed
    on whole: the mesh, the train's stage order, the run's positions, three tables and the row
    of each variant in them (-1: the variant is invalid), and each row's variant data."""

    design: Design
    mesh: Mesh
    """The mesh of the batch (its elements between droppers resolved: the run's, the design's,
    else the integrator's default)."""
    variants: Variants
    integrator: str
    first: np.ndarray
    """Index of each pantograph's first stage, and the stage count last, shape (npanto + 1,)."""
    offsets: np.ndarray
    """Each pantograph's distance behind the first [m], shape (npanto,)."""
    behind: float
    """Distance from the first pantograph to the last [m]."""
    x0: float
    """Start position of the first pantograph [m]."""
    analysis: tuple[float, float]
    """The analysis section [m]."""
    nominal: VariantData
    """The design's own values (no overrides)."""
    nominal_group: int | None
    """The matrix group with the design's own values (None: no variant of the batch has them)."""
    groups: np.ndarray
    """Matrix group of each variant, shape (nv,)."""
    step1: np.ndarray
    """Step-1 row of each variant, shape (nv,)."""
    step2: np.ndarray
    """Step-2 row (static state) of each variant, shape (nv,)."""
    group: list[MatrixGroup]
    """The matrix groups."""
    step1_group: np.ndarray
    """Matrix group of each step-1 row, shape (nstep1,)."""
    y1: np.ndarray
    """Step-1 geometry of each row [m, rad], shape (nstep1, ndof)."""
    e0: np.ndarray
    """Step-1 dropper elongations of each row [m], shape (nstep1, ndropper)."""
    lengths: np.ndarray
    """Unstressed dropper lengths of each step-1 row [m], shape (nstep1, ndropper)."""
    step1_error: list[str | None]
    """Why a step-1 row failed."""
    statics: list[StaticState | None]
    """Static state (steps 1 and 2) of each step-2 row (None: failed)."""
    step2_error: list[str | None]
    """Why a step-2 row failed."""
    errors: list[str | None]
    """Why each variant cannot run (None: it can), one entry a variant."""
    states: list[StaticState | None]
    """The static state of each variant (its step-2 row's; None: invalid or failed), one entry a
    variant."""
    u2: np.ndarray | None = None
    """Step-2 displacements of the rows, shape (nstep2, ndof): each StaticState.u2 is a row of
    it (one block, so that releasing it gives the memory back)."""

    def release_displacements(self) -> None:
        """Drop the step-2 displacements (StaticState.u2, ndof float64 a row: the largest host
        array after the step-1 geometry) once the device holds them."""
        for st in self.statics:
            if st is not None:
                st.u2 = None
        self.u2 = None

    def runnable(self) -> np.ndarray:
        """Indices of the variants that can run."""
        return np.array([v for v, why in enumerate(self.errors) if why is None], dtype=int)


def _error(variants: Variants, v: int, groups, step1, step2, group, s1err, s2err) -> str | None:
    """Why variant v cannot run (None: it can): refused, or a failed table row."""
    if v in variants.invalid:
        return variants.invalid[v]
    if groups[v] < 0 or step2[v] < 0:
        return "invalid"
    return group[groups[v]].error or s1err[step1[v]] or s2err[step2[v]]


def _table(variants: Variants, names: tuple[str, ...], valid: list[int], parent: np.ndarray | None = None):
    """Row of every variant in the table keyed by `names` (and its parent table's row), and
    one representative variant per row."""
    keys: dict[bytes, int] = {}
    rows = np.full(variants.nvariant, -1, dtype=int)
    reps: list[int] = []
    for v in valid:
        k = variants.key(v, names) + (b"" if parent is None else int(parent[v]).to_bytes(8, "little"))
        if k not in keys:
            keys[k] = len(reps)
            reps.append(v)
        rows[v] = keys[k]
    return rows, reps


def prepare(design: Design, variants: Variants, integrator: str, elements: int, device: str = "cpu") -> Prepared:
    """Mesh (`elements` between droppers), matrix groups and static states (steps 1 and 2) of
    the batch, each computed once per distinct input: step 1 of all rows in one launch of the
    batched static kernel; the variant data once per step-2 row."""
    mesh = build_mesh(design.catenary, elements)
    x0, _ = design.span_range()
    train = design.train
    first = stage_first(train)
    offsets = np.array([p.offset for p in train])
    valid = [v for v in range(variants.nvariant) if v not in variants.invalid]
    groups, greps = _table(variants, MATRIX_KEYS, valid)
    step1, s1reps = _table(variants, STEP1_KEYS, valid, groups)
    step2_rows, s2reps = _table(variants, STEP2_KEYS, valid, step1)
    # a group's first variant starts a step-2 row: its data serves both tables
    data = {v: variant_data(design, variants, v, first, offsets) for v in s2reps}
    masses: dict = {}  # groups that differ in their tensions only share their mass matrices
    group = [make_group(mesh, design.catenary, data[v], x0, masses) for v in greps]
    s1g = np.array([groups[v] for v in s1reps], dtype=int)
    nd = len(mesh.dropper_nodes)
    lengths = np.zeros((len(s1reps), nd))
    for r, v in enumerate(s1reps):
        base = group[s1g[r]].lengths
        if base is not None:
            lengths[r] = base + np.atleast_1d(variants.get("dropper_offset", v))
    y1, e0, s1err, _ = step1_rows(mesh, design.catenary, group, s1g, lengths, device)
    statics, s2err = [], []
    factors = Factors()
    u2_rows = np.zeros((len(s2reps), mesh.ndof))
    for r2, v in enumerate(s2reps):
        r1, g = step1[v], group[groups[v]]
        if g.error or s1err[r1]:
            statics.append(None)
            s2err.append(g.error or s1err[r1])
            continue
        vd = data[v]
        try:
            u2, yp, fc = step2(
                mesh,
                vd,
                y1[r1],
                e0[r1],
                x0,
                K=g.K,
                B=g.B,
                n=g.contact0,
                factors=factors,
                matrices=(groups[v], vd.stage_k.tobytes(), vd.k_c.tobytes()),
            )
            u2_rows[r2] = u2
            statics.append(
                StaticState(y1=y1[r1], lengths=lengths[r1], e0=e0[r1], u2=u2_rows[r2], y_panto=yp, contact_force=fc)
            )
            s2err.append(None)
        except (SolveError, DesignError, np.linalg.LinAlgError) as e:  # flagged; the batch goes on
            statics.append(None)
            s2err.append(f"static solve failed: {e}")
    own_values = variants.design_values
    nominal = Variants(values=own_values, nvariant=1, invalid={}, design_values=own_values)
    own = nominal.key(0, MATRIX_KEYS)
    errors = [_error(variants, v, groups, step1, step2_rows, group, s1err, s2err) for v in range(variants.nvariant)]
    return Prepared(
        design=design,
        mesh=mesh,
        variants=variants,
        integrator=integrator,
        first=first,
        offsets=offsets,
        behind=float(train[-1].offset),
        x0=x0,
        analysis=design.run.analysis_range(design.catenary),
        nominal=variant_data(design, nominal, 0, first, offsets),
        nominal_group=next((g for g, v in enumerate(greps) if variants.key(v, MATRIX_KEYS) == own), None),
        groups=groups,
        step1=step1,
        step2=step2_rows,
        group=group,
        step1_group=s1g,
        y1=y1,
        e0=e0,
        lengths=lengths,
        step1_error=s1err,
        statics=statics,
        step2_error=s2err,
        errors=errors,
        states=[statics[r] if r >= 0 else None for r in step2_rows],
        u2=u2_rows,
    )
