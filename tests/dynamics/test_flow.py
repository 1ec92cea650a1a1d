"""The data flow of run_batch: a design goes down the floors, handed on whole, and comes back
to a module it has left only a few times (docs/architecture.md)."""

import sys

import pytest

from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import NAMES

MOST_RETURNS = 15
"""Most returns of the design to a module it had left along run_batch."""


def walk(design, fn):
    """Modules of the calls, in order, that receive `design` or an object holding it (an
    argument whose attributes include it: a Prepared, a plan's owner) while fn() runs."""

    def holds(x):
        if x is design:
            return True
        try:
            return not isinstance(x, type) and any(a is design for a in vars(x).values())
        except TypeError:
            return False

    modules = []

    def profile(frame, event, arg):
        if event != "call" or not frame.f_globals.get("__name__", "").startswith("warpcat"):
            return
        code = frame.f_code
        args = code.co_varnames[: code.co_argcount + code.co_kwonlyargcount]
        if any(holds(frame.f_locals.get(a)) for a in args):
            modules.append(frame.f_globals["__name__"])

    sys.setprofile(profile)
    try:
        fn()
    finally:
        sys.setprofile(None)
    return modules


def returns(modules: list[str]) -> int:
    """How often the sequence enters a module it had left before."""
    seen, count = set(), 0
    for i, m in enumerate(modules):
        if i and modules[i - 1] == m:
            continue
        count += m in seen
        seen.add(m)
    return count


def test_returns_counts_reentries():
    assert returns(["a", "b", "b", "c", "a", "b"]) == 2
    assert returns(["a", "a", "b"]) == 0


@pytest.mark.parametrize("integrator", NAMES)
def test_design_walks_down_the_floors(integrator):
    design = preset("en50318-2002")
    mods = walk(design, lambda: run_batch(design, {"speed_kmh": [250.0, 300.0]}, integrator=integrator, max_steps=4))
    assert mods[0] == "warpcat.dynamics.batch" and mods[-1] == "warpcat.dynamics.result"
    assert returns(mods) <= MOST_RETURNS, mods
