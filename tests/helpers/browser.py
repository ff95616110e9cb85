"""Open Meshcat replays in the system's headless Chromium (optional: needs Selenium,
``pip install "afsnc_drake[browser]"``, and Debian's ``chromium`` and ``chromium-driver``).

Used by the real-browser test and to take pictures of replays::

    python tests/helpers/browser.py out/compare.html --time 0.5 --png replay.png

Never downloads a browser or driver: it uses the binaries on PATH.
"""

import argparse
import contextlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

#: Chromium flags that work in a container without a GPU, a display or a network.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


def find_chromium():
    """(chromium, chromedriver, missing): the paths found on PATH (or None) and a list
    naming what is missing, Selenium included."""

    def which(*names):
        return next((p for p in map(shutil.which, names) if p), None)

    chromium = which("chromium", "chromium-browser")
    driver = which("chromedriver")
    missing = [
        name for name, found in (("chromium", chromium), ("chromedriver", driver)) if not found
    ]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("the selenium package (pip install '.[browser]')")
    return chromium, driver, missing


@contextlib.contextmanager
def headless_chromium(width=1280, height=800):
    """A Selenium WebDriver of the system's headless Chromium, with a fresh profile and
    the browser console log enabled; quits and removes the profile on exit.

    Args:
        width: window width (px).
        height: window height (px).

    Raises:
        RuntimeError: Chromium, chromedriver or Selenium is missing.
    """
    chromium, driver_path, missing = find_chromium()
    if missing:
        raise RuntimeError(f"{', '.join(missing)} not installed")
    os.environ.setdefault("SE_OFFLINE", "true")  # Selenium Manager must not download
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--window-size={int(width)},{int(height)}")
    profile = tempfile.mkdtemp(prefix="afsnc-chromium-")
    options.add_argument(f"--user-data-dir={profile}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def open_replay(driver, path, t=None, timeout=30.0):
    """Loads a replay file and waits until its animation is loaded; optionally pauses it
    at time ``t``.

    Args:
        driver: a WebDriver (see :func:`headless_chromium`).
        path: the replay .html file.
        t: seconds into the animation to pause at (None: let it play).
        timeout: seconds to wait for the page.

    Returns:
        The animation's duration (s).

    Raises:
        TimeoutError: the page did not load an animation in time.
    """
    driver.get(Path(path).resolve().as_uri())
    deadline = time.time() + timeout
    while time.time() < deadline:
        if driver.execute_script(
            "return typeof viewer !== 'undefined' && viewer.animator.duration > 0"
        ):
            break
        time.sleep(0.2)
    else:
        raise TimeoutError(f"{path}: no Meshcat animation after {timeout:g} s")
    if t is not None:
        seek(driver, t)
    return driver.execute_script("return viewer.animator.duration")


def seek(driver, t, render_wait=1.0):
    """Pauses the page's animation at ``t`` seconds and lets it render.

    Args:
        driver: a WebDriver showing a replay.
        t: seconds into the animation.
        render_wait: seconds to wait for the browser to draw the pose (the scene's
            transforms are set at once; drawing takes a few animation frames).
    """
    driver.execute_script(f"viewer.animator.pause(); viewer.animator.seek({float(t)});")
    time.sleep(render_wait)


def main(argv=None):
    """``python tests/helpers/browser.py REPLAY --png OUT [--time T]``: saves a screenshot
    of a replay taken in headless Chromium.

    Args:
        argv: command-line arguments (None: sys.argv[1:]).
    """
    parser = argparse.ArgumentParser(
        prog="python tests/helpers/browser.py", description="screenshot a Meshcat replay"
    )
    parser.add_argument("replay", help="the replay .html file")
    parser.add_argument("--png", required=True, help="the PNG to write")
    parser.add_argument(
        "--time", type=float, default=None, help="seconds into the animation (default: its end)"
    )
    parser.add_argument("--size", default="1280x800", help="window size WxH (px)")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))
    with headless_chromium(width, height) as driver:
        duration = open_replay(driver, args.replay)
        seek(driver, duration if args.time is None else args.time)
        Path(args.png).parent.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(args.png))
        errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    print(f"wrote {args.png} ({duration:g} s animation; {len(errors)} console errors)")
    for message in errors:
        print(f"  console: {message}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
