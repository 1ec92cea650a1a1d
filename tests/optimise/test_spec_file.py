"""The optimisation file's checks: values refused by type before range, ranges with their units,
the pre-sag bounds told in what must hold, and the robustness campaign read and checked when the
file is parsed (nothing run, nothing written)."""

import json
from pathlib import Path

import pytest

from warpcat.cli import main
from warpcat.design.io import design_to_toml
from warpcat.design.presets import preset
from warpcat.errors import DesignError
from warpcat.optimise import spec as ospec

ROOT = Path(__file__).resolve().parents[2]


def small(**over) -> dict:
    data = {
        "optimise": {"name": "t", "design": "en50318-2002", "max_iterations": 2},
        "speeds": {"kmh": [250.0]},
        "variables": {"droppers": "position", "symmetric": True, "presag": True},
        "run": {"elements": 2, "dt": 1e-3},
        "robustness": {"samples": 2},
    }
    for k, v in over.items():
        data[k] = {**data.get(k, {}), **v}
    return data


def toml_text(data: dict) -> str:
    return "\n".join(
        f"[{t}]\n" + "\n".join(f"{k} = {json.dumps(v)}" for k, v in tab.items()) for t, tab in data.items()
    )


def refused(data: dict, folder=".") -> DesignError:
    with pytest.raises(DesignError) as e:
        ospec.parse(data, folder)
    return e.value


@pytest.mark.parametrize(
    "over, field, words",
    [
        ({"bounds": {"presag_mm": [False, True]}}, "bounds.presag_mm[0]", "false is a boolean; must be a number [mm]"),
        ({"speeds": {"kmh": ["20"]}}, "speeds.kmh[0]", '"20" is a string; must be a number [km/h]'),
        ({"speeds": {"kmh": "250"}}, "speeds.kmh[0]", '"250" is a string; must be a number [km/h]'),
        ({"bounds": {"tension_pct": "5"}}, "bounds.tension_pct", '"5" is a string; must be a number [%]'),
        ({"bounds": {"dropper_mm": True}}, "bounds.dropper_mm", "true is a boolean; must be a number [mm]"),
        ({"optimise": {"max_iterations": 2.5}}, "optimise.max_iterations", "2.5 is a number; must be an integer"),
        ({"variables": {"presag": "yes"}}, "variables.presag", '"yes" is a string; must be true or false'),
        ({"robust": {"draws": True}}, "robust.draws", "true is a boolean; must be an integer"),
    ],
)
def test_values_are_refused_by_type(over, field, words):
    e = refused(small(**over))
    assert (e.field, e.allowed) == (field, words)


@pytest.mark.parametrize(
    "over, field, words",
    [
        ({"bounds": {"dropper_mm": 0.0}}, "bounds.dropper_mm", "must be a finite number in (0, 200] mm"),
        ({"speeds": {"kmh": [600.0]}}, "speeds.kmh[0]", "must be a finite number in (0, 500] km/h"),
        ({"bounds": {"presag_mm": [0.0, 2000.0]}}, "bounds.presag_mm[1]", "must be a finite number in [0, 1000] mm"),
        ({"constraints": {"min_dropper_force": -1.0}}, "constraints.min_dropper_force", ">= 0 N"),
        ({"run": {"dt": 0.1}}, "run.dt", "must be a finite number in (0, 0.01] s"),
        ({"run": {"lanes": 3}}, "run.lanes", "must be one of (1, 2, 4, 8, 16)"),
        ({"robust": {"seed": -1}}, "robust.seed", "must be an integer >= 0"),
        ({"gradient": {"step_m": 1.0}}, "gradient.step_m", "did you mean 'step_mm'?"),
    ],
)
def test_ranges_and_keys_are_told_with_units_and_names(over, field, words):
    e = refused(small(**over))
    assert e.field == field and words in e.allowed, str(e)


