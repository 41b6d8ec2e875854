"""A camera that cannot render offscreen is one clear error before a run starts, not a traceback at its first frame."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

import mujoco

from bagbot.cli.main import main
from bagbot.physics import ensure_gl_backend
from bagbot.physics.errors import RenderUnavailableError


def test_an_unknown_backend_is_named_before_mujoco_reads_it(monkeypatch) -> None:
    """MUJOCO_GL=bogus: RenderUnavailableError naming the value and the backends."""
    monkeypatch.setenv("MUJOCO_GL", "bogus")
    with pytest.raises(RenderUnavailableError) as err:
        ensure_gl_backend()
    assert err.value.backend == "bogus" and "egl" in str(err.value)
    monkeypatch.setenv("MUJOCO_GL", "EGL")
    assert ensure_gl_backend() == "EGL"


@pytest.mark.parametrize(
    ("value", "taken"),
    [("cgl", False), ("wgl", False), (" egl", True), ("on", True), ("0", True)],
)
def test_the_backends_are_mujocos_own_on_linux(monkeypatch, value, taken) -> None:
    """On Linux cgl and wgl are refused as mujoco refuses them; its other words pass."""
    import platform

    monkeypatch.setattr(platform, "system", lambda: "Linux")
    monkeypatch.setenv("MUJOCO_GL", value)
    if taken:
        assert ensure_gl_backend() == value
    else:
        with pytest.raises(RenderUnavailableError, match="Linux"):
            ensure_gl_backend()


def test_an_empty_backend_is_taken_as_unset(monkeypatch) -> None:
    """MUJOCO_GL="" becomes egl, the headless default."""
    import os

    monkeypatch.setenv("MUJOCO_GL", "  ")
    assert ensure_gl_backend() == "egl" and os.environ["MUJOCO_GL"] == "egl"


def _no_context(*args: object, **kwargs: object) -> None:
    raise mujoco.FatalError("an OpenGL platform library has not been loaded")


def test_a_world_whose_camera_cannot_render_is_refused_when_built(monkeypatch) -> None:
    """No GL context: the world refuses at construction, naming MUJOCO_GL and mujoco's reason."""
    from bagbot.physics.world import PhysicsWorld

    monkeypatch.setattr(mujoco, "Renderer", _no_context)
    with pytest.raises(RenderUnavailableError) as err:
        PhysicsWorld(seed=0)
    assert "FatalError: an OpenGL platform library" in err.value.reason
    assert "MUJOCO_GL=" in str(err.value) and "libegl1" in str(err.value)


def test_train_without_a_gl_context_exits_2_with_no_run_directory(
    monkeypatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`bagbot train --world mujoco` with no GL: one line, exit 2, nothing written."""
    monkeypatch.setattr(mujoco, "Renderer", _no_context)
    run = tmp_path / "r"
    assert main(["train", "--world", "mujoco", "--run-dir", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "MUJOCO_GL" in err[0] and "Traceback" not in err[0], err
    assert not run.exists()
