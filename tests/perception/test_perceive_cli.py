"""``bagbot perceive`` on a renderer-written frame and a hand-drawn one; bad input exits 2."""

import json

import cv2
import numpy as np
import pytest

from bagbot.cli.main import main
from perception import synthetic
from perception.cameras.files import save_frame
from perception.geometry import default_camera
from perception.render import render_scene

KEYS = {
    "state",
    "bag_area",
    "opening_area",
    "cube_area",
    "reason",
    "primary_points",
    "complementary_points",
}


@pytest.fixture
def rendered(tmp_path):
    frame = render_scene(
        synthetic.expanded_scene(yaw_rad=0.2),
        default_camera(),
        0.001,
        np.random.default_rng(0),
    )
    return save_frame(frame, tmp_path, "s1")


def test_json_on_a_rendered_frame(rendered, tmp_path, capsys):
    """--json prints the issue's keys with pixel and base-frame coordinates."""
    overlay = tmp_path / "ov.png"
    code = main(
        [
            "perceive",
            str(rendered["color"]),
            "--depth",
            str(rendered["depth"]),
            "--intrinsics",
            str(rendered["intrinsics"]),
            "--json",
            "--overlay",
            str(overlay),
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) >= KEYS
    assert data["state"] == "s1" and data["reason"].startswith("s1")
    assert len(data["primary_points"]) == 9 and len(data["complementary_points"]) == 9
    p = data["primary_points"][0]
    assert len(p["pixel"]) == 2 and len(p["base_m"]) == 3
    img = cv2.imread(str(overlay))
    assert img.shape == (480, 640, 3)
    # The overlay draws P_s in red, D_s in blue and a dark title bar with the state.
    u, v = (round(c) for c in p["pixel"])
    assert tuple(img[v, u]) == (0, 0, 255)
    u, v = (round(c) for c in data["complementary_points"][0]["pixel"])
    assert tuple(img[v, u]) == (255, 0, 0)
    assert tuple(img[2, 600]) == (40, 40, 40)
    source = cv2.imread(str(rendered["color"]))
    assert np.count_nonzero(np.any(img != source, axis=2)) > 5000


def test_hand_drawn_frame_pixel_only(tmp_path, capsys):
    """A frame drawn with cv2 calls, no depth: the state and pixel-only points."""
    img = np.zeros((480, 640, 3), np.uint8)
    cv2.fillPoly(
        img,
        [np.array([[200, 130], [430, 135], [425, 345], [205, 340]], np.int32)],
        (240, 240, 240),
    )
    for t in np.linspace(0, 2 * np.pi, 7, endpoint=False):
        cv2.circle(
            img,
            (int(315 + 80 * np.cos(t)), int(185 + 30 * np.sin(t))),
            6,
            (40, 220, 120),
            -1,
        )
    cv2.rectangle(
        img, (300, 175), (325, 198), (30, 30, 220), -1
    )  # the cube in the opening
    path = tmp_path / "hand.png"
    cv2.imwrite(str(path), img)
    assert main(["perceive", str(path), "--json", "--bag", "bag1"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["state"] == "s3" and len(data["primary_points"]) == 81
    assert all("base_m" not in p for p in data["primary_points"])
    assert main(["perceive", str(path), "--method", "paper"]) == 0
    assert "s3 (OBJECT_IN_OPENING)" in capsys.readouterr().out


def test_text_output_and_toml_profile(rendered, tmp_path, capsys):
    """Plain output lists the points; --bag takes a TOML profile."""
    prof = tmp_path / "huge.toml"
    prof.write_text(
        "area_threshold_px = 50000\nopening_threshold_px = 10\nbag_area_max_px = 60000\nopening_area_max_px = 100\n"
    )
    assert main(["perceive", str(rendered["color"]), "--bag", str(prof)]) == 0
    out = capsys.readouterr().out
    assert (
        "s0 (FOLDED)" in out
        and "small-bag-with-opening (added rule)" in out
        and "P[8]" in out
    )


def test_bad_input_exits_2(rendered, tmp_path, capsys):
    """Missing/empty images, size mismatch, all-zero depth, missing intrinsics: exit 2, one line."""
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    zero = tmp_path / "zero.png"
    cv2.imwrite(str(zero), np.zeros((480, 640), np.uint16))
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.ones((240, 320), np.uint16))
    depth8 = tmp_path / "depth8.png"
    cv2.imwrite(str(depth8), np.full((480, 640), 100, np.uint8))
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image at all")
    color, depth, k = (
        str(rendered["color"]),
        str(rendered["depth"]),
        str(rendered["intrinsics"]),
    )
    cases = [
        (["perceive", str(tmp_path / "missing.png")], "not found"),
        (["perceive", str(empty)], "empty"),
        (["perceive", str(junk)], "not a readable image"),
        (["perceive", color, "--depth", str(depth8), "--intrinsics", k], "uint8"),
        (["perceive", color, "--depth", str(small), "--intrinsics", k], "320x240"),
        (["perceive", color, "--depth", str(zero), "--intrinsics", k], "all zero"),
        (["perceive", color, "--depth", depth], "intrinsics"),
        (["perceive", color, "--bag", "bag9"], "bag9"),
        (["perceive", color, "--overlay", str(tmp_path / "o.xyz")], "image writer"),
        (["perceive", color, "--overlay", str(tmp_path / "no" / "o.png")], "write"),
        (["perceive", color, "--camera", str(tmp_path / "cam.toml")], "not found"),
        (["perceive", color, "--previous", "s4"], "s0..s3"),
        (["perceive", color, "--previous", "open"], "--previous"),
    ]
    for argv, match in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("bagbot: error:") and match in err and "\n" not in err


def test_no_bag_after_a_non_carry_state_exits_2(tmp_path, capsys):
    """An empty table is s4 by Eq. 1, but after --previous s1 it is 'no bag in view'."""
    path = tmp_path / "empty_table.png"
    cv2.imwrite(str(path), np.zeros((480, 640, 3), np.uint8))
    assert main(["perceive", str(path), "--previous", "s3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["state"] == "s4"
    assert main(["perceive", str(path), "--previous", "s1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "no bag in view" in err and "s1" in err and "\n" not in err
