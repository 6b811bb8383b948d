"""The exported animation page in headless Chromium: it loads cleanly, draws the model, plays and loops.

Run as a script to write the screenshot of the docs (docs/view_scene.png):
``PYTHONPATH=$PWD python tests/test_view_browser.py docs/view_scene.png``.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from _browser import Page, browser, changed_pixels, red_pixels, require_browser
from twin.outputs.view import DEFAULT_SCENARIO, static_page, write_html

DURATION = 1.2  # s of simulated time: short, so that the test sees the animation wrap around


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    require_browser()
    folder = tmp_path_factory.mktemp("view")
    write_html(folder / "twin.html", replace(DEFAULT_SCENARIO, duration=DURATION))
    # The negative control: meshcat's page with nothing drawn (background, grid and axes only).
    (folder / "empty.html").write_text(static_page([], "empty scene", "nothing drawn"))
    return folder


def test_page_draws_the_model_plays_and_loops_without_errors(pages):
    with browser() as chromium:
        model, empty = Page(chromium, pages / "twin.html"), Page(chromium, pages / "empty.html")
        model.wait_for_canvas()
        empty.wait_for_canvas()
        # It plays: the animation clock runs on its own ...
        first_time = model.animation_time()
        model.page.wait_for_timeout(300)
        assert model.animation_time() != first_time
        # ... and loops: started 0.1 s before its end, half a second later it still runs, near its start.
        model.page.evaluate(f"() => viewer.animator.seek({DURATION - 0.1})")
        model.page.wait_for_timeout(500)
        assert model.page.evaluate("() => viewer.animator.actions.every(a => a.isRunning())")
        assert 0 <= model.animation_time() < DURATION - 0.1

        # Frames half an excitation period (3 Hz) apart look different; the same frame twice is the
        # same picture (so the difference is the motion, not rendering noise).
        model.page.evaluate("() => viewer.animator.pause()")
        shots = []
        for t in (1.0, 1.0 + 1 / 6, 1.0):
            model.page.evaluate(f"() => viewer.animator.seek({t})")
            model.page.wait_for_timeout(100)
            shots.append(model.screenshot())
        moving, still = changed_pixels(shots[0], shots[1]), changed_pixels(shots[0], shots[2])
        assert moving > 100 and still == 0, (moving, still)

        # It draws the model: the red MR-STMD mass is on screen; meshcat's empty scene has no such
        # pixels, so a page that drew nothing would fail here.
        blank = empty.screenshot()
        assert red_pixels(shots[0]) > 300, red_pixels(shots[0])
        assert red_pixels(blank) < 10, red_pixels(blank)
        assert model.errors == [] and empty.errors == [], model.errors + empty.errors


def save_screenshot(png: Path) -> None:
    """Writes a screenshot of the default scene for the docs (960 x 600), paused at the frame of the
    largest damper force in the last two seconds of a 6 s run."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        html = Path(folder) / "twin.html"
        motion = write_html(html, replace(DEFAULT_SCENARIO, duration=6.0))[1]
        late = motion.time >= motion.time[-1] - 2.0
        moment = motion.time[late][np.argmax(np.abs(motion.damper_force[late]))]
        with browser() as chromium:
            page = Page(chromium, html)
            page.page.set_viewport_size({"width": 960, "height": 600})
            page.wait_for_canvas()
            page.page.evaluate(f"() => {{ viewer.animator.pause(); viewer.animator.seek({moment}); }}")
            page.page.wait_for_timeout(500)
            page.page.screenshot(path=str(png))


if __name__ == "__main__":
    save_screenshot(Path(sys.argv[1]))
