"""``twin view``: watch a scenario on the MuJoCo twin, live in meshcat, as a self-contained page (``--html``)
or as a rendered clip (``--video``); the drawing is :mod:`twin.outputs.view`, the clip :mod:`twin.outputs.video`."""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

from twin.outputs.video import check_video_path, write_video
from twin.outputs.view import resolve_scenario, serve, write_html
from twin.plant.parameters import ParameterError, require_finite

__all__ = ["view_command"]


def view_command(args) -> int:
    """``twin view``: the scenario live in meshcat, as a page (--html) or as a clip (--video)."""
    for option, value in (("--html", args.html), ("--video", getattr(args, "video", None))):
        if value is not None and not value.strip():  # not "no file": an empty name would start the live server
            raise ParameterError(f"{option} {value!r} is empty; allowed: a file name, e.g. {option} "
                                 f"out/view.{'html' if option == '--html' else 'mp4'}")
    scenario = resolve_scenario(args.scenario)
    if args.duration is not None:
        scenario = replace(scenario, duration=args.duration)
    require_finite("magnification", args.magnification, minimum=0, maximum=1e4)
    if getattr(args, "video", None):  # twin/outputs/video.py: a rendered clip (MuJoCo offscreen)
        check_video_path(args.video)
        start = time.perf_counter()
        frames, seconds = write_video(args.video, scenario, args.magnification)
        print(f"twin view: {scenario.description}; x{args.magnification:g}; {frames} frames ({seconds:.1f} s) in "
              f"{time.perf_counter() - start:.1f} s -> {args.video}")
        if not args.html:
            return 0
    if args.html:
        start = time.perf_counter()
        write_html(Path(args.html), scenario, args.magnification)
        size = Path(args.html).stat().st_size / 1e6
        print(f"twin view: {scenario.description}; x{args.magnification:g}; {size:.1f} MB in "
              f"{time.perf_counter() - start:.1f} s -> {args.html}")
        return 0
    try:
        serve(scenario, args.magnification)
    except KeyboardInterrupt:
        print("twin view: stopped (no meshcat server left running)", file=sys.stderr)
    return 0
