"""``bagbot calibrate --colours``: writes the profile TOML and the mask overlay; errors exit 2."""

import re

import cv2
import numpy as np

from bagbot.cli.main import main
from perception.frames import RGBDFrame
from perception.geometry import default_camera
from perception.pipeline import Perceiver, PerceptionSettings
from perception.profiles import load_profile
from perception.render import render_scene
from perception.synthetic import opened_scene
from plugins.states import TaskState as S


def _warm_dim_frame(path):
    color = render_scene(opened_scene(yaw_rad=0.6), default_camera()).color_bgr
    x = color.astype(np.float32) * np.array((1.3, 1.0, 0.7), np.float32) * 0.8
    cv2.imwrite(str(path), np.clip(x, 0, 255).astype(np.uint8))
    return path


def test_writes_a_profile_that_perceives_the_frame(tmp_path, capsys):
    """The written TOML is a bag profile and perception settings; the fitted masks read s2."""
    frame = _warm_dim_frame(tmp_path / "scene.png")
    out = tmp_path / "cell_bag.toml"
    out.write_text("[notes]\nwho = 'kept'\n")
    assert (
        main(["calibrate", "--colours", str(frame), "--bag", "bag2", "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "label_hsv_lower" in printed and "7 labels" in printed
    assert load_profile(out).name == "bag2"
    settings = PerceptionSettings.from_toml(out)
    color = cv2.imread(str(frame))
    assert (
        Perceiver(settings, camera=default_camera()).perceive(RGBDFrame(color)).state
        == S.OPENED
    )
    assert (
        Perceiver(camera=default_camera()).perceive(RGBDFrame(color)).state != S.OPENED
    )
    assert "who = " in out.read_text()  # other tables kept
    overlay = cv2.imread(str(tmp_path / "scene.masks.png"))
    assert overlay is not None and overlay.shape == color.shape


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    """A missing frame, a frame without labels, a bad overlay name: exit 2, one line."""
    assert main(["calibrate", "--colours", str(tmp_path / "none.png")]) == 2
    empty = tmp_path / "empty.png"
    cv2.imwrite(str(empty), np.zeros((120, 160, 3), np.uint8))
    assert main(["calibrate", "--colours", str(empty)]) == 2
    frame = _warm_dim_frame(tmp_path / "scene.png")
    assert (
        main(
            ["calibrate", "--colours", str(frame), "--overlay", str(tmp_path / "m.txt")]
        )
        == 2
    )
    assert main(["calibrate"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("bagbot: error:") for line in err)


def test_defaults_are_the_frame_stem_as_the_help_says(tmp_path, capsys):
    """Without --out/--overlay the files are the frame's stem + .profile.toml / .masks.png."""
    import argparse

    from bagbot.cli import calibrate_colours

    frame = _warm_dim_frame(tmp_path / "shot.png")
    assert main(["calibrate", "--colours", str(frame)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "shot.masks.png",
        "shot.png",
        "shot.profile.toml",
    ]
    parser = argparse.ArgumentParser()
    calibrate_colours.add_arguments(parser)
    help_text = " ".join(parser.format_help().split())
    assert "shot.png -> shot.profile.toml" in help_text
    assert "shot.png -> shot.masks.png" in help_text


def test_a_frame_without_labels_gives_both_shares_in_percent(tmp_path, capsys):
    """A grey frame (the depth image in 8 bits) as --colours: the cluster's share and the minimum both read as percentages."""
    import cv2

    from perception.cameras.files import save_frame
    from perception.render import render_scene as render

    save_frame(render(opened_scene(yaw_rad=0.2), default_camera()), tmp_path, "s")
    depth = cv2.imread(str(tmp_path / "s_depth.png"), cv2.IMREAD_UNCHANGED)
    # what IMREAD_COLOR made of the 16-bit depth PNG, which is now refused
    cv2.imwrite(str(tmp_path / "s_grey.png"), (depth // 256).astype("uint8"))
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["calibrate", "--colours", str(tmp_path / "s_grey.png")]) == 2
    line = capsys.readouterr().err.strip()
    assert re.search(
        r"cluster is '[0-9.]+% of the pixels', expected at least 0\.03%", line
    )
    assert "e-0" not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
