"""Headless Debian Chromium through Playwright, for the page tests.

The browser is the system's ``chromium`` (``apt-get install -y chromium``), launched by Playwright
with ``executable_path``, so no browser download is needed. WebGL runs on SwiftShader.
"""

from __future__ import annotations

import contextlib
import io
import shutil
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 640, "height": 480}


def require_browser():
    """Skips the calling test when Chromium or Playwright is missing, saying how to install them."""
    if not Path(CHROMIUM).exists():
        pytest.skip("Debian chromium is not installed (apt-get install -y chromium)")
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install -e '.[test]')")


@contextlib.contextmanager
def browser():
    """Yields a headless Chromium browser."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            yield chromium
        finally:
            chromium.close()


class Page:
    """An opened page file with its page errors and console errors collected."""

    def __init__(self, chromium, path: Path):
        self.page = chromium.new_page(viewport=VIEWPORT)
        self.errors: list[str] = []
        self.page.on("pageerror", lambda error: self.errors.append(f"page error: {error}"))
        self.page.on("console", lambda message: self.errors.append(f"console error: {message.text}")
                     if message.type == "error" else None)
        self.page.goto(Path(path).resolve().as_uri())

    def wait_for_canvas(self) -> None:
        """Waits until meshcat has made its WebGL canvas."""
        self.page.wait_for_function("() => document.querySelector('canvas') !== null")

    def screenshot(self) -> np.ndarray:
        """Returns the page as an RGB array (height, width, 3)."""
        from PIL import Image

        return np.asarray(Image.open(io.BytesIO(self.page.screenshot())).convert("RGB")).astype(int)

    def animation_time(self) -> float:
        """Returns the time of meshcat's animation [s]."""
        return float(self.page.evaluate("() => Math.max(...viewer.animator.actions.map(a => a.time))"))


def red_pixels(image: np.ndarray) -> int:
    """Returns how many pixels are clearly red (the MR-STMD mass, and the cantilever under force).
    meshcat's own scene (background, grid, axes) has none."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.sum((r > 100) & (r > 2 * g) & (r > 2 * b)))


def changed_pixels(image: np.ndarray, other: np.ndarray, threshold: int = 30) -> int:
    """Returns how many pixels differ by more than ``threshold`` levels in some channel."""
    return int(np.sum(np.abs(image - other).max(axis=-1) > threshold))
