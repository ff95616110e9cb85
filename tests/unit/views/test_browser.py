"""A replay opened in a real browser: headless Chromium (Debian's ``chromium`` and
``chromium-driver``) driven by Selenium opens the four-controller replay from disk.

Skipped, with the reason, only where Chromium, its driver or Selenium is missing
(``.ci/run`` installs them). Never downloads a browser: it uses the system binaries.
"""

import io
import time

import numpy as np
import pytest
from helpers.browser import find_chromium, headless_chromium, open_replay, seek
from helpers.scenarios import short_scenario

from afsnc_drake.views.meshcat import (
    CONTROLLER_COLORS,
    simulate_in_meshcat,
    start_meshcat,
    write_replay,
)

DURATION = 1.0


@pytest.fixture(scope="module")
def browser_missing_skip():
    """Skips (printing why) where Chromium, chromedriver or Selenium is missing."""
    _, _, missing = find_chromium()
    if missing:
        reason = f"real-browser test skipped: {', '.join(missing)} not installed"
        print(reason)
        pytest.skip(reason)


@pytest.fixture(scope="module")
def browser(browser_missing_skip):
    with headless_chromium() as driver:
        yield driver


@pytest.fixture(scope="module")
def page(browser, tmp_path_factory):
    """The four-controller replay of a 1 s run, opened from disk and paused at t = 0.5."""
    meshcat = start_meshcat()
    runs = simulate_in_meshcat(
        short_scenario(DURATION), list(CONTROLLER_COLORS), meshcat, rate=0.0, live=False
    )
    path = tmp_path_factory.mktemp("browser") / "compare.html"
    write_replay(meshcat, path)
    open_replay(browser, path, 0.5)
    png = browser.get_screenshot_as_png()
    # The same view without the labels (drawn in the controllers' colours too).
    browser.execute_script(
        "viewer.scene_tree.find(['drake', 'labels']).set_property("
        "'visible', false); viewer.set_dirty();"
    )
    time.sleep(0.5)
    arms_png = browser.get_screenshot_as_png()
    browser.execute_script(
        "viewer.scene_tree.find(['drake', 'labels']).set_property("
        "'visible', true); viewer.set_dirty();"
    )
    logs = browser.get_log("browser")
    return dict(
        browser=browser, runs={r.kind: r for r in runs}, png=png, arms_png=arms_png, logs=logs
    )


def _pixels(png):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def test_canvas_is_not_blank(page):
    img = _pixels(page["png"])
    # 2D render mode hides the background: the canvas is white where nothing is drawn.
    drawn = np.any(img < 235, axis=2)
    assert drawn.mean() > 0.01, f"only {drawn.mean():.4%} of the pixels are drawn"


@pytest.mark.parametrize("kind", list(CONTROLLER_COLORS))
def test_each_controller_arm_is_visible_in_its_colour(page, kind):
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(_pixels(page["arms_png"]) / 255.0)
    rgba = CONTROLLER_COLORS[kind]
    hue = rgb_to_hsv(np.array([rgba.r(), rgba.g(), rgba.b()]))[0]
    # Lighting and tone mapping change brightness and saturation, much less the hue.
    dhue = np.abs((hsv[..., 0] - hue + 0.5) % 1.0 - 0.5)
    close = (dhue < 12 / 360) & (hsv[..., 1] > 0.4) & (hsv[..., 2] > 0.15)
    assert close.sum() > 500, f"{close.sum()} pixels in {kind}'s colour"


def test_animation_covers_the_run(page):
    duration = page["browser"].execute_script("return viewer.animator.duration")
    assert duration == pytest.approx(DURATION, abs=1.0 / 32)
    # 4 controllers x 3 bodies x (arm + ghost), each with one animation action.
    actions = page["browser"].execute_script("return viewer.animator.actions.length")
    assert actions >= 4 * 3 * 2


@pytest.mark.parametrize("t", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("kind", ["smc", "afsnc"])
def test_seeking_the_animation_poses_the_arm_as_logged(page, kind, t):
    drv = page["browser"]
    seek(drv, t, render_wait=0.0)
    q = drv.execute_script(
        "return viewer.scene_tree.find(arguments[0]).object.quaternion.toArray();",
        ["drake", kind, "actual", "two_link_arm", "link1"],
    )
    x, y, z, w = q
    angle = 2.0 * np.arctan2(-y, w)  # rotation about -y, the joint axis
    result = page["runs"][kind].result
    k = int(round(t / 0.005))
    assert angle == pytest.approx(result.q[k, 0], abs=1e-6)


def test_console_has_no_errors(page):
    errors = [entry for entry in page["logs"] if entry["level"] == "SEVERE"]
    assert errors == []


def test_missing_browser_is_reported(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no binaries
    _, _, missing = find_chromium()
    assert missing[:2] == ["chromium", "chromedriver"]


def test_live_viewer_shows_the_scene_without_errors(browser_missing_skip):
    """The live server (not a replay): a browser connecting after a run gets the scene."""
    meshcat = start_meshcat()
    simulate_in_meshcat(short_scenario(0.25), ["smc", "afsnc"], meshcat, rate=0.0, live=True)
    url = meshcat.web_url()
    with headless_chromium() as driver:
        driver.get(url)
        deadline = time.time() + 30
        found = False
        while time.time() < deadline and not found:
            found = driver.execute_script(
                "return typeof viewer !== 'undefined' && viewer.scene_tree.find("
                "['drake', 'afsnc', 'actual', 'two_link_arm', 'link2']).object.children"
                ".length > 0"
            )
            time.sleep(0.2)
        time.sleep(1.0)
        img = _pixels(driver.get_screenshot_as_png())
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert found, "the live scene never got the arm's geometry"
    assert np.any(img < 235, axis=2).mean() > 0.01
    assert errors == []
