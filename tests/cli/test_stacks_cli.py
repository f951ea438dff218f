"""The export and validate commands for the robot stacks: --format drake/usd/reduced (several at once, from a results
folder) and --engines (the cross-engine table in the output and in validation.json)."""

import importlib.util
import json
from pathlib import Path

import pytest

from cfb_pin.cli.export import main as export_main
from cfb_pin.cli.validate import main as validate_main
from cfb_pin.description.drake import actuator_drake_urdf, branch_drake_urdf
from cfb_pin.model.design import TABLE_II

URDF_FOLDER = Path(__file__).resolve().parents[2] / "urdf"


def test_several_formats_at_once(tmp_path, capsys):
    pytest.importorskip("pxr", reason="usd-core is optional (pip install 'cfb_pin[usd]')")
    assert export_main(["table2", "--out", str(tmp_path), "--format", "drake", "usd", "reduced"]) == 0
    names = [Path(p).name for p in capsys.readouterr().out.split()]
    assert names == ["cfb_cte.drake.urdf", "vsa.drake.urdf", "vsa.usda", "vsa_reduced.json", "vsa_reduced.csv"]
    for name in ("cfb_cte.drake.urdf", "vsa.drake.urdf", "vsa.usda"):
        assert (tmp_path / name).read_bytes() == (URDF_FOLDER / name).read_bytes()
    assert not (tmp_path / "vsa.urdf").exists()


def test_results_folder_with_its_material(tmp_path):
    design = TABLE_II.replace(l1=61.0, theta0=1.1)
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "results.json").write_text(
        json.dumps({"design": design.to_dict(), "problem": {"material": {"density": 7.85e-3}}})
    )
    assert export_main([str(folder), "--out", str(tmp_path / "out"), "--formats", "drake"]) == 0
    from cfb_pin.model.mass_properties import Material

    text = (tmp_path / "out" / "vsa.drake.urdf").read_text()
    assert text == actuator_drake_urdf(design, material=Material(7.85e-3))
    assert (tmp_path / "out" / "cfb_cte.drake.urdf").read_text() == branch_drake_urdf(
        design, material=Material(7.85e-3)
    )
    # an explicit --density wins over the folder's
    assert export_main([str(folder), "--out", str(tmp_path / "al"), "--formats", "drake", "--density", "2.7e-3"]) == 0
    assert (tmp_path / "al" / "vsa.drake.urdf").read_text() == actuator_drake_urdf(design)


def test_check_reads_the_stack_files_back(tmp_path, capsys):
    for module in ("pydrake", "pxr"):
        pytest.importorskip(module)
    assert export_main(["table2", "--out", str(tmp_path), "--format", "drake", "usd", "reduced", "--check"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert "Drake nq=11, constraints=4, springs=2" in lines[1]
    assert "loop gap at installation" in lines[1]
    assert "USD rigid bodies=13" in lines[2] and "6 excluded" in lines[2]
    assert "reduced law degree" in lines[3]


def test_validate_with_engines_writes_the_table(tmp_path, capsys):
    for module in ("mujoco", "pydrake", "pybullet"):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} not installed")
    conditions = tmp_path / "conditions.json"
    conditions.write_text(
        json.dumps(
            [
                {
                    "name": "step",
                    "u1": {"type": "ramp", "from": 0, "to": 0.2, "duration": 0.05},
                    "u2": 0.0,
                    "duration": 0.08,
                }
            ]
        )
    )
    args = [
        "table2",
        "--out",
        str(tmp_path / "v"),
        "--conditions",
        str(conditions),
        "--time-step",
        "1e-3",
        "--no-sweep",
        "--no-energy",
        "--no-figures",
        "--quiet",
        "--engines",
        "pinocchio,drake,pybullet",
    ]
    assert validate_main(args) == 0
    out = capsys.readouterr().out
    assert "Cross-engine validation" in out and "drake" in out and "pybullet" in out
    document = json.loads((tmp_path / "v" / "validation.json").read_text())
    runs = document["engines"]["runs"]
    assert [(r["condition"], r["engine"]) for r in runs] == [
        ("step", "pinocchio"),
        ("step", "drake"),
        ("step", "pybullet"),
    ]
    assert all(abs(r["final_q_difference"]) < 1e-3 for r in runs)
    assert document["mujoco"]["status"].startswith("see the cross-engine table")


def test_validate_refuses_unknown_engines(capsys):
    with pytest.raises(SystemExit):
        validate_main(["table2", "--engines", "pinocchio,gazebo"])
    assert "unknown engines" in capsys.readouterr().err
