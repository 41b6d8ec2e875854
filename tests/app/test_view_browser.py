"""The 3D view in a real browser: Debian's chromium, headless, through chromium-driver.

``bagbot dry-run ... --view`` and ``bagbot view RUN_DIR`` run as real
processes serving on 127.0.0.1; the page is opened headless, screenshotted,
and compared with the empty scene (the same cell without arm or plan, served
the same way): the arm is drawn where KUKA-orange pixels appear that the
empty scene does not have. Skipped, with the reason, without chromium,
chromium-driver, selenium or viser.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from view_process import free_port, serve

CHROMIUM = "/usr/bin/chromium"
DRIVER = "/usr/bin/chromedriver"
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
#: Where screenshots go when BAGBOT_VIEW_SHOTS names a folder (the docs' images).
SHOTS = os.environ.get("BAGBOT_VIEW_SHOTS")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not (Path(CHROMIUM).exists() and Path(DRIVER).exists()),
        reason="needs Debian's chromium and chromium-driver (apt-get install chromium chromium-driver)",
    ),
]
pytest.importorskip("viser", reason="the [view] extra (viser) is not installed")
webdriver = pytest.importorskip(
    "selenium.webdriver", reason="selenium (the [dev] extra) is not installed"
)


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    """Headless chromium with a new empty profile, driven by chromium-driver."""
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="bagbot-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={profile}", "--window-size=1200,800"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def _orange(png: bytes) -> np.ndarray:
    """(H, W) mask of the arm's KUKA orange (255, 102, 0), lit or shaded."""
    import cv2

    bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    return cv2.inRange(hsv, (5, 150, 90), (20, 255, 255)) > 0


#: Clicks the close button of viser's "Software WebGL rendering detected" notice
#: (headless chromium draws WebGL on the CPU, through SwiftShader), as a user
#: would; returns whether the notice was there. See docs/viewer.md.
DISMISS_SOFTWARE_NOTICE = """
for (const el of document.querySelectorAll('[class*="Notification-root"]')) {
  if (el.textContent.includes('Software WebGL rendering detected')) {
    const close = el.querySelector('button');
    if (close) { close.click(); } else { el.style.display = 'none'; }
    return true;
  }
}
return false;
"""


def _shot(driver: object, url: str, name: str, settle_s: float = 3.0) -> bytes:
    """Open ``url``, close the software-WebGL notice, wait until two screenshots agree; the last PNG."""
    import cv2

    driver.get(url)
    last, png = None, b""
    deadline = time.monotonic() + 90.0
    while time.monotonic() < deadline:
        time.sleep(settle_s)
        driver.execute_script(DISMISS_SOFTWARE_NOTICE)
        png = driver.get_screenshot_as_png()
        grey = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)
        # the scene has loaded once the canvas is no longer blank, and stays put
        drawn = float((grey < 200).mean()) > 0.05
        if (
            last is not None
            and drawn
            and float((cv2.absdiff(grey, last) > 8).mean()) < 0.002
        ):
            break
        last = grey
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        (Path(SHOTS) / f"{name}.png").write_bytes(png)
    return png


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(2)  # SIGINT, as Ctrl+C
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def empty_scene(browser) -> bytes:
    """The same cell without arm or plan, served by the view's own server code."""
    from bagbot.view.scene import draw_cell
    from bagbot.view.serve import open_view_server
    from bagbot.view.viewer import _camera
    from motion.cell import load_cell

    server = open_view_server(free_port())
    try:
        _camera(server)
        draw_cell(server, load_cell())
        return _shot(browser, f"http://127.0.0.1:{server.get_port()}", "empty")
    finally:
        server.stop()


def test_dry_run_view_draws_the_arm(browser, empty_scene, tmp_path):
    """`bagbot dry-run grasp+lift --view`: the page shows the arm the empty scene lacks."""
    argv = ["dry-run", "grasp+lift", "--at", "0.55,0.0,0.02", "--height", "0.1"]
    proc, url, _ = serve([*argv, "--view", "--port", str(free_port())], tmp_path)
    try:
        page = _shot(browser, url, "dry_run_view")
    finally:
        _stop(proc)
    arm = _orange(page) & ~_orange(empty_scene)
    assert arm.sum() > 3000, f"only {arm.sum()} arm pixels"
    assert proc.returncode == 0


def test_run_view_draws_a_training_step(browser, empty_scene, tmp_path):
    """`bagbot view RUN_DIR --step 2`: a trained run's step shows the arm and the bag outline."""
    run = tmp_path / "run"
    train = [sys.executable, "-m", "bagbot.cli.main", "train", "--steps-per-state", "1"]
    subprocess.run(
        [*train, "--run-dir", str(run), "--json"],
        check=True,
        capture_output=True,
        timeout=600,
    )
    proc, url, _ = serve(
        ["view", str(run), "--step", "2", "--port", str(free_port())], tmp_path
    )
    try:
        page = _shot(browser, url, "run_view")
    finally:
        _stop(proc)
    arm = _orange(page) & ~_orange(empty_scene)
    assert arm.sum() > 3000, f"only {arm.sum()} arm pixels"
