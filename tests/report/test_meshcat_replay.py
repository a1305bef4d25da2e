"""The Meshcat replay of an arm run, opened offline in a real (headless) browser: the
scene is drawn — the robot's orange links and the board's coloured markers are in the
screenshot, not a blank canvas."""

import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from nfvs_drake.cli import main

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _browser():
    return next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)


def _hue_mask(hsv, lo, hi):
    h, s, v = hsv[..., 0] * 360.0 / 255.0, hsv[..., 1], hsv[..., 2]
    return (s > 120) & (v > 80) & (h > lo) & (h < hi)


@pytest.mark.skipif(_browser() is None, reason="no Chromium/Chrome found: install Debian's 'chromium' package "
                    "(apt-get install chromium; .ci/run does) to check the Meshcat replay in a browser")
def test_meshcat_replay_draws_the_arm_and_the_board_in_a_browser(tmp_path):
    html = tmp_path / "replay.html"
    assert main(["run", "iiwa_task1", "--duration", "0.2", "--quiet", "--out", str(tmp_path / "run"),
                 "--html", str(html)]) == 1  # a 0.2 s run does not converge
    shot = tmp_path / "shot.png"
    try:
        subprocess.run([_browser(), "--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                        "--use-angle=swiftshader", "--window-size=1000,700", "--virtual-time-budget=8000",
                        f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", html.as_uri()],
                       capture_output=True, timeout=240, check=False)  # a hang guard, not a timing
    except subprocess.TimeoutExpired:
        # Seen in fresh-clone CI runs on a slow 2-core VM: headless Chromium hung (dbus errors) for
        # over 400 s. The browser, not the replay, is then untestable here.
        pytest.skip("headless Chromium did not finish a screenshot within 240 s (it hung): the replay is not judged")
    assert shot.exists(), "the browser wrote no screenshot"
    hsv = np.asarray(Image.open(shot).convert("RGB").convert("HSV")).astype(float)
    orange = _hue_mask(hsv, 15, 40)
    assert orange.sum() > 1000, "no robot (orange links) in the screenshot"
    # The board: at least two of its yellow, green, blue markers (red is too near the links' orange), close together.
    centres = []
    for lo, hi in ((45, 70), (90, 160), (200, 260)):  # yellow, green, blue markers
        ys, xs = np.nonzero(_hue_mask(hsv, lo, hi))
        if len(xs) >= 5:
            centres.append((np.median(xs), np.median(ys)))
    assert len(centres) >= 2, "the board's markers are not in the screenshot"
    spread = np.ptp(np.array(centres), axis=0)
    assert np.all(spread < 150), f"marker colours scattered over {spread} px: not one board"
    # Not a blank canvas: the picture varies.
    assert hsv[..., 2].std() > 10
