"""The reader of TOML tables (warpcat.design.toml_table): unknown keys with the closest allowed
name, a value's type before its range (a boolean or a string is never a number), ranges with
their units; design files read through it; every shipped file of sweeps/ parses."""

import math
import tomllib
from pathlib import Path

import pytest

from warpcat.campaigns import files as cf
from warpcat.design import toml_table as tt
from warpcat.design.io import base_design, design_from_dict, design_to_toml, load_design
from warpcat.design.presets import preset
from warpcat.errors import DesignError
from warpcat.optimise import spec as ospec

ROOT = Path(__file__).resolve().parents[2]


def refused(f) -> DesignError:
    with pytest.raises(DesignError) as e:
        f()
    return e.value


def test_unknown_key_names_the_closest_allowed_key_and_the_list():
    e = refused(lambda: tt.Table({"step_m": 1.0}, "gradient", ("kind", "step_mm", "step_pct")))
    assert e.field == "gradient.step_m"
    assert "did you mean 'step_mm'?" in e.allowed
    assert "['kind', 'step_mm', 'step_pct']" in e.allowed
    top = refused(lambda: tt.refuse_unknown({"speed": {}}, ("speeds", "bounds"), ""))
    assert top.field == "speed" and "did you mean 'speeds'?" in top.allowed


def test_retired_key_says_what_to_do():
    e = refused(lambda: tt.refuse_unknown({"old": 1}, ("new",), "run", {"run.old": "renamed run.new"}))
    assert (e.field, e.allowed) == ("run.old", "renamed run.new")


@pytest.mark.parametrize(
    "value, words",
    [
        (True, "true is a boolean; must be a number [mm]"),
        (False, "false is a boolean; must be a number [mm]"),
        ("20", '"20" is a string; must be a number [mm]'),
        ([1.0], "[1.0] is a list; must be a number [mm]"),
        ({"a": 1}, "is a table; must be a number [mm]"),
    ],
)
def test_a_number_is_never_a_boolean_nor_a_string(value, words):
    e = refused(lambda: tt.number("bounds.dropper_mm", value, "mm", above=0, at_most=200))
    assert e.field == "bounds.dropper_mm" and e.allowed == words


def test_number_ranges_in_the_checks_words_with_units():
    assert tt.number("x", 20, "mm", above=0, at_most=200) == 20.0 and isinstance(tt.number("x", 20), float)
    cases = [
        (dict(above=0, at_most=200), 0.0, "must be a finite number in (0, 200] mm"),
        (dict(above=0), -1.0, "must be a finite number > 0 mm"),
        (dict(at_least=0), -1.0, "must be a finite number >= 0 mm"),
        (dict(at_least=0, below=1), 1.0, "must be a finite number in [0, 1) mm"),
        ({}, math.nan, "must be a finite number mm"),
    ]
    for bounds, value, words in cases:
        assert refused(lambda b=bounds, v=value: tt.number("x", v, "mm", **b)).allowed == words
    assert math.isinf(tt.number("x", math.inf, finite=False))  # the design's own check decides


def test_integer_boolean_and_string_types():
    assert refused(lambda: tt.integer("n", True, 1, 10)).allowed == "true is a boolean; must be an integer"
    assert refused(lambda: tt.integer("n", 2.5, 1, 10)).allowed == "2.5 is a number; must be an integer"
    assert refused(lambda: tt.integer("n", "3", 1, 10)).allowed == '"3" is a string; must be an integer'
    assert refused(lambda: tt.integer("n", 11, 1, 10)).allowed == "must be an integer 1..10"
    assert refused(lambda: tt.integer("n", 0, 1)).allowed == "must be an integer >= 1"
    assert refused(lambda: tt.boolean("b", "yes")).allowed == '"yes" is a string; must be true or false'
    assert refused(lambda: tt.boolean("b", 1)).allowed == "1 is an integer; must be true or false"
    assert refused(lambda: tt.string("s", 3)).allowed == "3 is an integer; must be a string"
    assert "must be one of ('a', 'b')" == refused(lambda: tt.string("s", "c", ("a", "b"))).allowed


def test_table_getters_take_the_default_and_name_the_dotted_field():
    t = tt.Table({"n": 3, "x": 1}, "robust", ("n", "x", "flag", "kind"))
    assert t.integer("n", 0, 0, 10) == 3 and t.number("x", 2.0) == 1.0
    assert t.boolean("flag", True) is True and t.string("kind", "mean") == "mean"
    assert refused(lambda: t.boolean("n", False)).field == "robust.n"
    assert refused(lambda: tt.Table([1], "robust", ("n",))).allowed == "must be a TOML table"


def _design() -> dict:
    return tomllib.loads(design_to_toml(preset("en50318-2002")))


def test_design_file_string_and_boolean_are_type_messages():
    d = _design()
    d["run"]["speed_kmh"] = "20"
    e = refused(lambda: design_from_dict(d))
    assert (e.field, e.allowed) == ("run.speed_kmh", '"20" is a string; must be a number')
    d = _design()
    d["catenary"]["contact_wire"]["tension"] = True
    e = refused(lambda: design_from_dict(d))
    assert (e.field, e.allowed) == ("catenary.contact_wire.tension", "true is a boolean; must be a number")
    d = _design()
    d["catenary"]["n_spans"] = True  # was taken as 1 span's range check
    e = refused(lambda: design_from_dict(d))
    assert (e.field, e.allowed) == ("catenary.n_spans", "true is a boolean; must be an integer")
    d = _design()
    d["catenary"]["contact_wire"]["tensoin"] = 1.0
    e = refused(lambda: design_from_dict(d))
    assert e.field == "catenary.contact_wire.tensoin" and "did you mean 'tension'?" in e.allowed


def test_base_design_file_read_and_checked_where_it_is_named(tmp_path):
    (tmp_path / "bad.toml").write_text("[catenary\n")
    e = refused(lambda: base_design("bad.toml", "campaign.design", tmp_path))
    assert e.field == "campaign.design" and "is not valid TOML" in e.allowed
    e = refused(lambda: base_design("none.toml", "optimise.design", tmp_path))
    assert e.field == "optimise.design" and "not found" in e.allowed


def test_every_shipped_file_of_sweeps_parses():
    """Each sweeps/*.toml through its own parser: an optimisation file (with the campaign it
    names), a campaign file, or a design file."""
    files = sorted((ROOT / "sweeps").glob("*.toml"))
    assert len(files) >= 5
    kinds = set()
    for f in files:
        data = tomllib.loads(f.read_text())
        if "optimise" in data:
            ospec.load(f)
            kinds.add("optimise")
        elif "campaign" in data:
            cf.load(f)
            kinds.add("campaign")
        else:
            load_design(f)
            kinds.add("design")
    assert kinds == {"optimise", "campaign", "design"}
