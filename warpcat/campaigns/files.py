"""Campaign files: what a sweep or a Monte Carlo study varies, read from TOML and checked
before anything runs, and expanded into variants and chunks.

A campaign file has the tables

- ``[campaign]``: name, description, the base design (a preset name or a design file, relative
  to the campaign file), samples, sampling (random | lhs | sobol), seed, chunk (variants per
  batch), nominal (add sample 0: every [[vary]] input at its base value);
- ``[run]``: run settings, the fields of ``run`` in `warpcat design show`;
- ``[set]``: any other fixed change of the base design, by dotted path;
- ``[[grid]]``: a full-factorial axis: path and values (or start, stop and step or num);
- ``[[vary]]``: a Monte Carlo input: path, a scipy.stats distribution and its parameters,
  ``per = "dropper"`` for one draw per dropper.

Both [[grid]] and [[vary]] take ``apply``: "value" (the number is the field's value), "add"
(base + number) or "relative" (base x (1 + number)). The variant id is
``grid_point * samples_per_point + sample``; sample k's draws are the same at every grid
point (common random numbers), so grid points differ only by what the grid changes.
The fields are documented in sweeps/README.md.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from warpcat.campaigns import compliance, repeats
from warpcat.campaigns.sampling import SAMPLINGS, check_distribution_name, make_distribution, parameter_keys, uniforms
from warpcat.campaigns.sobol import GROUPINGS, groups, plan
from warpcat.design import paths as fl
from warpcat.design import toml_table as tt
from warpcat.design.io import base_design, design_to_toml, read_toml
from warpcat.design.spec import Design, Run
from warpcat.design.variants import MATRIX_KEYS, nominal
from warpcat.dynamics.integrators import scheme
from warpcat.errors import DesignError
from warpcat.statics.own_droppers import with_own_droppers

TOP_KEYS = ("campaign", "run", "set", "grid", "vary", "acceptance", "repeats")
CAMPAIGN_KEYS = ("name", "description", "design", "samples", "sampling", "seed", "chunk", "nominal")
GRID_KEYS = ("path", "values", "start", "stop", "step", "num", "apply")
VARY_KEYS = ("path", "distribution", "per", "apply", "group")
APPLY = ("value", "add", "relative")
MAX_VARIANTS = 10_000_000
MAX_CHUNK = 100_000


@dataclass
class Input:
    """One varied field of a campaign."""

    path: str
    """Dotted design path (fields.py)."""
    where: str
    """Where it is in the file, e.g. 'vary[1]'."""
    apply: str
    """'value', 'add' or 'relative'."""
    base: object
    """The base design's value at the path."""
    values: list | None = None
    """Grid: the axis values, as written in the file."""
    dist: object = None
    """Monte Carlo: the frozen scipy.stats distribution."""
    per: str | None = None
    """Monte Carlo: 'dropper' for one draw per dropper of the line."""
    group: str | None = None
    """Saltelli sampling, a per-dropper input: its droppers as one group ('all'), a group a span
    ('span') or a group a dropper position ('position') (warpcat.campaigns.sobol)."""

    @property
    def kernel(self) -> str | None:
        """The PARAMETERS name the kernels vary it through (None: it splits batches)."""
        return fl.kernel_parameter(self.path)

    def resolve(self, x):
        """The field's value for the number x of the file or the draw."""
        if self.apply == "value" or isinstance(x, str):
            return x
        base = 0.0 if self.base is None else self.base
        return base + x if self.apply == "add" else base * (1.0 + x)


@dataclass
class Chunk:
    """Variants that run as one batch."""

    index: int
    variants: np.ndarray
    """Variant ids, sorted by matrix group."""


