"""The one place that imports PyBullet. Its C code prints "pybullet build time: ..." at import (to
stdout or stderr, depending on the build), which would break ``--json -`` and clutter every
command's output. The first import here runs with file descriptors 1 and 2 pointed at /dev/null
(C's stdio buffers are flushed before they are restored); an import error is still raised."""

from __future__ import annotations

import ctypes
import os
import sys


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library handle (e.g. on some Windows builds)
        pass


def _import_quietly():
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        import pybullet
    finally:
        _flush_c_stdio()
        for fd, copy in zip((1, 2), saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)
    return pybullet


#: The ``pybullet`` module (``from delta_gym.device.bullet import pb``).
pb = _import_quietly()
