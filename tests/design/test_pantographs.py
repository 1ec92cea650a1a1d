"""The library of pantograph models: by name in a design file and on the command line, the
reference model unchanged, and the three-stage model through the kernels against the float64
reference."""

import copy
import json

import numpy as np
import pytest

from warpcat.cli.main import main
from warpcat.design.io import design_from_dict, design_to_toml, load_design
from warpcat.design.pantographs import MODELS, pantograph
from warpcat.design.presets import preset
from warpcat.errors import DesignError


def test_the_reference_line_uses_the_two_stage_model():
    p = preset("en50318-2002").pantograph
    assert [(s.mass, s.stiffness, s.damping) for s in p.stages] == [(7.2, 4200.0, 10.0), (15.0, 50.0, 90.0)]
    assert p.uplift_force == 120.0 and p.contact_stiffness == 5.0e4
    assert not MODELS["two-stage-en50318"].assumed and MODELS["three-stage-benchmark"].assumed


def test_a_design_file_names_a_model(tmp_path):
    import tomllib

    data = tomllib.loads(design_to_toml(preset("en50318-2002")))
    data["pantograph"] = {"model": "three-stage-benchmark", "contact_stiffness": 5.0e4}
    d = design_from_dict(copy.deepcopy(data))
    assert d.pantograph == pantograph("three-stage-benchmark", 5.0e4)
    assert [s.mass for s in d.pantograph.stages] == [7.5, 9.0, 6.0] and d.pantograph.uplift_force == 120.0
    data["pantograph"]["uplift_force"] = 100.0  # given beside the model: it wins
    assert design_from_dict(copy.deepcopy(data)).pantograph.uplift_force == 100.0
    data["pantograph"]["stages"] = []
    with pytest.raises(DesignError, match="pantograph.stages.*model or stages"):
        design_from_dict(copy.deepcopy(data))
    data["pantograph"] = {"model": "pogo", "contact_stiffness": 5.0e4}
    with pytest.raises(DesignError, match="pantograph.model = 'pogo'.*three-stage-benchmark"):
        design_from_dict(data)
    f = tmp_path / "d.toml"
    f.write_text(design_to_toml(d))  # written out as stages, read back the same
    assert load_design(f).pantograph == d.pantograph


def test_the_three_stage_model_in_the_kernels_matches_the_float64_reference():
    from warpcat.dynamics.batch import run_batch
    from warpcat.reference.scipy_newmark import reference_run

    design = preset("en50318-2002")
    design.pantograph = pantograph("three-stage-benchmark", design.pantograph.contact_stiffness)
    steps, dt = 2000, 2.5e-4
    w = run_batch(design, {"speed_kmh": [250.0]}, integrator="newmark", elements=15, dt=dt, max_steps=steps)
    r = reference_run(design, speed_kmh=250.0, elements=15, dt=dt, max_steps=steps)
    n = r.nrec(0)
    assert w.nrec(0) == n and w.ok(0) and r.ok(0) and w.panto.shape[2] == 3
    measured = 2.1e-11  # the contact-force record's largest difference, relative, when this test was written
    assert np.max(np.abs(w.fc[0, :n] - r.fc[0, :n])) < 3 * measured * np.max(np.abs(r.fc[0, :n]))
    for k in range(3):
        b = r.panto[0, :n, k]
        assert np.max(np.abs(w.panto[0, :n, k] - b)) <= np.spacing(np.max(np.abs(b)).astype(np.float32))


def test_the_command_line_picks_a_model(capsys):
    fast = ["--elements", "4", "--dt", "1e-3", "--json"]
    assert main(["run", "--pantograph", "three-stage-benchmark"] + fast) == 0
    three = json.loads(capsys.readouterr().out)
    assert main(["run"] + fast) == 0
    two = json.loads(capsys.readouterr().out)
    assert three["mean_N"] != two["mean_N"] and three["status"] == "ok"
    assert main(["run", "--pantograph", "pogo"] + fast) == 2
    assert "--pantograph = 'pogo'" in capsys.readouterr().err
