"""``twin view``: watch a scenario on the MuJoCo twin, live in meshcat, as a self-contained page (``--html``)
or as a rendered clip (``--video``); the drawing is :mod:`twin.outputs.view`, the clip :mod:`twin.outputs.video`."""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

from twin.outputs.video import check_video_path, write_video
from twin.outputs.view import DEFAULT_MAGNIFICATION, resolve_scenario, serve, write_html
from twin.plant.parameters import ParameterError, require_finite

__all__ = ["add_view_parser"]


def _view(args) -> int:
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


def add_view_parser(commands) -> None:
    """Adds ``twin view`` to the CLI's subcommands."""
    view = commands.add_parser("view", help="watch a run in meshcat (live, or --html FILE for a self-contained page)")
    view.add_argument("scenario", nargs="?", default=None,
                      help="scenario name or file (default: the built-in 'default': nominal bridge, C2 at damping "
                           "gain 0.7, F0 = 2 N, ideal damper, Fw = 230 N at 3.0 Hz, 10 s)")
    view.add_argument("--html", default=None, metavar="FILE",
                      help="write a self-contained HTML animation that plays offline and loops, instead of serving")
    view.add_argument("--video", default=None, metavar="FILE",
                      help="write a rendered clip, FILE.mp4 (needs imageio-ffmpeg) or FILE.gif, from the MR-STMD "
                           "close-up camera (offscreen: run with MUJOCO_GL=egl on a machine without a display)")
    view.add_argument("--magnification", type=float, default=DEFAULT_MAGNIFICATION,
                      help=f"factor on every displacement and rotation (default {DEFAULT_MAGNIFICATION:g})")
    view.add_argument("--duration", type=float, default=None, help="simulated time [s] (default: the scenario's)")
    view.set_defaults(handler=_view)