def test_presag_bounds_that_miss_the_nominal_presag_say_what_must_hold():
    """The reference line has no pre-sag (0 mm in every span): a lower bound above it is refused
    when the file is read, in words that say the bound must reach down to 0 mm."""
    e = refused(small(bounds={"presag_mm": [10.0, 150.0]}))
    assert e.field == "bounds.presag_mm"
    assert "–" not in e.allowed
    assert e.allowed.startswith("must hold the design's nominal pre-sag (0 mm in every span): low <= 0 mm")
    ospec.parse(small(bounds={"presag_mm": [10.0, 150.0]}, variables={"presag": False}))  # no pre-sag variable


MC = """[campaign]
name = "mc"
design = "en50318-2002"
samples = 4
seed = 1
{head}
[run]
speed_kmh = 250.0
{rest}
"""
LENGTHS = """[[vary]]
path = "catenary.droppers.length_error"
per = "dropper"
distribution = "normal"
mean = 0.0
std = 0.005
"""
GRID = '[[grid]]\npath = "catenary.contact_wire.tension"\nvalues = [18e3, 2e4]\n'


@pytest.mark.parametrize(
    "name, text, words",
    [
        ("none.toml", None, "must be a campaign file ("),
        ("bad.toml", MC.format(head="colour = 1", rest=LENGTHS), "is not a valid campaign file: campaign.colour"),
        (
            "grid.toml",
            MC.format(head="", rest=LENGTHS + GRID),
            "has a grid (grid[0] (catenary.contact_wire.tension)): must be a Monte Carlo study without a grid",
        ),
        (
            "nodraws.toml",
            '[campaign]\nname = "one"\ndesign = "en50318-2002"\n',
            "draws nothing: must be a Monte Carlo study",
        ),
        (
            "tension.toml",
            MC.format(head="", rest='[set]\n"catenary.contact_wire.tension" = 22000.0\n' + LENGTHS),
            "its design has catenary.contact_wire.tension = 22000.0, the optimisation's 20000.0",
        ),
        (
            "spans.toml",
            MC.format(head="", rest='[set]\n"catenary.n_spans" = 12\n' + LENGTHS),
            "its design has catenary.n_spans = 12, the optimisation's 10",
        ),
        (
            "line.toml",
            MC.format(head="", rest=LENGTHS).replace('design = "en50318-2002"', 'design = "line-55m"'),
            "must study the optimised design's line",
        ),
        (
            "mesh.toml",
            MC.format(
                head="",
                rest='[[vary]]\npath = "catenary.span_length"\napply = "relative"\n'
                'distribution = "uniform"\nlow = -0.01\nhigh = 0.01\n',
            ),
            "draws catenary.span_length (vary[0]), which changes the mesh or the matrices",
        ),
    ],
)
def test_robustness_campaign_is_checked_when_the_file_is_read(tmp_path, capsys, name, text, words):
    """Each rule refused by the parser, naming robustness.campaign; `warpcat optimise` stops
    before it runs or writes anything."""
    if text is not None:
        (tmp_path / name).write_text(text)
    data = small(robustness={"samples": 2, "campaign": name})
    e = refused(data, tmp_path)
    assert e.field == "robustness.campaign" and e.value == name
    assert words in e.allowed, e.allowed
    f = tmp_path / "opt.toml"
    f.write_text(toml_text(data))
    out = tmp_path / "out"
    assert main(["optimise", str(f), "--out", str(out), "--quiet", "--no-rrd"]) == 2
    assert "robustness.campaign" in capsys.readouterr().err
    assert not out.exists()


def test_a_shipped_robustness_campaign_passes_the_checks():
    spec = ospec.parse(small(robustness={"samples": 2, "campaign": "sweeps/dropper_tolerance_mc.toml"}), ROOT)
    camp = ospec.robustness_campaign(spec.robustness.campaign, spec.design)
    assert camp.name == "dropper_tolerance_mc" and camp.grid_points == 1 and camp.vary


def test_a_design_file_with_an_unknown_integrator_is_refused_at_parse_time(tmp_path):
    text = design_to_toml(preset("en50318-2002")).replace('integrator = "newmark"', 'integrator = "rk4"')
    assert 'integrator = "rk4"' in text
    (tmp_path / "d.toml").write_text(text)
    e = refused(small(optimise={"design": "d.toml"}), tmp_path)
    assert e.field == "optimise.design: run.integrator" and "one of ('newmark', 'explicit')" in e.allowed
