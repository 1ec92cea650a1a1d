"""Spans that differ: the list form of a line, its layout, and what follows it."""

import copy
import json
import tomllib

import numpy as np
import pytest

from warpcat.cli.main import main
from warpcat.design.io import design_from_dict, design_to_toml
from warpcat.design.presets import preset
from warpcat.design.spans import SpanType, as_list
from warpcat.design.variants import make_variants, variant_data
from warpcat.errors import DesignError
from warpcat.fem.mesh import CW, build_mesh, dof
from warpcat.statics.formfind import analytic_lengths
from warpcat.statics.linear import static_state

FAST = ["--elements", "4", "--dt", "1e-3"]
SHORT = SpanType(name="short", length=45.0, dropper_positions=[4.5, 12.0, 22.5, 33.0, 40.5], presag=0.03)


def mixed():
    """The reference line with spans 3 and 8 shorter, with their own droppers and pre-sag."""
    d = preset("en50318-2002")
    as_list(d.catenary)
    d.catenary.span_types.append(copy.deepcopy(SHORT))
    d.catenary.spans[2] = d.catenary.spans[7] = "short"
    return d.validate()


def test_design_show_spans_runs_bitwise_as_the_shorthand(tmp_path, capsys):
    assert main(["design", "show", "en50318-2002", "--spans"]) == 0
    text = capsys.readouterr().out
    data = tomllib.loads(text)
    assert "n_spans" not in data["catenary"] and len(data["catenary"]["spans"]) == 10
    assert "assumed" in next(line for line in text.splitlines() if line.startswith("length = 60.0"))
    f = tmp_path / "spans.toml"
    f.write_text(text)
    runs = []
    for source in (["--preset", "en50318-2002"], ["--design", str(f)]):
        assert main(["run", "--json"] + source + FAST) == 0
        out = json.loads(capsys.readouterr().out)
        out.pop("design")
        runs.append(out)
    assert runs[0] == runs[1]  # every figure and the spectrum, to the last bit
    assert runs[0]["std_N"] > 0


def test_the_layout_of_spans_that_differ():
    lay = mixed().catenary.layout()
    assert lay.n_spans == 10 and lay.names[2] == lay.names[7] == "short"
    expect = np.concatenate([[0.0], np.cumsum([45.0 if k in (2, 7) else 60.0 for k in range(10)])])
    np.testing.assert_array_equal(lay.masts, expect)
    assert lay.n_droppers == 8 * 9 + 2 * 5
    assert lay.dropper_x[18] == 120.0 + 4.5 and lay.dropper_span[18] == 2


def test_mesh_statics_and_analysis_follow_the_spans():
    d = mixed()
    lay = d.catenary.layout()
    mesh = build_mesh(d.catenary, 6)
    np.testing.assert_allclose(mesh.x[mesh.mast_nodes], lay.masts, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mesh.x[mesh.dropper_nodes], lay.dropper_x, rtol=0, atol=1e-12)
    # the longest interval of the line, 10.5 m in the short spans, has 6 elements; the 60 m
    # spans' 6.5 m intervals round(6 * 6.5 / 10.5) = 4
    dn = mesh.dropper_nodes
    assert dn[20] - dn[19] == 6 and dn[4] - dn[3] == 4
    # the contact wire hangs on each span's own pre-sag parabola at its droppers
    vd = variant_data(d, make_variants(d, lay.n_droppers), 0)
    st = static_state(mesh, d.catenary, vd, d.run.span_range(d.catenary)[0])
    cw = st.y1[dof(mesh.dropper_nodes, CW)]
    short = lay.dropper_span == 2
    s = (np.array(SHORT.dropper_positions) - 4.5) / 36.0
    np.testing.assert_allclose(cw[short], -0.03 * 4 * s * (1 - s), rtol=0, atol=1e-9)
    np.testing.assert_allclose(cw[lay.dropper_span == 3], 0.0, atol=1e-9)  # a level 60 m span
    # the default run and analysis section: masts 4 and 6, the middles of the end spans
    assert d.run.analysis_range(d.catenary) == (float(lay.masts[4]), float(lay.masts[6]))
    assert d.run.span_range(d.catenary) == (30.0, lay.length - 30.0)


