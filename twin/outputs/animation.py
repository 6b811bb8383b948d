"""The defaults of ``twin view``'s animation (twin.outputs.view), apart from the drawing and its imports (mujoco,
the scenarios), so that the command line states them in its help without loading the engine."""

from __future__ import annotations

__all__ = ["DEFAULT_MAGNIFICATION", "DEFAULT_FRAME_RATE"]

#: Default magnification of every displacement and rotation in the animation [-].
DEFAULT_MAGNIFICATION = 10.0
#: Default animation frame rate [frames/s]; the 1 kHz run is sampled every 40 steps.
DEFAULT_FRAME_RATE = 25.0
