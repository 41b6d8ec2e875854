"""Tests of ``bagbot dry-run``: the report, --export re-checked from the URDF, --plot, exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bagbot.cli.main import main
from motion.check import check_arrays
from motion.robot_data import urdf_path

GRASP = ["dry-run", "grasp", "--at", "0.55,0.0,0.02"]


def test_grasp_json_report_is_feasible(capsys) -> None:
    """The JSON report of a grasp on the default table is feasible and names the cell."""
    assert main([*GRASP, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["feasible"] and report["checked"]
    assert report["duration_s"] > 0
    assert report["final_tcp_error_m"] < 2e-3
    cell = report["cell"]
    assert cell["table_z_m"] == 0.0 and cell["tcp_offset_m"] == 0.2025
    assert cell["joint_velocity_scale"] == 0.5 and cell["contact_margin_m"] == 0.005
    assert cell["gripper"] == "3f" and report["gripper"]["model"] == "3f"
    assert report["gripper"]["title"] == "Robotiq 3-Finger Adaptive Robot Gripper"
    assert set(report["min_clearance"]) >= {"fingertip_a", "palm", "link7", "wrist"}
    assert all(b["min_slack_m"] >= 0 for b in report["min_clearance"].values())
    for j in report["joints"].values():
        assert j["peak_qd_over_limit"] <= 1.01 and j["peak_qdd_over_limit"] <= 1.05
    assert report["executed"]["success"]


def test_text_report(capsys) -> None:
    """The text report lists segments, clearances and joint peaks."""
    assert (
        main(
            [
                "dry-run",
                "scratch+drag",
                "--at",
                "0.5,-0.1,0.01",
                "--to",
                "0.62,0.1,0.01",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "feasible: yes" in out and "scratch.descend" in out and "fingertip_a" in out
    assert "gripper: Robotiq 3-Finger Adaptive Robot Gripper (3f)" in out


def test_export_passes_the_check_from_the_urdf_alone(tmp_path, capsys) -> None:
    """--export writes t, q, qd, qdd, tcp that pass check_arrays rebuilt from the URDF."""
    path = tmp_path / "traj.npz"
    assert (
        main([*GRASP, "--height", "0.25", "--export", str(path)]) == 2
    )  # grasp alone + height
    capsys.readouterr()
    assert (
        main(
            [
                "dry-run",
                "grasp+lift",
                "--at",
                "0.55,0.0,0.02",
                "--height",
                "0.25",
                "--export",
                str(path),
                "--json",
            ]
        )
        == 0
    )
    capsys.readouterr()
    data = np.load(path)
    n = data["t"].size
    assert data["q"].shape == data["qd"].shape == data["qdd"].shape == (n, 7)
    assert data["tcp"].shape == (n, 3)
    found = check_arrays(
        data["t"],
        data["q"],
        data["qd"],
        data["qdd"],
        urdf=str(urdf_path()),
        contact=data["contact"],
        joint_velocity_scale=float(data["joint_velocity_scale"]),
    )
    assert found == []


def test_export_writes_the_file_it_reports_whatever_the_suffix_case(
    tmp_path, capsys
) -> None:
    """--export c.NPZ writes c.NPZ (np.savez alone would write c.NPZ.npz), as the report says."""
    path = tmp_path / "c.NPZ"
    assert main([*GRASP, "--export", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["export"] == str(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.NPZ"]
    assert np.load(path)["q"].shape[1] == 7


def test_plot_writes_a_png(tmp_path, capsys) -> None:
    """--plot writes a PNG file."""
    out = tmp_path / "plot.png"
    assert main([*GRASP, "--plot", str(out)]) == 0
    capsys.readouterr()
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["dry-run", "grasp", "--at", "nan,0,0.02"],
        ["dry-run", "grasp", "--at", "0.5,inf,0.02"],
        ["dry-run", "grasp", "--at", "0.5,0.0"],
        ["dry-run", "grasp", "--at", "a,b,c"],
        ["dry-run", "grasp", "--at", "2.0,0.0,0.02"],
        ["dry-run", "grasp", "--at=0.5,0.0,-0.05"],
        ["dry-run", "shake", "--at", "0.5,0.0,0.02"],
        ["dry-run", "grasp+drag", "--at", "0.5,0.0,0.02", "--to", "0.6,0,0.02"],
        ["dry-run", "grasp+lift", "--at", "0.5,0.0,0.02", "--height=-0.1"],
        ["dry-run", "grasp", "--at", "0.5,0.0,0.02", "--joint-velocity-scale", "0"],
        ["dry-run", "grasp", "--at", "0.5,0.0,0.02", "--joint-velocity-scale=-1"],
        [
            "dry-run",
            "grasp",
            "--at",
            "0.5,0.0,0.02",
            "--cell",
            "/nonexistent/cell.toml",
        ],
    ],
)
def test_bad_input_exits_2(argv: list[str], capsys) -> None:
    """Bad input: one line on stderr naming the problem, exit code 2."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bagbot: error:")


