"""Fixtures shared by the test stages (tests/<stage>/ follows warpcat/<stage>/)."""

import sys
from pathlib import Path

import pytest

from warpcat.design.presets import preset

# the campaign helpers (tests/campaigns/test_sweep.py: write, table, ...) are imported by the
# rerun tests too, so that folder is importable however the tests are selected
sys.path.insert(0, str(Path(__file__).parent / "campaigns"))


@pytest.fixture(scope="module")
def design():
    """The EN 50318:2002 reference design (docs/model.md §3), one copy per test module: a test
    that changes it works on copy.deepcopy(design)."""
    return preset("en50318-2002")
