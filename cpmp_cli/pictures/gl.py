"""Which OpenGL back-end MuJoCo's offscreen renderer gets, chosen before MuJoCo is imported.

MuJoCo binds its GL context class (and PyOpenGL its platform) when it is first
imported, from ``MUJOCO_GL``; a process cannot switch afterwards. Machines
without a display need ``egl`` (libEGL + Mesa) or ``osmesa`` (libOSMesa), so
``choose_backend`` tries a tiny render with each in a child process and sets
the environment of this one for the first that works. This module imports
nothing that imports MuJoCo.
"""

from __future__ import annotations

import os
import subprocess
import sys

from cpmp_cli.errors import ToolFailedError

BACKENDS = ("egl", "osmesa")  # tried in this order when MUJOCO_GL is not set

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 16, 16)\n"
    "r.update_scene(mujoco.MjData(m))\n"
    "assert r.render().shape == (16, 16, 3)\n"
    "r.close()\n"
)


def backend_environment(backend: str) -> dict[str, str]:
    """The variables that select ``backend`` for MuJoCo and PyOpenGL."""
    return {"MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}


def probe(backend: str, timeout: float = 60.0) -> str:
    """'' when a child process can render with ``backend``, else the reason (its last error line)."""
    env = {**os.environ, **backend_environment(backend)}
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{type(exc).__name__}: {exc}"
    if done.returncode == 0:
        return ""
    lines = [line for line in done.stderr.strip().splitlines() if line.strip()]
    return lines[-1] if lines else f"exit code {done.returncode}"


def choose_backend() -> str:
    """Set ``MUJOCO_GL`` for this process (unless the user did) and return the back-end's name.

    Raises ToolFailedError when no back-end renders, naming what each said.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    if "mujoco" in sys.modules:
        raise ToolFailedError(
            "MuJoCo was imported before a GL back-end was chosen; set MUJOCO_GL=egl (or osmesa) and rerun"
        )
    reasons = []
    for backend in BACKENDS:
        reason = probe(backend)
        if not reason:
            os.environ.update(backend_environment(backend))
            return backend
        reasons.append(f"{backend}: {reason}")
    raise ToolFailedError(
        "no offscreen OpenGL for MuJoCo (" + "; ".join(reasons) + "); install libegl1 and libgl1-mesa-dri, "
        "or libosmesa6, or set MUJOCO_GL"
    )
