"""Design description: presets, TOML round trip and bad-input messages."""

import copy
import tomllib

import pytest

from warpcat.cli import main
from warpcat.design.io import design_from_dict, design_to_toml, load_design
from warpcat.design.presets import ASSUMED, preset
from warpcat.design.variants import make_variants
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import scheme
from warpcat.errors import DesignError


def test_preset_round_trips_through_toml(tmp_path):
    d = preset("en50318-2002")
    text = design_to_toml(d, ASSUMED)
    assert design_from_dict(tomllib.loads(text)) == d
    f = tmp_path / "d.toml"
    f.write_text(text)
    assert load_design(f) == d


def test_assumed_values_are_marked():
    text = design_to_toml(preset("en50318-2002"), ASSUMED)
    for path in ASSUMED:
        key = path.rsplit(".", 1)[1]
        line = next(l for l in text.splitlines() if l.startswith(key + " ="))
        assert "assumed" in line, line


def test_design_show_prints_toml(capsys):
    assert main(["design", "show", "en50318-2002"]) == 0
    out = capsys.readouterr().out
    d = design_from_dict(tomllib.loads(out))
    assert d.catenary.contact_wire.tension == 20000.0
    assert "assumed" in out


def _data():
    return tomllib.loads(design_to_toml(preset("en50318-2002")))


@pytest.mark.parametrize(
    "edit, field, words",
    [
        (lambda d: d["catenary"]["contact_wire"].update(tension=-5.0), "catenary.contact_wire.tension", "> 0 N"),
        (
            lambda d: d["catenary"]["droppers"].update(positions=[5.0, 70.0]),
            "catenary.droppers.positions[1]",
            "inside the span",
        ),
        (lambda d: d["pantograph"]["stages"][0].update(mass=0.0), "pantograph.stages[0].mass", "> 0 kg"),
        (lambda d: d["run"].update(speed_kmh=450.0), "run.speed_kmh", "wave speed 438.2 km/h"),
        (lambda d: d["catenary"].update(colour="red"), "catenary.colour", "unknown key"),
        (lambda d: d["run"].update(tolerance=1e-10), "run.tolerance", "renamed run.displacement_tolerance"),
        (lambda d: d["run"].update(rotation_tolerance=1e-9), "run.rotation_tolerance", "removed"),
    ],
)
def test_bad_input_names_field_value_and_range(edit, field, words):
    data = _data()
    edit(data)
    with pytest.raises(DesignError) as e:
        design_from_dict(data)
    msg = str(e.value)
    assert e.value.field == field
    assert field in msg and words in msg


def test_bad_design_file_gives_clear_cli_error(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(design_to_toml(preset("en50318-2002")).replace("tension = 20000.0", "tension = -1.0"))
    assert main(["run", "--design", str(f), "--json"]) == 2
    err = capsys.readouterr().err
    assert "catenary.contact_wire.tension = -1.0" in err


def test_bad_variant_is_flagged_not_fatal():
    d = preset("en50318-2002")
    v = make_variants(d, 90, {"cw_tension": [20000.0, -3.0, 18000.0]})
    assert v.nvariant == 3
    assert list(v.invalid) == [1]
    assert "variants.cw_tension[1] = -3.0" in v.invalid[1]


def test_unknown_variant_parameter_is_refused():
    with pytest.raises(DesignError, match="variants.colour"):
        make_variants(preset("en50318-2002"), 90, {"colour": [1.0]})


def test_speed_limit_uses_variant_tension():
    d = copy.deepcopy(preset("en50318-2002"))
    v = make_variants(d, 90, {"cw_tension": [20000.0, 5000.0], "speed_kmh": [250.0, 250.0]})
    assert list(v.invalid) == [1] and "wave speed" in v.invalid[1]


def test_unknown_integrator_names_the_field_and_the_choices():
    data = _data()
    data["run"]["integrator"] = "rk4"
    design = design_from_dict(data)  # the names belong to warpcat.dynamics.integrators
    with pytest.raises(DesignError) as e:
        scheme(design.run.integrator)
    assert e.value.field == "run.integrator" and "one of ('newmark', 'explicit')" in str(e.value)
    with pytest.raises(DesignError) as e:
        run_batch(design)
    assert e.value.field == "run.integrator"