@dataclass
class Campaign:
    """A checked campaign."""

    name: str
    description: str
    design_source: str
    """Preset name or the design file's path."""
    design: Design
    """The base design with [run] and [set] applied, validated."""
    samples: int
    sampling: str
    seed: int
    chunk: int
    nominal: bool
    grid: list[Input]
    vary: list[Input]
    spec: dict = field(default_factory=dict)
    """The file's content with the base design written out: what the manifest holds."""
    acceptance: dict | None = None
    """[acceptance]: the system, line speed and criteria file of the report's probability of
    non-compliance (warpcat.campaigns.compliance), or None; not part of the digest (it changes
    no run)."""
    repeats: dict | None = None
    """[repeats]: runs and where (warpcat.campaigns.repeats), or None; part of the digest."""

    @property
    def inputs(self) -> list[Input]:
        return self.grid + self.vary

    @property
    def samples_per_point(self) -> int:
        if self.sampling == "saltelli":  # A, B and one AB matrix a group
            return self.samples * (len(self.sobol_groups) + 2)
        return self.samples + (1 if self.nominal else 0)

    @property
    def sobol_groups(self) -> list:
        """The groups of the Saltelli plan (warpcat.campaigns.sobol.groups)."""
        return groups(self.vary, self.design.catenary.line().dropper_span)

    @property
    def grid_points(self) -> int:
        return math.prod(len(g.values) for g in self.grid)

    @property
    def nvariant(self) -> int:
        return self.grid_points * self.samples_per_point

    @property
    def ndropper(self) -> int:
        c = self.design.catenary
        return c.line().n_droppers

    def digest(self) -> str:
        """Hash of the resolved campaign (the same content gives the same hash, wherever the file is)."""
        return hashlib.sha256(json.dumps(self.spec, sort_keys=True).encode()).hexdigest()[:16]

    def table(self) -> dict[str, np.ndarray]:
        """The variants: 'variant', 'grid_point', 'sample' and every input's resolved value
        (shape (nvariant,) or (nvariant, ndropper) for per-dropper inputs). Vectorised: each
        grid axis is resolved once and indexed (the last axis varies fastest)."""
        ns = self.samples_per_point
        ids = np.arange(self.nvariant)
        out = {"variant": ids, "grid_point": ids // ns, "sample": ids % ns}
        stride = self.grid_points
        for g in self.grid:
            stride //= len(g.values)
            vals = [g.resolve(v) for v in g.values]
            col = np.array(vals, dtype=object if any(isinstance(v, str) for v in vals) else None)
            out[g.path] = col[(out["grid_point"] // stride) % len(g.values)]
        if self.vary:
            dims = [self.ndropper if v.per == "dropper" else 1 for v in self.vary]
            if self.sampling == "saltelli":
                us = plan(self.seed, self.samples, dims, self.sobol_groups)
            else:
                us = uniforms(self.sampling, self.seed, self.samples, dims)
            for v, u in zip(self.vary, us):
                x = np.asarray(v.resolve(v.dist.ppf(u)), dtype=np.int64 if v.path == fl.IRREGULARITY_SEED else float)
                if self.nominal:  # sample 0: the base value
                    x = np.concatenate(
                        [
                            np.full(
                                (1, x.shape[1]),
                                v.resolve(0.0)
                                if v.apply != "value"
                                else (0.0 if v.path == fl.LENGTH_ERROR else v.base),
                            ),
                            x,
                        ]
                    )
                x = x[out["sample"]]
                out[v.path] = x if v.per == "dropper" else x[:, 0]
        return out

    def values_of(self, table: dict, k: int) -> dict[str, object]:
        """Input path -> value of variant k."""
        out = {}
        for inp in self.inputs:
            x = table[inp.path][k]
            out[inp.path] = x if isinstance(x, (str, np.ndarray)) else x.item() if hasattr(x, "item") else x
        return out

    def chunks(self, table: dict | None = None, variants=None) -> list[Chunk]:
        """The campaign's batches: variants with the same mesh-changing fields together (groups
        in the order of their first variant), sorted by their matrix group (ties in variant
        order), cut into pieces of `chunk` variants. `variants`: only these ids, in that order."""
        table = self.table() if table is None else table
        split = [i.path for i in self.inputs if i.kernel is None]
        matrix = [i.path for i in self.inputs if i.kernel in MATRIX_KEYS]
        ids = np.arange(self.nvariant) if variants is None else np.asarray([int(v) for v in variants], dtype=np.int64)
        if len(ids) == 0:
            return []
        if any(table[p].ndim != 1 for p in split + matrix):  # per-dropper keys: compare them as bytes
            return self._chunks_by_key(table, ids, split, matrix)
        pos = np.arange(len(ids))
        if split:
            codes = np.stack([_codes(table[p][ids]) for p in split], axis=1)
            _, first, group = np.unique(codes, axis=0, return_index=True, return_inverse=True)
            rank = np.empty(len(first), dtype=np.int64)
            rank[np.argsort(first, kind="stable")] = np.arange(len(first))
            group = rank[group.ravel()]
        else:
            group = np.zeros(len(ids), dtype=np.int64)
        keys = [pos] + [_codes(table[p][ids]) for p in reversed(matrix)] + [group]
        order = np.lexsort(keys)
        ids, group = ids[order], group[order]
        starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
        ends = np.r_[starts[1:], len(ids)]
        out: list[Chunk] = []
        for a, b in zip(starts, ends):
            for s in range(a, b, self.chunk):
                out.append(Chunk(index=len(out), variants=ids[s : min(s + self.chunk, b)].copy()))
        return out

    def _chunks_by_key(self, table: dict, ids: np.ndarray, split: list, matrix: list) -> list[Chunk]:
        groups: dict[tuple, list[int]] = {}
        for k in ids.tolist():
            groups.setdefault(tuple(_key(table[p][k]) for p in split), []).append(k)
        out: list[Chunk] = []
        for members in groups.values():
            members.sort(key=lambda k: tuple(_key(table[p][k]) for p in matrix))
            for s in range(0, len(members), self.chunk):
                out.append(Chunk(index=len(out), variants=np.array(members[s : s + self.chunk])))
        return out

    def check_variants(self, table: dict | None = None, progress=None) -> None:
        """Refuse the campaign (DesignError naming the field, the value, the variant and the
        allowed range) when an input is out of range. Each input is checked on its own, the
        others at their base values: a grid axis at each of its values, a drawn input at its
        smallest and largest draw (the dropper-length errors as a whole column). What only a
        combination of inputs breaks is flagged per variant when its chunk runs.
        `progress(done, total)` is called after each input."""
        table = self.table() if table is None else table
        enc = self.design.catenary.encumbrance
        for n, inp in enumerate(self.inputs):
            col = table[inp.path]
            if inp.path == fl.LENGTH_ERROR:
                bad = ~np.isfinite(col) | (np.abs(col) >= enc)
                if bad.any():
                    k = int(np.flatnonzero(bad.reshape(len(col), -1).any(axis=1))[0])
                    raise DesignError(
                        fl.LENGTH_ERROR,
                        float(np.max(np.abs(np.atleast_1d(col[k])))),
                        f"must be finite with |error| < the encumbrance {enc} m (variant {k}, "
                        f"from {self._where(fl.LENGTH_ERROR)})",
                    )
            else:
                for k in self._candidates(inp, col):
                    x = col[k]
                    x = x if isinstance(x, (str, np.ndarray)) else x.item() if hasattr(x, "item") else x
                    try:
                        fl.with_values(self.design, {inp.path: x}).validate()
                    except DesignError as e:
                        raise DesignError(
                            e.field,
                            e.value,
                            f"{e.allowed} (variant {k}" + (f", from {inp.where})" if e.field == inp.path else ")"),
                        ) from None
            if progress is not None:
                progress(n + 1, len(self.inputs))
        self._check_groups(table)

    def _check_groups(self, table: dict) -> None:
        """Each distinct combination of the mesh-changing inputs (a batch group) on the base
        design: their values build the design every chunk of the group runs."""
        split = [i.path for i in self.inputs if i.kernel is None]
        if len(split) < 2:
            return  # one input alone is checked above
        codes = np.stack([_codes(table[p]) if table[p].ndim == 1 else _codes_rows(table[p]) for p in split], axis=1)
        _, first = np.unique(codes, axis=0, return_index=True)
        for k in sorted(int(i) for i in first):
            vals = {p: self.values_of(table, k)[p] for p in split}
            try:
                fl.with_values(self.design, vals).validate()
            except DesignError as e:
                where = next((i.where for i in self.inputs if i.path == e.field), None)
                raise DesignError(
                    e.field, e.value, f"{e.allowed} (variant {k}" + (f", from {where})" if where else ")")
                ) from None

    def _candidates(self, inp: Input, col: np.ndarray) -> list[int]:
        """Variants whose value of `inp` stands for all: the first of each grid value, or the
        smallest and largest draw (and the first non-finite one)."""
        if inp.values is not None:  # a grid axis: its values repeat in blocks
            _, first = np.unique(col.astype(str) if col.dtype == object else col, return_index=True)
            return sorted(int(k) for k in first)
        flat = col.reshape(len(col), -1)
        bad = ~np.isfinite(flat).all(axis=1)
        if bad.any():
            return [int(np.flatnonzero(bad)[0])]
        return sorted({int(np.argmin(flat.min(axis=1))), int(np.argmax(flat.max(axis=1)))})

    def _where(self, path: str) -> str:
        return next((i.where for i in self.inputs if i.path == path), "the base design")

    def job(self, chunk: Chunk, table: dict, device: str = "cpu", threads: int | None = None) -> Job:
        """Everything a worker needs to run one chunk (picklable, no file access)."""
        split = {i.path for i in self.inputs if i.kernel is None}
        first = self.values_of(table, int(chunk.variants[0]))
        design = fl.with_values(self.design, {p: x for p, x in first.items() if p in split}).validate()
        design = with_own_droppers(design)  # each dropper's EA / L and mass, taken by every variant
        params = sorted({i.kernel for i in self.inputs if i.kernel is not None})
        nd = design.catenary.line().n_droppers
        overrides: dict[str, list] = {p: [] for p in params}
        inputs: dict[str, list] = {i.path: [] for i in self.inputs}
        for k in chunk.variants:
            vals = self.values_of(table, int(k))
            for p, x in vals.items():
                inputs[p].append(x)
            kernel_vals = {p: x for p, x in vals.items() if p not in split}
            d = fl.with_values(design, kernel_vals)
            nom = nominal(d, nd)
            for p in params:
                if p == "dropper_offset":
                    e = kernel_vals[fl.LENGTH_ERROR]
                    overrides[p].append(np.broadcast_to(np.asarray(e, float), (nd,)).copy())
                else:
                    overrides[p].append(nom[p][0])
        return Job(
            campaign=self.name,
            chunk=chunk.index,
            design=design,
            variants=chunk.variants.copy(),
            grid_point=table["grid_point"][chunk.variants].copy(),
            sample=table["sample"][chunk.variants].copy(),
            inputs=inputs,
            overrides={p: np.asarray(v) for p, v in overrides.items()},
            device=device,
            threads=threads,
            repeats=self.repeats,
            source=self.design_source,
        )


def _check_dropper_count(design: Design, grid: list[Input]) -> None:
    """Per-dropper draws need the same droppers in every variant: refuse a grid value (of
    n_spans, a spans entry, a span type's positions ...) that changes their number."""
    nd = design.catenary.line().n_droppers
    for g in grid:
        if not g.path.startswith("catenary."):
            continue  # only the catenary holds droppers
        for j, x in enumerate(g.values):
            try:
                n = fl.with_values(design, {g.path: g.resolve(x)}).catenary.line().n_droppers
            except (KeyError, IndexError, TypeError, ValueError):
                continue  # an invalid value: refused by the checks that follow, in its own words
            if n != nd:
                raise DesignError(
                    f"{g.where}.values[{j}]",
                    x,
                    f"gives {n} droppers, the base design {nd}: per-dropper draws need a fixed number of "
                    f"droppers; do not vary {g.path} on the grid",
                )


def _key(x):
    if isinstance(x, np.ndarray):
        return x.tobytes()
    return x


def _codes_rows(col: np.ndarray) -> np.ndarray:
    """Each row's rank among the column's distinct rows (per-dropper values)."""
    return np.unique(col.reshape(len(col), -1), axis=0, return_inverse=True)[1].ravel()


def _codes(col: np.ndarray) -> np.ndarray:
    """Each value's rank among the column's distinct values (the order Python sorts them in)."""
    return np.unique(col, return_inverse=True)[1].ravel()


@dataclass
class Job:
    """One chunk, ready to run anywhere (warpcat.campaigns.runner.run_job)."""

    campaign: str
    chunk: int
    design: Design
    variants: np.ndarray
    grid_point: np.ndarray
    sample: np.ndarray
    inputs: dict[str, list]
    """Input path -> the variants' values, as in the table."""
    overrides: dict[str, np.ndarray]
    """PARAMETERS name -> one value per variant (run_batch)."""
    device: str = "cpu"
    threads: int | None = None
    repeats: dict | None = None
    """[repeats] (warpcat.campaigns.repeats), or None."""
    source: str = ""
    """The campaign's design source (preset name or file): whose discretisation uncertainty applies."""


def _check_single_dropper_value(design, path: str, where: str) -> None:
    """Refuse varying the one stiffness or mass of every dropper where the design gives each
    dropper its own (EA or a density, or a value per dropper): the field would not be used."""
    d = design.catenary.droppers
    own_values = {"stiffness": ("axial_stiffness", "stiffness_each"), "mass": ("linear_density", "mass_each")}
    for field_, own in own_values.items():
        given = [o for o in own if getattr(d, o) is not None]
        if path == f"catenary.droppers.{field_}" and given:
            raise DesignError(
                where,
                path,
                f"is not used: the design gives each dropper its own {field_} (catenary.droppers.{given[0]})",
            )


def _grid_values(entry: dict, where: str, tp) -> list:
    has_values = "values" in entry
    has_range = any(k in entry for k in ("start", "stop", "step", "num"))
    if has_values == has_range:
        raise DesignError(where, entry, "needs either values = [...] or start, stop and step (or num)")
    if has_values:
        vals = entry["values"]
        if not isinstance(vals, list) or not vals:
            raise DesignError(f"{where}.values", vals, "must be a non-empty list")
        if len(set(map(repr, vals))) != len(vals):
            raise DesignError(f"{where}.values", vals, "has repeated values")
        return vals
    for k in ("start", "stop"):
        if k not in entry:
            raise DesignError(f"{where}.{k}", None, "is required with a range (start, stop and step or num)")
        tt.number(f"{where}.{k}", entry[k])
    a, b = float(entry["start"]), float(entry["stop"])
    if ("step" in entry) == ("num" in entry):
        raise DesignError(where, entry, "a range needs exactly one of step and num")
    if "num" in entry:
        n = tt.integer(f"{where}.num", entry["num"], 1, MAX_VARIANTS)
        vals = list(np.linspace(a, b, n)) if n > 1 else [a]
    else:
        step = entry["step"]
        if not tt.number(f"{where}.step", step, finite=False) > 0 or b < a:
            raise DesignError(f"{where}.step", step, "must be a number > 0, with start <= stop")
        n = int(math.floor((b - a) / step + 1e-9)) + 1
        if n > MAX_VARIANTS:
            raise DesignError(f"{where}.step", step, f"gives {n} values; at most {MAX_VARIANTS}")
        vals = [a + i * step for i in range(n)]
    vals = [float(v) for v in vals]
    if tp is int:
        if not all(float(v).is_integer() for v in vals):
            raise DesignError(where, vals, "must give whole numbers: the field is an integer")
        vals = [int(v) for v in vals]
    return vals


def parse(data: dict, folder: Path | str = ".", source: str = "<campaign>") -> Campaign:
    """Check a campaign read from TOML; every refusal is a DesignError naming the key."""
    folder = Path(folder)
    if not isinstance(data, dict):
        raise DesignError(source, data, "must be a TOML table")
    tt.refuse_unknown(data, TOP_KEYS, "")
    head = tt.Table(
        data.get("campaign"),
        "campaign",
        CAMPAIGN_KEYS,
        "a [campaign] table with at least name and design is required",
    )
    name = head.get("name")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}", name):
        raise DesignError("campaign.name", name, "must be 1-100 letters, digits, '_', '-' or '.'")
    description = head.string("description", "")
    base, design_source = base_design(head.get("design"), "campaign.design", folder)

    run_keys = [f.name for f in dataclasses.fields(Run)]
    run = tt.Table(data.get("run", {}), "run", run_keys, "must be a table of run settings").data
    fixed = {f"run.{k}": v for k, v in run.items()}
    sets = data.get("set", {})
    if not isinstance(sets, dict):
        raise DesignError("set", sets, "must be a table of dotted paths")
    for p, v in sets.items():
        fl.check_path(base, p, f"set.{p}")
        if p == fl.LENGTH_ERROR:
            raise DesignError(f"set.{p}", v, "is a campaign input: vary it with [[grid]] or [[vary]]")
        fixed[p] = v
    types_ = fl.field_types(base)
    for p, v in fixed.items():
        fixed[p] = _typed(_file_key(p, run, sets), v, types_.get(p, float))
    try:
        design = fl.with_values(base, fixed).validate()
        scheme(design.run.integrator)
    except DesignError as e:
        raise DesignError(_file_key(e.field, run, sets), e.value, e.allowed) from None

    seen: dict[str, str] = {}
    grid: list[Input] = []
    vary: list[Input] = []
    for kind, keys in (("grid", GRID_KEYS), ("vary", VARY_KEYS)):
        entries = data.get(kind, [])
        if not isinstance(entries, list):
            raise DesignError(kind, entries, f"must be an array of tables: [[{kind}]]")
        for i, entry in enumerate(entries):
            where = f"{kind}[{i}]"
            if not isinstance(entry, dict):
                raise DesignError(where, entry, "must be a table")
            if kind == "vary":
                check_distribution_name(entry.get("distribution"), f"{where}.distribution")
            extra = parameter_keys(entry.get("distribution", "")) if kind == "vary" else ()
            tt.refuse_unknown(entry, keys + extra, where)
            path = entry.get("path")
            if path is None:
                raise DesignError(f"{where}.path", None, "is required: the dotted field path to vary")
            if path == fl.IRREGULARITY_SEED and design.catenary.irregularity is None:
                raise DesignError(
                    f"{where}.path", path, "the base design has no [catenary.irregularity] (set its rms and band)"
                )
            tp = fl.check_path(design, path, f"{where}.path")
            _check_single_dropper_value(design, path, f"{where}.path")
            if path in seen:
                raise DesignError(f"{where}.path", path, f"is varied already by {seen[path]}")
            if path in fixed:
                raise DesignError(f"{where}.path", path, "is also fixed by [run] or [set]")
            seen[path] = where
            apply = tt.string(f"{where}.apply", entry.get("apply", "value"), APPLY)
            base_value = fl.get_value(design, path)
            if apply != "value" and (tp is not float or base_value is None):
                raise DesignError(
                    f"{where}.apply",
                    apply,
                    f"'add' and 'relative' need a number field with a value in the base design; "
                    f"{path} is {base_value!r}",
                )
            inp = Input(path=path, where=where, apply=apply, base=base_value)
            if kind == "grid":
                inp.values = _grid_values(entry, where, tp)
                for j, x in enumerate(inp.values):
                    if tp in (float, int) and (isinstance(x, bool) or not isinstance(x, (int, float))):
                        raise tt.type_error(f"{where}.values[{j}]", x, f"a number: {path} is a number field")
                    if tp is str and not isinstance(x, str):
                        raise tt.type_error(f"{where}.values[{j}]", x, f"a string: {path} is a text field")
                if tp is float:
                    inp.values = [float(x) for x in inp.values]
                grid.append(inp)
            else:
                seed = entry.get("distribution") == "seed"
                if seed != (path == fl.IRREGULARITY_SEED):
                    raise DesignError(
                        f"{where}.distribution",
                        entry.get("distribution"),
                        f'distribution = "seed" is for {fl.IRREGULARITY_SEED} alone, which takes no other'
                        if seed
                        else f'{fl.IRREGULARITY_SEED} takes distribution = "seed" (a profile per sample)',
                    )
                if tp is not float and not seed:
                    raise DesignError(f"{where}.path", path, "a distribution needs a number (float) field")
                inp.dist = make_distribution(entry, where)
                per = entry.get("per")
                if per is not None:
                    if per != "dropper" or path != fl.LENGTH_ERROR:
                        raise DesignError(f"{where}.per", per, f'only per = "dropper" is allowed, on {fl.LENGTH_ERROR}')
                inp.per = per
                grouping = entry.get("group")
                if grouping is not None:
                    if per != "dropper" or grouping not in GROUPINGS:
                        raise DesignError(
                            f"{where}.group", grouping, f'must be one of {GROUPINGS}, on a per = "dropper" input'
                        )
                    if head.get("sampling") not in ("saltelli", "pce"):
                        raise DesignError(f"{where}.group", grouping, 'groups are for sampling = "saltelli" or "pce"')
                inp.group = grouping
                vary.append(inp)
    if any(v.per == "dropper" for v in vary):
        _check_dropper_count(design, grid)

    sampling = head.string("sampling", "random", SAMPLINGS)
    if vary:
        if "samples" not in head:
            raise DesignError("campaign.samples", None, "is required with [[vary]] inputs")
        samples = head.integer("samples", None, 1, MAX_VARIANTS)
        if "seed" not in head:
            raise DesignError("campaign.seed", None, "is required with [[vary]] inputs (the draws are keyed by it)")
        seed = head.integer("seed", None, 0, 2**63 - 1)
        if sampling in ("sobol", "saltelli", "pce") and samples & (samples - 1):
            raise DesignError(
                "campaign.samples",
                samples,
                f"Sobol sampling needs a power of 2 to keep its balance, e.g. {1 << samples.bit_length()}",
            )
    else:
        samples = head.integer("samples", 1, 1)
        if samples != 1:
            raise DesignError("campaign.samples", samples, "must be 1 (or left out) without [[vary]] inputs")
        seed = head.integer("seed", 0, 0, 2**63 - 1)
    nominal_flag = head.boolean("nominal", False)
    if nominal_flag and not vary:
        raise DesignError("campaign.nominal", nominal_flag, "needs [[vary]] inputs: it adds their unperturbed sample")
    if nominal_flag and sampling == "saltelli":
        raise DesignError("campaign.nominal", nominal_flag, "a Saltelli plan has no nominal sample: leave it out")
    if sampling in ("saltelli", "pce") and not vary:
        raise DesignError("campaign.sampling", sampling, "needs [[vary]] inputs: their Sobol indices are what it gives")
    if nominal_flag and sampling == "pce":
        raise DesignError(
            "campaign.nominal", nominal_flag, "a polynomial chaos plan has no nominal sample: leave it out"
        )
    if sampling == "pce":
        for i, v in enumerate(vary):
            if v.dist.dist.name not in ("uniform", "norm"):
                raise DesignError(
                    f"vary[{i}].distribution",
                    v.dist.dist.name,
                    'a polynomial chaos expansion (sampling = "pce") takes uniform or normal inputs',
                )
    chunk = head.integer("chunk", 64, 1, MAX_CHUNK)

    spec = copy.deepcopy(data)
    acceptance = compliance.parse(spec.pop("acceptance", None), folder, design.run.speed_kmh)
    spec["campaign"] = {**spec["campaign"], "design": design_source}
    spec["base_design_toml"] = design_to_toml(base)
    camp = Campaign(
        name=name,
        description=description,
        design_source=design_source,
        design=design,
        samples=samples,
        sampling=sampling,
        seed=seed,
        chunk=chunk,
        nominal=nominal_flag,
        grid=grid,
        vary=vary,
        spec=spec,
        acceptance=acceptance,
        repeats=repeats.parse(data.get("repeats")),
    )
    if camp.nvariant > MAX_VARIANTS:
        raise DesignError("campaign.samples", samples, f"gives {camp.nvariant} variants; at most {MAX_VARIANTS}")
    return camp


def _typed(field_: str, value, tp):
    """A [run] or [set] value of its field's type (a float from an integer); its range is the
    design's own check."""
    if tp is float:
        return tt.number(field_, value, finite=False)
    if tp is int:
        return tt.integer(field_, value)
    if tp is str:
        return tt.string(field_, value)
    return value


def _file_key(field_: str, run: dict, sets: dict) -> str:
    """The campaign-file key that set a design field, for an error message."""
    if field_.startswith("run.") and field_[4:] in run:
        return field_
    if field_ in sets:
        return f"set.{field_}"
    return f"campaign.design ({field_})"


def load(path: str | Path) -> Campaign:
    """Read and check a campaign file; then check every variant's inputs."""
    p = Path(path)
    camp = parse(read_toml(p, "FILE", "campaign file"), p.parent, str(p))
    camp.check_variants()
    return camp
