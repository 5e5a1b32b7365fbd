"""Import robosuite quietly and with writable caches.

robosuite warns at import time when it finds no `robosuite.macros_private` module, and numba
caches its JIT output next to robosuite's sources (site-packages may be read-only). Both are
handled here, once, without touching site-packages: every module of maple-rl that needs robosuite
imports it through `import_robosuite()`.
"""

from __future__ import annotations

import logging
import os
import sys
import types
from pathlib import Path
from typing import Any

# Settings robosuite reads from its private macro module.
PRIVATE_MACROS = {
    "IMAGE_CONVENTION": "opencv",  # frames come out the right way up
    "CONSOLE_LOGGING_LEVEL": "ERROR",  # hides optional-robot and mink notices
    "MUJOCO_GPU_RENDERING": False,
}


def cache_dir() -> Path:
    """maple-rl's cache folder (numba cache, trained gesture models), created on demand."""
    root = Path(os.environ.get("MAPLE_RL_CACHE", Path.home() / ".cache" / "maple-rl"))
    root.mkdir(parents=True, exist_ok=True)
    return root


def numba_cache_dir() -> Path:
    """Where numba caches the kernels: NUMBA_CACHE_DIR, else the cache folder's numba/ (set on import)."""
    return Path(os.environ.get("NUMBA_CACHE_DIR", cache_dir() / "numba"))


def import_robosuite() -> Any:
    """Return the `robosuite` module, imported with private macros and a writable numba cache."""
    if "robosuite" in sys.modules:
        return sys.modules["robosuite"]
    os.environ["NUMBA_CACHE_DIR"] = str(numba_cache_dir())
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
    macros = types.ModuleType("robosuite.macros_private")
    macros.__dict__.update(PRIVATE_MACROS)
    sys.modules["robosuite.macros_private"] = macros
    import robosuite

    logging.getLogger("robosuite_logs").setLevel(logging.ERROR)
    return robosuite