def test_broken_cell_file_exits_2(tmp_path, capsys) -> None:
    """A cell TOML with an unknown key exits 2 naming the key."""
    bad = tmp_path / "cell.toml"
    bad.write_text("[cell]\ntable_hight = 0.1\n")
    assert main([*GRASP, "--cell", str(bad)]) == 2
    assert "table_hight" in capsys.readouterr().err


def test_unreachable_target_reports_infeasible_exit_1(capsys) -> None:
    """A point in the box but out of the arm's reach: feasible false, the reason, exit 1."""
    assert main(["dry-run", "grasp", "--at", "0.85,0.45,0.02", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["feasible"] is False and "unreachable" in report["reason"]
    assert report["gripper"]["model"] == "3f"


def test_json_names_the_gripper_of_the_cell_file(tmp_path, capsys) -> None:
    """A cell TOML selecting the 2F-85: the JSON names it, and its spheres are the ones judged."""
    cell = tmp_path / "cell.toml"
    cell.write_text('[cell]\ngripper = "2f85"\n')
    assert main([*GRASP, "--cell", str(cell), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["gripper"]["model"] == "2f85" == report["cell"]["gripper"]
    assert report["gripper"]["title"] == "Robotiq 2F-85 Adaptive Gripper"
    assert report["cell"]["tcp_offset_m"] == 0.151
    assert "fingertip_left_closed" in report["min_clearance"]
    assert "palm" not in report["min_clearance"]
    assert all(b["min_slack_m"] >= 0 for b in report["min_clearance"].values())


def test_unknown_gripper_exits_2_listing_the_choices(tmp_path, capsys) -> None:
    """An unknown gripper name in the cell TOML: exit 2, one line naming it and the valid ones."""
    cell = tmp_path / "cell.toml"
    cell.write_text('[cell]\ngripper = "robotiq_4f"\n')
    assert main([*GRASP, "--cell", str(cell)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robotiq_4f" in err[0] and "2f85, 3f" in err[0]


def test_lone_lift_goes_up_where_the_tcp_is(capsys) -> None:
    """dry-run lift --height H lifts at the start TCP's x, y; --at for it is refused by name."""
    assert main(["dry-run", "lift", "--height", "0.05", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    lift = next(s for s in report["segments"] if s["name"] == "lift")
    home = report["segments"][-1]  # the return ends at the start TCP
    assert home["name"] == "return"
    assert lift["target_m"][:2] == pytest.approx(home["end_tcp_m"][:2], abs=1e-6)
    assert lift["target_m"][2] == pytest.approx(0.05, abs=5e-3)
    assert lift["end_error_m"] < 2e-3
    assert main(["dry-run", "lift", "--at", "0.5,0,0.02", "--height", "0.05"]) == 2
    assert "--at" in capsys.readouterr().err


def test_a_port_without_the_view_is_refused(capsys) -> None:
    """--port without --view: one line naming --port, exit 2 (it served nothing)."""
    from bagbot.cli.main import main

    assert main(["dry-run", "grasp", "--at", "0.55,0,0.02", "--port", "80"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--port goes with --view only" in err[0]
