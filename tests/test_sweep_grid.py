"""Sweeps over a grid of scenario fields (arm.EI, payload mass, duration): API, CLI, TOML."""

from __future__ import annotations

import json

import numpy as np
import pytest

import flexgps
from flexgps import cli
from flexgps.io import sweep_csv, sweep_folder
from flexgps.planning import _grid

SMALL = {"generations": 5, "points": 5}


def test_grid_members_equal_sweeps_of_each_variant():
    grid = {"arm.EI": [2.0, 3.0], "path.duration": "8:10:2"}
    r = flexgps.sweep("paper-line", c1=[0.5], seeds=[0, 1], grid=grid, shard=False, **SMALL)
    assert r.grid_fields == ("arm.EI", "path.duration") and r.grid_values.shape == (8, 2)
    np.testing.assert_array_equal(r.grid_values[::2], [[2, 8], [2, 10], [3, 8], [3, 10]])
    base = flexgps.planning.apply_overrides(flexgps.planning.load_scenario("paper-line"), **SMALL)
    variant = _grid.set_field(_grid.set_field(base, "arm.EI", 3.0), "path.duration", 8.0)
    assert variant.arm.EI == 3.0 and variant.path.duration == 8.0
    one = flexgps.sweep(variant, c1=[0.5], seeds=[0, 1], shard=False)
    np.testing.assert_array_equal(r.theta[4:6], one.theta)  # the same executable: bitwise
    assert not np.array_equal(r.max_error[:2], r.max_error[4:6]) or not np.array_equal(
        r.theta[:2], r.theta[4:6]
    )  # EI changes the deflection, so the plans


@pytest.mark.parametrize(
    "grid, message",
    [
        ({"arm.ei": [1.0]}, "arm has no field 'ei'"),
        ({"c1": [0.1]}, "not a numeric scenario field"),
        ({"arm.deflection": [1.0]}, "arm has no field 'deflection'"),
        ({"path.kind": [1.0]}, "not one number"),
        ({"path.points": [5, 7]}, "changes the shape"),
        ({"arm.EI": [-1.0]}, "grid arm.EI = -1"),
        ({"arm.EI": [2.0, 2.0]}, "lists 2 more than once"),
        ({"arm.modes": [2.5]}, "is an integer; got 2.5"),
        ({"arm.EI": "1:2"}, "expected START:STOP:COUNT"),
    ],
)
def test_bad_grids_are_one_line_before_any_work(grid, message):
    with pytest.raises(ValueError, match=None) as err:
        flexgps.sweep("paper-line", c1=[0.5], seeds=[0], grid=grid, **SMALL)
    assert message in str(err.value) and "\n" not in str(err.value), err.value


def test_cli_grid_writes_a_column_per_field_and_resume_grows_it(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "paper-line", "--c1", "0.5", "--seeds", "1", "--generations", "5"]
    argv += ["--points", "5", "--no-cache", "--no-figures", "--out", str(out)]
    assert cli.main([*argv, "--grid", "arm.payload_mass=0,0.1"]) == 0
    header, *rows = (out / "sweep.csv").read_text().splitlines()
    assert header == f"{sweep_csv.HEADER},arm.payload_mass" and len(rows) == 2
    assert [r.split(",")[-1] for r in rows] == ["0", "0.1"]
    manifest = sweep_folder.read_manifest(out)
    assert manifest["identity"]["grid_fields"] == ["arm.payload_mass"]
    assert "payload_mass" not in manifest["identity"]["scenario"]["arm"]
    assert cli.main([*argv, "--grid", "arm.payload_mass=0,0.1,0.2", "--resume"]) == 0
    assert "3 arm.payload_mass × 1 C1 × 1 seeds = 3 members, 1 to run" in capsys.readouterr().err
    assert len((out / "sweep.csv").read_text().splitlines()) == 4
    assert cli.main([*argv, "--grid", "arm.EI=2", "--resume", "-q"]) == 2  # other fields
    assert "grid_fields" in capsys.readouterr().err


def test_toml_sweep_table(tmp_path, capsys):
    toml = tmp_path / "case.toml"
    toml.write_text(
        'name = "case"\n[path]\nkind = "line"\nstart = [0.8, 0.8]\nend = [0.3, 0.3]\n'
        "points = 5\n[ga]\ngenerations = 5\n[initial]\ntheta_deg = [60.0, 90.0]\n"
        '[sweep]\nc1 = [0.2, 0.8]\nseeds = 1\n[sweep.grid]\n"path.duration" = "6:8:2"\n'
    )
    out = tmp_path / "sw"
    assert (
        cli.main(["sweep", str(toml), "--no-cache", "--no-figures", "-q", "--out", str(out)]) == 0
    )
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["members"] == 4 and doc["grid"] == {"path.duration": [6.0, 8.0]}
    toml.write_text(toml.read_text().replace("seeds = 1", "seeds = 1\nsteps = 3"))
    assert cli.main(["sweep", str(toml), "--out", str(tmp_path / "b"), "-q"]) == 2
    assert "[sweep] key 'steps' is not understood" in capsys.readouterr().err
