"""Importing xytable changes no environment variable; rendering without MUJOCO_GL or a display picks OSMesa
where it starts, and a user's MUJOCO_GL is left as it is."""

import os
import subprocess
import sys

CHECK = """
import os, sys
before = dict(os.environ)
import xytable
assert dict(os.environ) == before
import gymnasium, mujoco, numba  # what the libraries set themselves (gymnasium: PYGAME_HIDE_SUPPORT_PROMPT)
before = dict(os.environ)
from xytable.envs import XYTableEnv
XYTableEnv(plant="analytic")  # xytable's engine, laws and env loaded, a table built: still no change
assert dict(os.environ) == before, set(os.environ.items()) ^ set(before.items())
env = XYTableEnv(plant="analytic", render_mode="rgb_array", render_size=(48, 64))
env.reset(seed=0)
frame = env.render()
env.close()
print(frame.shape, int(frame.std() > 1), os.environ.get("MUJOCO_GL"))
"""


def _run(**env_changes: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    env.update({k: v for k, v in env_changes.items() if v is not None})
    return subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True, timeout=300)


def test_import_sets_nothing_and_rendering_picks_osmesa_headless():
    done = _run()
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["(48,", "64,", "3)", "1", "osmesa"]


def test_a_users_backend_is_kept():
    done = _run(MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[-1] == "osmesa"
