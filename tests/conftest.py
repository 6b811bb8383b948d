"""Test configuration: no rendering backend is needed by these tests."""

import os

# dm_control picks its OpenGL backend at import; the physics tests never render.
os.environ.setdefault("MUJOCO_GL", "disable")