def test_analytic_dropper_lengths_of_the_list_equal_the_shorthand():
    a = preset("en50318-2002")
    b = copy.deepcopy(a)
    as_list(b.catenary)
    for d in (a, b):
        d.catenary.set_presag(0.05)
    vd = variant_data(a, make_variants(a, 90), 0)
    ra, rb = analytic_lengths(a, vd), analytic_lengths(b, vd)
    for name in ("x", "cw", "force", "mw", "cw_mast"):
        np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name))


def test_a_mixed_line_round_trips_and_runs(capsys, tmp_path):
    d = mixed()
    f = tmp_path / "mixed.toml"
    f.write_text(design_to_toml(d))
    assert design_from_dict(tomllib.loads(f.read_text())) == d
    assert main(["run", "--json", "--design", str(f)] + FAST) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and 60 < out["mean_N"] < 180
    # the analysis section (spans 5 and 6) holds 60 m spans: span passing at v / 60 m
    assert out["spectrum"]["span_passing_hz"] == pytest.approx(250 / 3.6 / 60.0)


def _raw():
    d = mixed()
    return tomllib.loads(design_to_toml(d))


@pytest.mark.parametrize(
    "edit, field, words",
    [
        (lambda c: c["spans"].__setitem__(4, "long"), "catenary.spans[4]", "names no span type"),
        (lambda c: c.__setitem__("n_spans", 10), "catenary.n_spans", "not both"),
        (lambda c: c["droppers"].__setitem__("positions", [5.0]), "catenary.droppers.positions", "not both"),
        (lambda c: c["span_types"][1].__setitem__("name", "standard"), "catenary.span_types[1].name", "earlier"),
        (
            lambda c: c["span_types"][1].__setitem__("dropper_positions", [4.5, 46.0]),
            "catenary.span_types[1].dropper_positions[1]",
            "inside the span",
        ),
        (lambda c: c["span_types"][1].__setitem__("presag", 2.0), "catenary.span_types[1].presag", "encumbrance"),
        (lambda c: c.__setitem__("spans", []), "catenary.spans", "1 to 1000"),
        (lambda c: c.pop("spans"), "catenary.n_spans", "is required"),
    ],
)
def test_bad_span_lists_are_refused_by_field(edit, field, words):
    data = _raw()
    edit(data["catenary"])
    with pytest.raises(DesignError) as e:
        design_from_dict(data)
    assert e.value.field == field and words in str(e.value)


def test_campaign_paths_reach_span_types(tmp_path):
    from warpcat.campaigns.files import load

    design = tmp_path / "mixed.toml"
    design.write_text(design_to_toml(mixed()))
    camp = tmp_path / "c.toml"
    camp.write_text(
        f'[campaign]\nname = "spans"\ndesign = "{design}"\n'
        '[[grid]]\npath = "catenary.span_types[1].length"\nvalues = [42.0, 48.0]\n'
        '[[grid]]\npath = "catenary.span_types[1].dropper_positions[2]"\nvalues = [21.0, 24.0]\n'
    )
    c = load(camp)
    assert c.nvariant == 4
    # a spans entry swapping a type with other droppers, beside per-dropper draws: refused
    camp.write_text(
        f'[campaign]\nname = "spans"\ndesign = "{design}"\nsamples = 2\nseed = 1\n'
        '[[grid]]\npath = "catenary.spans[4]"\nvalues = ["standard", "short"]\n'
        '[[vary]]\npath = "catenary.droppers.length_error"\ndistribution = "normal"\nstd = 0.005\n'
        'per = "dropper"\n'
    )
    with pytest.raises(DesignError) as e:
        load(camp)
    assert e.value.field == "grid[0].values[1]" and "fixed number of droppers" in str(e.value)
