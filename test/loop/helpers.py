"""The loop tests' shared helpers (``from loop.helpers import ...``): a call run in a thread of
its own (thread settings leave the test's thread alone), the system's own refusal (EPERM),
and a libc stand-in whose mlockall refuses."""

from __future__ import annotations

import ctypes
import errno
import os
import threading

from lmpc_walking_ros.loop import realtime


def in_thread(fn):
    out = []
    t = threading.Thread(target=lambda: out.append(fn()))
    t.start()
    t.join()
    return out[0]


def eperm(*args, **kwargs):
    raise PermissionError(errno.EPERM, os.strerror(errno.EPERM))


class Libc:
    """libc's mlockall/munlockall failing as an unprivileged process's do (EPERM)."""

    def mlockall(self, flags: int) -> int:
        assert flags == realtime.MCL_CURRENT | realtime.MCL_FUTURE
        ctypes.set_errno(errno.EPERM)
        return -1

    def munlockall(self) -> int:
        return 0
