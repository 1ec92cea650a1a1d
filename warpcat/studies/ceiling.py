"""Plain-C performance ceiling of the linear Newmark step on one CPU core.

``csrc/newmark_pack.c`` runs the same passes as the Warp Newmark step on packs of 1 or 8
variants (state interleaved variant-fastest, the band factor shared by the pack):

1. right-hand side M (cm_u u + cm_d d) + C_K (ck_u u + ck_d d) fused with the forward
   substitution of L D L^T (d read only when damped);
2. backward substitution fused with the update of the displacement u and its increment d
   (average acceleration as its three-level recursion, docs/model.md §5.4.2);
3. a local part: a truncated solve for a load on the contact element (moving at
   CONTACT_SPEED), 1e-6 of it added to u, and the sum of the dropper elongations.

``csrc/fma_peak.c`` measures the core's fp64 FMA throughput, so that the step's flop rate can
be given as a share of the peak; ``csrc/bandwidth.c`` its streaming bandwidth from L2, L3 and
memory, for the step's bytes. Both are built with gcc (when present) and cached under
``~/.cache/warpcat/`` by a hash of the source, the flags, the compiler and the CPU.

Flops and bytes are counted analytically from the C loops (an FMA counts 2 flops); bytes
are the state arrays read and written per variant-step plus the band factor read in both
passes, shared by the `lanes` variants of a pack.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import hashlib
import math
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np

from warpcat.design import variants as params
from warpcat.design.presets import preset
from warpcat.design.variants import variant_data
from warpcat.fem import assembly as asm
from warpcat.fem import laws
from warpcat.fem.band import to_band
from warpcat.fem.mesh import CW, build_mesh, dof
from warpcat.statics.groups import step_matrix
from warpcat.statics.own_droppers import with_own_droppers

CSRC = Path(__file__).parent / "csrc"
CACHE = Path.home() / ".cache" / "warpcat"
FLAGS = ("-std=c99", "-O3", "-march=native", "-ffp-contract=fast", "-shared", "-fPIC")
"""gcc flags of both libraries (-ffp-contract=fast: under -std=c99 gcc would not fuse a*b+c)."""

LANES = (1, 8)
"""Pack sizes compiled into newmark_pack.c."""
CONTACT_SPEED = 69.44
"""Speed of the contact element of the local part [m/s] (250 km/h)."""
CONTACT_START = 5.0
"""Start of the contact, past the first node [m]."""
LOCAL_HALF_WIDTH = 26
"""Half-width of the local solve [nodes]."""
LOCAL_EPS = 1e-6
"""Scale of the local correction added to u [m/N]."""
NB = 6
"""Band columns: half-bandwidth 5 plus the diagonal."""
WZ_MAX = 64
"""Largest local half-width newmark_pack.c accepts [nodes]."""


def unavailable() -> str | None:
    """Why the C ceiling cannot be built here, or None when it can."""
    if shutil.which("gcc") is None:
        return "gcc not found on PATH"
    return None


@functools.cache
def compiler() -> str:
    """First line of ``gcc --version``."""
    out = subprocess.run(["gcc", "--version"], capture_output=True, text=True, check=True).stdout
    return out.splitlines()[0].strip()


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("model name", "flags")):
                return line
    except OSError:
        pass
    return platform.processor()


@functools.cache
def _library(name: str) -> ctypes.CDLL:
    """Compile csrc/<name>.c (or reuse the cached build) and load it."""
    src = (CSRC / f"{name}.c").read_bytes()
    key = hashlib.sha256(
        b"\0".join([src, " ".join(FLAGS).encode(), compiler().encode(), platform.machine().encode(), _cpu().encode()])
    ).hexdigest()[:16]
    CACHE.mkdir(parents=True, exist_ok=True)
    so = CACHE / f"{name}-{key}.so"
    if not so.exists():
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=CACHE)
        os.close(fd)
        try:
            subprocess.run(
                ["gcc", *FLAGS, "-o", tmp, str(CSRC / f"{name}.c"), "-lm"], check=True, capture_output=True, text=True
            )
            os.replace(tmp, so)  # atomic: concurrent builders leave one complete file
        except subprocess.CalledProcessError as e:
            os.unlink(tmp)
            raise RuntimeError(f"gcc failed on {name}.c:\n{e.stderr}") from None
    return ctypes.CDLL(str(so))


_P = ctypes.POINTER(ctypes.c_double)
_PI = ctypes.POINTER(ctypes.c_int)


class _System(ctypes.Structure):
    """Mirror of `System` in newmark_pack.c (field order and types must match)."""

    _fields_ = [
        ("ndof", ctypes.c_int),
        ("nnode", ctypes.c_int),
        ("fac", _P),
        ("pm", _P),
        ("ksa", _P),
        ("freem", _P),
        ("emass", _P),
        ("estiff", _P),
        ("x", _P),
        ("drop_node", _PI),
        ("ndrop", ctypes.c_int),
        ("dt", ctypes.c_double),
        ("cm_u", ctypes.c_double),
        ("cm_d", ctypes.c_double),
        ("ck_u", ctypes.c_double),
        ("ck_d", ctypes.c_double),
        ("stiff", ctypes.c_int),
        ("x_start", ctypes.c_double),
        ("speed", ctypes.c_double),
        ("wz", ctypes.c_int),
        ("eps_local", ctypes.c_double),
    ]


def _newmark_lib() -> ctypes.CDLL:
    lib = _library("newmark_pack")
    lib.newmark_run.restype = ctypes.c_double
    lib.newmark_run.argtypes = [
        ctypes.POINTER(_System),
        _P,
        _P,
        _P,
        _P,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_int,
    ]
    lib.ldlt_band_factor.restype = ctypes.c_int
    lib.ldlt_band_factor.argtypes = [ctypes.c_int, _P]
    return lib


def _ptr(a: np.ndarray, kind=_P):
    return a.ctypes.data_as(kind)


@dataclasses.dataclass
class PackSystem:
    """The shared tables of one design and mesh, and the C struct that points at them."""

    mesh: object
    design: object
    vd: object
    """assembly.VariantData used for the matrices (alpha, beta possibly overridden)."""
    A: object
    """Newmark matrix (scipy csr), fixed dofs as identity."""
    dt: float
    coeffs: dict
    """a0, a1, cm_u, cm_d, ck_u, ck_d."""
    arrays: dict
    """numpy arrays the struct points at (kept alive here)."""
    struct: _System

    @property
    def ndof(self) -> int:
        return self.mesh.ndof

    @property
    def stiff(self) -> bool:
        return bool(self.struct.stiff)


def build_system(
    design=None, elements: int = 30, dt: float = 1.25e-4, *, alpha: float | None = None, beta: float | None = None
) -> PackSystem:
    """Mesh, Newmark matrix, its band LDL^T factor and the element tables of `design`
    (default: the en50318-2002 preset), variant 0; alpha, beta override the Rayleigh damping."""

    d = with_own_droppers(design if design is not None else preset("en50318-2002"))
    mesh = build_mesh(d.catenary, elements)
    var = params.make_variants(d, len(mesh.dropper_nodes))
    vd = variant_data(d, var, 0)
    if alpha is not None or beta is not None:
        vd = dataclasses.replace(vd, alpha=vd.alpha if alpha is None else alpha, beta=vd.beta if beta is None else beta)
    A = step_matrix(
        mesh, asm.stiffness(mesh, vd), asm.mass(mesh, d.catenary, vd, lumped=False), asm.dropper_incidence(mesh), vd, dt
    )
    n = mesh.ndof
    band = np.ascontiguousarray(to_band(A, NB - 1))
    rc = _newmark_lib().ldlt_band_factor(n, _ptr(band))
    if rc != 0:
        raise np.linalg.LinAlgError(f"Newmark matrix not positive definite at row {-rc - 1}")
    fac = np.zeros((n + 5, NB))  # 5 zero rows: the backward window past the last row
    fac[:n] = band
    fac[:n, 0] = 1.0 / band[:, 0]

    h = mesh.h
    emass = np.zeros((mesh.nelem, 2, 6))
    estiff = np.zeros((mesh.nelem, 2, 4))
    for w in (0, 1):
        T, rho, EI = asm.element_wire(mesh, vd, w)
        c = rho * h / 420.0
        emass[:, w] = np.stack([156 * c, 22 * h * c, 54 * c, 13 * h * c, 4 * h**2 * c, 3 * h**2 * c], 1)
        b, g = EI / h**3, T / (30 * h)
        estiff[:, w] = np.stack(
            [12 * b + 36 * g, 6 * b * h + 3 * g * h, 4 * b * h**2 + 4 * g * h**2, 2 * b * h**2 - g * h**2], 1
        )
    ksa = np.zeros(n)
    ksa[dof(asm.interior_masts(mesh), CW)] = -laws.steady_arm_force(vd.k_sa, 1.0)
    freem = np.ones(n)
    freem[mesh.fixed_dofs] = 0.0
    arrays = dict(
        fac=fac,
        pm=np.ascontiguousarray(asm.point_masses(mesh, d.catenary, vd)),
        ksa=ksa,
        freem=freem,
        emass=emass,
        estiff=estiff,
        x=np.ascontiguousarray(mesh.x, float),
        drop_node=np.ascontiguousarray(mesh.dropper_nodes, dtype=np.int32),
    )

    a0, a1 = 4.0 / dt**2, 2.0 / dt
    # rhs = 4 a0 M u + 2 a1 C (2 u - d), C = alpha M + beta K (kernels/newmark/kernel.py)
    co = dict(
        a0=a0,
        a1=a1,
        cm_u=4 * (a0 + vd.alpha * a1),
        cm_d=-2 * vd.alpha * a1,
        ck_u=4 * vd.beta * a1,
        ck_d=-2 * vd.beta * a1,
    )
    s = _System(
        ndof=n,
        nnode=mesh.nnode,
        fac=_ptr(fac),
        pm=_ptr(arrays["pm"]),
        ksa=_ptr(ksa),
        freem=_ptr(freem),
        emass=_ptr(emass),
        estiff=_ptr(estiff),
        x=_ptr(arrays["x"]),
        drop_node=_ptr(arrays["drop_node"], _PI),
        ndrop=len(mesh.dropper_nodes),
        dt=dt,
        cm_u=co["cm_u"],
        cm_d=co["cm_d"],
        ck_u=co["ck_u"],
        ck_d=co["ck_d"],
        stiff=int(co["ck_u"] != 0.0 or co["ck_d"] != 0.0),
        x_start=float(mesh.x[0]) + CONTACT_START,
        speed=CONTACT_SPEED,
        wz=LOCAL_HALF_WIDTH,
        eps_local=LOCAL_EPS,
    )
    return PackSystem(mesh=mesh, design=d, vd=vd, A=A, dt=dt, coeffs=co, arrays=arrays, struct=s)


def run(
    ps: PackSystem,
    u: np.ndarray,
    d: np.ndarray,
    steps: int,
    *,
    local: bool = True,
    step0: int = 0,
    acc: np.ndarray | None = None,
) -> float:
    """Advance packs in place by `steps` steps; u (displacement) and d (its last increment) of
    shape (npack, ndof, lanes), C-ordered float64. acc (npack, lanes) collects the dropper
    elongation sums [m]. Returns seconds."""
    npack, ndof, lanes = u.shape
    if lanes not in LANES or ndof != ps.ndof:
        raise ValueError(f"state shape {u.shape}: lanes must be one of {LANES}, ndof {ps.ndof}")
    for x in (u, d):
        if x.shape != u.shape or x.dtype != np.float64 or not x.flags.c_contiguous:
            raise ValueError("u, d must be C-contiguous float64 of one shape")
    y = np.empty_like(u)
    if acc is None:
        acc = np.zeros((npack, lanes))
    t = _newmark_lib().newmark_run(
        ctypes.byref(ps.struct), _ptr(u), _ptr(d), _ptr(y), _ptr(acc), lanes, npack, steps, step0, int(local)
    )
    if t < 0:
        raise ValueError(f"newmark_run refused lanes={lanes}")
    return t


def _local_rows(ps: PackSystem, steps: int, step0: int = 0) -> tuple[list, list]:
    """Row ranges (r0, r1) of the local forward sweep and (rb, r1) of the backward sweep at each
    step (mirrors local_part)."""
    s, x, n = ps.struct, ps.arrays["x"], ps.ndof
    nelem = len(x) - 1
    ec, fwd, bwd = 0, [], []
    for k in range(steps):
        xp = s.x_start + s.speed * s.dt * (step0 + k + 1)
        while ec < nelem - 1 and x[ec + 1] <= xp:
            ec += 1
        wz = min(s.wz, WZ_MAX)
        r0, r1, rb = 4 * ec, min(n, 4 * ec + 4 * wz + 8), max(0, 4 * (ec - wz))
        fwd.append((r0, r1))
        bwd.append((rb, r1))
    return fwd, bwd


def counts(ps: PackSystem, lanes: int, steps: int, local: bool = True) -> dict:
    """Flops and bytes per variant-step, counted from the loops of newmark_pack.c (an FMA is 2
    flops; a negation is free). Averaged over the steps for the local part."""
    n, nnode = ps.ndof, ps.mesh.nnode
    nelem, ndrop = nnode - 1, len(ps.mesh.dropper_nodes)
    k = ps.stiff
    damped = k or ps.coeffs["cm_d"] != 0.0
    # pass 1, per dof: xm = cm_u u 1 (+ cm_d d 2 when damped); rhs = carry + pm xm 2; fixed
    # mask 1; forward row fm*rhs - 5 (L y) 10; with C_K: xk = ck_u u + ck_d d 3, + ksa xk 2
    p1 = n * (1 + (2 if damped else 0) + 2 + 1 + 10 + (5 if k else 0))
    # per element and wire: M_e x 4 rows x (4 mul + 3 add) = 28, two rhs adds 2;
    # with C_K: x0 - x2, x1 + x3 2, f1 3, m1 5, m2 5, four adds 4
    p1 += nelem * 2 * (30 + (19 if k else 0))
    # pass 2, per dof: y invD - 5 (L w) 11; d: (w - 4 u) + d 3; u + d 1
    p2 = n * 15
    flops = float(p1 + p2)
    # pass 1: read u (and d when damped), write y; pass 2: read y, u, d, write u, d
    state = (3 if damped else 2) * n + 5 * n
    factor = 8.0 * NB * n * 2 / lanes
    # shared tables: pm, freem (and ksa) per dof; element coefficients per element and wire
    tables = n * (2 + (1 if k else 0)) + nelem * 2 * (6 + (4 if k else 0))
    if local:
        fwd, bwd = _local_rows(ps, steps)
        lf = lb = 0.0
        fac_rows = 0.0
        for (r0, r1), (rb, _) in zip(fwd, bwd):
            # forward row i: min(5, i - r0) FMAs; backward row: 1 mul, min(5, r1-1-i) FMAs, u += eps w 2
            lf += sum(2 * min(5, i - r0) for i in range(r0, r1))
            lb += sum(1 + 2 * min(5, r1 - 1 - i) + 2 for i in range(rb, r1))
            fac_rows += (r1 - r0) + (r1 - rb)
        m = len(fwd)
        # contact position 3 and Hermite load 18 per pack; droppers: w_mw - w_cw, sum 2 each
        flops += (lf + lb) / m + 21.0 / lanes + 2 * ndrop
        # u read and written over the backward rows; 2 reads per dropper; the accumulator
        state += 2 * sum(r1 - rb for (rb, r1) in bwd) / m + 2 * ndrop + 2
        tables += fac_rows / m * NB + ndrop / 2  # factor rows of the local sweeps; dropper nodes (int32)
    return dict(flops=flops, bytes=8.0 * state + factor, bytes_tables=8.0 * tables / lanes)


BANDWIDTH_SETS = {"L2": 512 * 1024, "L3": 8 * 1024**2, "memory": 512 * 1024**2}
"""Working sets of the triad [bytes]: inside a 1 MiB L2, inside a 16-32 MiB L3, far beyond."""


@functools.cache
def bandwidth_gbs() -> dict[str, float]:
    """One core's triad bandwidth [GB/s] for each working set of BANDWIDTH_SETS (csrc/bandwidth.c,
    best of several sweeps after a warm-up)."""
    lib = _library("bandwidth")
    lib.triad_gbs.restype = ctypes.c_double
    lib.triad_gbs.argtypes = [_P, _P, _P, ctypes.c_long, ctypes.c_int]
    out = {}
    for level, size in BANDWIDTH_SETS.items():
        n = size // 24
        a, b, c = np.zeros(n), np.ones(n), np.full(n, 0.5)
        reps = max(3, int(4e9 // size))  # about 4 GB moved at each level
        lib.triad_gbs(_ptr(a), _ptr(b), _ptr(c), n, 1)
        out[level] = lib.triad_gbs(_ptr(a), _ptr(b), _ptr(c), n, min(reps, 2000))
    return out


@functools.cache
def fma_peak_gflops(iters: int = 10_000_000) -> float:
    """Measured fp64 FMA throughput of one core [GFLOP/s], best of 3 after a warm-up."""
    lib = _library("fma_peak")
    lib.fma_peak_gflops.restype = ctypes.c_double
    lib.fma_peak_gflops.argtypes = [ctypes.c_long, _P]
    sink = ctypes.c_double()
    lib.fma_peak_gflops(iters // 10, ctypes.byref(sink))
    return max(lib.fma_peak_gflops(iters, ctypes.byref(sink)) for _ in range(3))


@functools.cache
def fma_peak_isa() -> dict:
    """What the peak measurement was built for (-march=native): the instruction set, the vector
    width [doubles] and the number of independent chains."""
    lib = _library("fma_peak")
    lib.fma_peak_isa.restype = ctypes.c_char_p
    return {"isa": lib.fma_peak_isa().decode(), "width": lib.fma_peak_width(), "chains": lib.fma_peak_chains()}


def share_of_peak(gflops: float, peak: float) -> float | None:
    """gflops / peak, or None when that is above 1: then the peak measurement failed (a
    kernel cannot run faster than the processor's peak)."""
    share = gflops / peak
    return share if share <= 1.0 else None


def random_state(ps: PackSystem, lanes: int, npack: int = 1, seed: int = 0):
    """Small random (u [m or rad], d, its increment in a step) of shape (npack, ndof, lanes),
    zero on fixed dofs."""
    rng = np.random.default_rng(seed)
    shape = (npack, ps.ndof, lanes)
    out = [scale * rng.standard_normal(shape) for scale in (1e-3, 1e-6)]
    for x in out:
        x[:, ps.mesh.fixed_dofs, :] = 0.0
    return out


def measure(
    design=None, elements: int = 30, dt: float = 1.25e-4, lanes: int = 8, steps: int = 200, packs: int = 1
) -> dict | None:
    """Time `steps` steps of `packs` packs of `lanes` variants on one core (best of 3 after a
    warm-up) and relate it to the measured FMA peak. None (with a warning) without gcc."""
    reason = unavailable()
    if reason is not None:
        warnings.warn(f"C ceiling unavailable: {reason}", RuntimeWarning, stacklevel=2)
        return None
    ps = build_system(design, elements, dt)
    u, d = random_state(ps, lanes, packs)
    run(ps, u, d, steps)  # warm-up (caches, page faults)
    best = math.inf
    for _ in range(3):
        u, d = random_state(ps, lanes, packs)
        best = min(best, run(ps, u, d, steps))
    nvs = steps * packs * lanes
    ns = best / nvs * 1e9
    c = counts(ps, lanes, steps)
    peak = fma_peak_gflops()
    gflops = c["flops"] / ns
    return dict(
        ns_per_variant_step=ns,
        variant_steps_per_s=1e9 / ns,
        flops_per_variant_step=c["flops"],
        bytes_per_variant_step=c["bytes"],
        bytes_shared_tables_per_variant_step=c["bytes_tables"],
        achieved_gflops=gflops,
        achieved_gb_per_s=c["bytes"] / ns,
        fma_peak_gflops=peak,
        fma_peak_build=fma_peak_isa(),
        share_of_peak=share_of_peak(gflops, peak),
        lanes=lanes,
        packs=packs,
        steps=steps,
        ndof=ps.ndof,
        elements=elements,
        dt=dt,
        stiffness_damping=ps.stiff,
        compiler=compiler(),
        flags=" ".join(FLAGS),
    )
