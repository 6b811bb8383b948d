"""``twin paper`` writes DIR/index.html: every figure with a caption, the claims, the parameters and the
animation, and the page opens from disk in a browser with no errors and shows its images.

The report is built by the real pipeline (:func:`twin.studies.paper.run_paper`) on the modal plant, with
every curve cut to one grid point, 3.0 Hz, and a one-second dwell: the numbers are real simulations,
only too short to be steady, which is all a test of the report needs.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace
from html.parser import HTMLParser

import numpy as np
import pytest

from _browser import Page, browser, require_browser
from twin.studies import paper
from twin.engine.stepped_sine import SteadyStateCriterion
from twin.outputs.report import CAPTIONS, curve_file, read_curve

_SHORT = SteadyStateCriterion(block_duration=0.5, window_blocks=2, min_dwell=1.0, max_dwell=1.2)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    full_jobs = paper.curve_jobs
    out = tmp_path_factory.mktemp("paper") / "paper"
    patch = pytest.MonkeyPatch()
    patch.setattr(paper, "curve_jobs", lambda run: {key: replace(job, fmin=3.0, fmax=3.05, df=0.1, criterion=_SHORT)
                                                    for key, job in full_jobs(run).items()})
    try:
        summary = paper.run_paper(out, paper.PaperRun(quick=True, plant="modal", workers=2), verbose=False)
    finally:
        patch.undo()
    return out, summary


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.captions, self.links, self.frames, self.cells = [], [], [], [], []
        self._in = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag == "a":
            self.links.append(attrs["href"])
        elif tag == "iframe":
            self.frames.append(attrs["src"])
        self._in = tag

    def handle_data(self, data):
        if self._in == "figcaption":
            self.captions.append(data)
        elif self._in == "td":
            self.cells.append(data)

    def handle_endtag(self, tag):
        self._in = None


def test_index_shows_every_figure_with_its_caption_the_claims_and_parameters(report):
    out, summary = report
    page = _Page()
    page.feed((out / "index.html").read_text())
    pngs = sorted(p.name for p in out.glob("*.png"))
    # The paper's figures and the report's own: FRF with references, time histories, tracking, loop.
    assert {"fig8_frf.png", "fig9_equivalent.png", "fig10_loops.png", "fig11_residual_force.png",
            "fig_frf_references.png", "fig_time_histories.png", "fig_force_tracking.png",
            "fig_run_loop.png"} <= set(pngs)
    assert sorted(page.images) == pngs
    assert [c for c in page.captions] == [CAPTIONS[name] for name in page.images]
    # Claims: every claim of summary.json, word for word, with the twin's number.
    stored = json.loads((out / "summary.json").read_text())
    for claim in stored["claims"]:
        assert claim["claim"] in page.cells and str(claim["twin"]) in page.cells
    assert "modal_stiffness" in page.cells and "Den Hartog damping c2 [N s/m]" in page.cells
    # The animation beside it, linked and embedded relatively (the folder can move).
    assert page.frames == ["animation.html"] and "animation.html" in page.links
    assert (out / "animation.html").stat().st_size > 500_000  # three.js inlined: plays offline
    assert not re.search(r"<script[^>]+src=", (out / "animation.html").read_text())


def test_curve_csv_round_trips_into_the_frf_it_came_from(report):
    out, summary = report
    key = next(k for k in summary["curves"] if k.startswith("C2 beta=0.7 F0=2"))
    result = read_curve(out / "curves" / curve_file(key))
    ratio = result.column("amplitude_ratio")
    assert len(ratio) == 1 and np.all(ratio > 0)
    assert summary["curves"][key]["max_amplitude_ratio"] >= ratio.max() * (1 - 1e-9)


def test_index_opens_from_disk_without_errors_and_shows_its_images(report):
    require_browser()
    out, _ = report
    with browser() as chromium:
        page = Page(chromium, out / "index.html")
        page.page.wait_for_load_state("load")
        images = page.page.evaluate("() => Array.from(document.images).map(i => [i.complete, i.naturalWidth])")
        assert len(images) >= 8 and all(complete and width > 0 for complete, width in images), images
        frame = page.page.frame_locator("iframe")
        frame.locator("canvas").wait_for(timeout=20_000)  # the embedded animation draws too
        assert page.errors == [], page.errors
