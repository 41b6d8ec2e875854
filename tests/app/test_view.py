"""The 3D view's data and pages: plan tracks, the step log's view entry, viser scenes (no browser)."""

import json
import re

import numpy as np
import pytest

from bagbot.cli.main import main
from bagbot.view.track import LOG_RATE_HZ, PlanTrack
from plugins.errors import InvalidValueError


def test_track_follows_the_plan(planned):
    """A full track has the plan's duration, segment starts, contact flags and gripper times."""
    _, plan = planned
    track = PlanTrack.from_plan(plan)
    assert track.duration_s == pytest.approx(plan.duration_s, abs=1e-9)
    assert len(track.boundaries()) == len(plan.segments)
    for k, seg in enumerate(plan.segments):
        idx = track.boundaries()[k]
        assert track.segment[idx] == k and bool(track.contact[idx]) == seg.contact
        assert track.names[k] == f"{seg.primitive.value}.{seg.name}"
    ends = np.cumsum([s.trajectory.duration for s in plan.segments])
    for (t, command, _), event in zip(
        track.gripper_events, plan.gripper_events, strict=True
    ):
        assert command == event.command.value
        assert t == pytest.approx(
            ends[event.after_segment] if event.after_segment >= 0 else 0.0
        )
    last = plan.segments[-1].trajectory.q[-1]
    np.testing.assert_allclose(track.q_at(track.duration_s), last, atol=1e-9)


def test_logged_track_round_trips_and_stays_close(planned):
    """The 10 Hz logged track survives JSON and stays within 1 mrad of the plan at its samples."""
    _, plan = planned
    full = PlanTrack.from_plan(plan)
    logged = PlanTrack.from_dict(
        json.loads(json.dumps(PlanTrack.from_plan(plan, LOG_RATE_HZ).to_dict()))
    )
    assert len(logged.t_s) < len(full.t_s)
    assert logged.duration_s == pytest.approx(full.duration_s, abs=1e-3)
    for t in np.linspace(0.0, full.duration_s, 23):
        assert (
            np.abs(logged.q_at(t) - full.q_at(t)).max() < 0.02
        )  # linear between 10 Hz samples
    for t in logged.t_s:
        assert np.abs(logged.q_at(t) - full.q_at(t)).max() < 1e-3


@pytest.mark.parametrize(
    "data",
    [
        {},
        {
            "t_s": [0.0],
            "q_rad": [[0.0] * 6],
            "segment": [0],
            "contact": [False],
            "names": [],
        },
    ],
)
def test_malformed_track_is_refused(data):
    """A track without keys or with 6 joints is an InvalidValueError, never a crash later."""
    with pytest.raises(InvalidValueError):
        PlanTrack.from_dict(data)


def test_training_logs_what_the_view_draws(tmp_path, capsys):
    """A full-planning run logs per step the perceived scene and the executed plan's track."""
    run_dir = tmp_path / "run"
    assert (
        main(["train", "--steps-per-state", "1", "--run-dir", str(run_dir), "--json"])
        == 0
    )
    capsys.readouterr()
    records = [
        json.loads(line) for line in (run_dir / "steps.jsonl").read_text().splitlines()
    ]
    executed = [r for r in records if r.get("status") == "executed"]
    assert executed
    for r in executed:
        scene, track = r["view"]["scene"], r["view"]["track"]
        assert scene["state"] == r["observation"]["state"]
        assert len(scene["primary_m"]) == r["observation"]["n_primary"]
        assert len(scene["complementary_m"]) == r["observation"]["n_complementary"]
        outline = np.asarray(scene["bag_outline_m"])
        assert outline.shape[1] == 3 and np.allclose(outline[:, 2], 0.0)  # on the table
        assert PlanTrack.from_dict(track).duration_s == pytest.approx(
            r["motion_s"], abs=1e-3
        )
        chosen = r["action"]["primary_point"]["base_m"]
        assert (
            min(np.linalg.norm(np.asarray(p) - chosen) for p in scene["primary_m"])
            < 1e-3
        )


def test_old_records_without_view_still_read(tmp_path):
    """A log written before the view existed (no ``view`` key) is shown as text only."""
    from bagbot.view.viewer import read_steps, step_text

    (tmp_path / "steps.jsonl").write_text(
        json.dumps(
            {
                "kind": "train",
                "record": 0,
                "observation": {"state": "s0"},
                "status": "executed",
            }
        )
        + "\n"
    )
    records = read_steps(tmp_path)
    assert "no plan track" in step_text(records[0])


def test_view_of_a_file_or_a_missing_folder_says_which(tmp_path, capsys):
    """`bagbot view` on a file or a missing path: exit 2, one line saying which it is."""
    from bagbot.cli.main import main

    afile = tmp_path / "steps.txt"
    afile.write_text("x")
    assert main(["view", str(afile)]) == 2
    assert "(it is a file)" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "missing")]) == 2
    assert "(it does not exist)" in capsys.readouterr().err


def test_a_deleted_log_of_a_run_with_steps_is_named_in_view_and_resume(
    tmp_path, capsys
):
    """steps.jsonl gone after 3 records: view and resume both say it went missing, and how many records it held."""
    from bagbot.cli.main import main

    run = tmp_path / "run"
    argv = ["train", "--steps-per-state", "1", "--max-records", "3"]
    assert main([*argv, "--run-dir", str(run)]) == 0
    (run / "steps.jsonl").unlink()
    capsys.readouterr()
    assert main(["view", str(run)]) == 2
    err = capsys.readouterr().err
    assert "checkpoint holds 3 records" in err and "deleted or moved" in err
    assert "before its first step" not in err
    assert main(["train", "--resume", str(run)]) == 2
    err = capsys.readouterr().err
    assert "missing, where the checkpoint holds 3 records" in err
    # not called a log of 0 bytes (its own size, e.g. "23410 bytes", may end in 0)
    assert not re.search(r"\b0 bytes", err), err
