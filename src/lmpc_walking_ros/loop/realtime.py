"""The real-time set-up of the control thread and its process, ROS-free (docs/realtime.md).

Opt-in, as ros2_control's realtime_tools does it: each setting is applied when the system
permits it and otherwise refused with a reason (the caller logs a WARN and goes on; nothing
here raises on a refusal):

- ``realtime_priority``: SCHED_FIFO at that priority for the calling (control) thread, or the
  default scheduler (SCHED_OTHER) for 0;
- ``cpu_affinity``: the calling thread pinned to one CPU (-1: any CPU of the process);
- ``lock_memory``: ``mlockall(MCL_CURRENT | MCL_FUTURE)`` (ctypes on libc), no page faults on
  the control path; ``munlockall`` when turned off;
- ``cpu_dma_latency``: a PM QoS request on ``/dev/cpu_dma_latency`` (the CPUs' idle exit
  latency bound, in us; held while the file is open): 0 keeps idle CPUs polling instead of
  halting, so the control thread wakes on a CPU whose caches the halt (a VM's vCPU exit, a
  deep C-state) did not turn cold; -1 leaves the system's own. Process-wide (it binds every
  CPU), and given back on deactivate (:func:`release_cpu_latency`);
- ``blas_threads``: the BLAS and OpenMP thread pools of the process limited (threadpoolctl);
  0 leaves the libraries' own default. The walking QP's products are far too small to gain
  from threads, and an idle BLAS worker spins on the other core after each call;
- ``gc_control``: the garbage collector's automatic collections off; what ``configure``
  allocated is frozen (``gc.freeze``), and the loop collects between ticks
  (:meth:`Collector.after_tick`, after the references are out) with CPython's own
  generational thresholds.

Thread settings apply to the calling thread: call :func:`apply` from the thread that runs the
ticks.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import gc
import os
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

MCL_CURRENT, MCL_FUTURE = 1, 2  # <sys/mman.h> on Linux

# what a refusal tells the user (docs/realtime.md has the details)
GRANT = {
    'realtime_priority': 'grant it with an rtprio limit (limits.conf: "<user> - rtprio 98") '
                         'or CAP_SYS_NICE (setcap cap_sys_nice+ep on the interpreter)',
    'lock_memory': 'grant it with a memlock limit (limits.conf: "<user> - memlock '
                   'unlimited") or CAP_IPC_LOCK (setcap cap_ipc_lock+ep on the interpreter)',
    'cpu_affinity': 'the CPU must be one the process may run on (taskset, cgroup cpuset)',
    'blas_threads': 'install threadpoolctl (a dependency of the package)',
    'cpu_dma_latency': 'grant it with write access to /dev/cpu_dma_latency (a udev rule, e.g. '
                       'KERNEL=="cpu_dma_latency", GROUP="realtime", MODE="0660") or run as '
                       'root',
}
CPU_DMA_LATENCY = '/dev/cpu_dma_latency'  # the kernel's PM QoS device (pm_qos_interface)
# the parameters this module applies, in the order it applies them
NAMES = ('blas_threads', 'lock_memory', 'cpu_dma_latency', 'cpu_affinity', 'realtime_priority',
         'gc_control')


@dataclass(frozen=True)
class Outcome:
    """What became of one setting: applied (``ok``) or refused, and the sentence to log."""

    name: str
    ok: bool
    text: str


def _refused(name: str, what: str, exc: BaseException | str) -> Outcome:
    reason = exc if isinstance(exc, str) else (os.strerror(exc.errno) if getattr(
        exc, 'errno', None) else str(exc))
    return Outcome(name, False, f'{name}: {what} refused ({reason}); {GRANT[name]}')


# -- the control thread --------------------------------------------------------------------

def set_priority(priority: int) -> Outcome:
    """SCHED_FIFO at ``priority`` (1-99) for the calling thread; 0: SCHED_OTHER."""
    name = 'realtime_priority'
    try:
        if priority > 0:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            return Outcome(name, True, f'{name}: control thread on SCHED_FIFO, priority '
                           f'{priority}')
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return Outcome(name, True, f'{name}: control thread on the default scheduler')
    except (OSError, ValueError) as exc:
        return _refused(name, f'SCHED_FIFO priority {priority}', exc)


def set_affinity(cpu: int) -> Outcome:
    """The calling thread on CPU ``cpu`` alone; -1: every CPU the process may use."""
    name = 'cpu_affinity'
    try:
        if cpu < 0:
            allowed = os.sched_getaffinity(os.getpid())  # the process's (main thread's) set
            os.sched_setaffinity(0, allowed)
            return Outcome(name, True, f'{name}: control thread on any CPU')
        os.sched_setaffinity(0, {cpu})
        return Outcome(name, True, f'{name}: control thread pinned to CPU {cpu}')
    except (OSError, ValueError) as exc:
        return _refused(name, f'CPU {cpu}', exc)


# -- the process ---------------------------------------------------------------------------

def _libc() -> Any:
    return ctypes.CDLL(ctypes.util.find_library('c') or None, use_errno=True)


def lock_memory(on: bool, libc: Any = None) -> Outcome:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)`` (``on``) or ``munlockall``."""
    name = 'lock_memory'
    try:
        libc = libc or _libc()
        rc = libc.mlockall(MCL_CURRENT | MCL_FUTURE) if on else libc.munlockall()
    except (OSError, AttributeError) as exc:
        return _refused(name, 'mlockall', exc)
    if rc != 0:
        err = ctypes.get_errno() or errno.EPERM
        return _refused(name, 'mlockall' if on else 'munlockall', os.strerror(err))
    return Outcome(name, True, f'{name}: process memory locked (mlockall)' if on
                   else f'{name}: process memory unlocked')


_latency_fd: int | None = None  # the open /dev/cpu_dma_latency (the request lasts while open)


def set_cpu_latency(microseconds: int, device: str | None = None) -> Outcome:
    """Ask the kernel to keep every CPU's idle exit latency at most ``microseconds`` (0: idle
    CPUs poll) for as long as the process holds the request; -1: the request given back."""
    global _latency_fd
    name = 'cpu_dma_latency'
    if microseconds < 0:
        release_cpu_latency()
        return Outcome(name, True, f"{name}: the system's own idle states")
    try:
        fd = _latency_fd if _latency_fd is not None else os.open(device or CPU_DMA_LATENCY,
                                                                 os.O_WRONLY)
        _latency_fd = fd
        # a binary s32 (the kernel also reads ASCII hex): the new bound replaces the old one
        os.write(fd, struct.pack('=i', microseconds))
    except OSError as exc:
        release_cpu_latency()
        return _refused(name, f'{microseconds} us', exc)
    what = ': idle CPUs poll instead of halting' if microseconds == 0 else ''
    return Outcome(name, True, f'{name}: {microseconds} us in force{what}')


def release_cpu_latency() -> None:
    """Give back the request of :func:`set_cpu_latency` (closing the device ends it)."""
    global _latency_fd
    if _latency_fd is not None:
        fd, _latency_fd = _latency_fd, None
        os.close(fd)


def cpu_latency_held() -> bool:
    return _latency_fd is not None


_limiter: Any = None  # threadpoolctl's limiter in force (kept so that a later call replaces it)
_limited_to = 0  # the limit it set (0: none)


def limit_blas_threads(threads: int) -> Outcome:
    """BLAS and OpenMP pools of the process limited to ``threads``; 0: their defaults."""
    global _limiter, _limited_to
    name = 'blas_threads'
    try:
        from threadpoolctl import threadpool_info, threadpool_limits
    except ImportError as exc:
        return _refused(name, f'{threads} threads', exc)
    if threads > 0 and threads == _limited_to:
        return Outcome(name, True, f'{name}: {threads} (in force)')
    if _limiter is not None:
        _limiter.restore_original_limits()
        _limiter, _limited_to = None, 0
    if threads <= 0:
        return Outcome(name, True, f"{name}: the libraries' defaults")
    _limiter, _limited_to = threadpool_limits(limits=threads), threads
    pools = ', '.join(sorted({f'{i["internal_api"]} {i["num_threads"]}'
                              for i in threadpool_info()})) or 'none loaded'
    return Outcome(name, True, f'{name}: {threads} (pools: {pools})')


def blas_threads_in_force() -> dict[str, int]:
    """Threads of each BLAS/OpenMP library loaded ('filename': threads)."""
    from threadpoolctl import threadpool_info
    return {os.path.basename(i['filepath']): int(i['num_threads']) for i in threadpool_info()}


# -- the garbage collector -----------------------------------------------------------------

class Collector:
    """Collections between ticks instead of inside them (``gc_control``).

    ``start`` collects once, freezes every object alive (what configure built: they are never
    scanned again) and turns automatic collection off; ``after_tick`` runs the collection
    CPython would have run by now, at a point the caller chooses: CPython's rule
    (``collect_generations`` in gcmodule.c): the oldest generation whose count passed its
    threshold, a full collection only once the objects that reached the oldest generation
    since the last full one are a quarter of those it kept. ``stop`` turns automatic
    collection back on.
    """

    def __init__(self) -> None:
        self.running = False
        self.collections = [0, 0, 0]
        self._long_lived = 0  # objects in the oldest generation after the last full collection

    def start(self) -> None:
        """(Idempotent: a running collector is left as it is.)"""
        if self.running:
            return
        gc.collect()
        gc.freeze()
        gc.disable()
        self._long_lived = 0
        self.running = True

    def stop(self) -> None:
        if self.running:
            gc.enable()
            self.running = False

    def after_tick(self) -> float:
        """Collect what is due; returns the time it took [s] (0.0 when nothing was)."""
        if not self.running:
            return 0.0
        counts, thresholds = gc.get_count(), gc.get_threshold()
        if counts[0] <= thresholds[0]:
            return 0.0
        started = time.perf_counter()
        generation = 0
        if counts[1] > thresholds[1]:
            generation = 1
            if counts[2] > thresholds[2]:
                pending = len(gc.get_objects(2)) - self._long_lived
                if pending >= self._long_lived / 4:
                    generation = 2
        gc.collect(generation)
        if generation == 2:
            self._long_lived = len(gc.get_objects(2))
        self.collections[generation] += 1
        return time.perf_counter() - started


# -- all of them ---------------------------------------------------------------------------

def apply(values: dict[str, Any], collector: Collector,
          changed: frozenset[str] | None = None) -> list[Outcome]:
    """Apply the real-time settings in ``values`` (by parameter name; ``changed``: only
    those) from the control thread; one :class:`Outcome` per setting applied or refused."""
    steps: dict[str, Callable[[], Outcome]] = {
        'blas_threads': lambda: limit_blas_threads(int(values['blas_threads'])),
        'lock_memory': lambda: lock_memory(bool(values['lock_memory'])),
        'cpu_dma_latency': lambda: set_cpu_latency(int(values['cpu_dma_latency'])),
        'cpu_affinity': lambda: set_affinity(int(values['cpu_affinity'])),
        'realtime_priority': lambda: set_priority(int(values['realtime_priority'])),
        'gc_control': lambda: _gc(bool(values['gc_control']), collector),
    }
    return [steps[n]() for n in NAMES if changed is None or n in changed]


def _gc(on: bool, collector: Collector) -> Outcome:
    if on:
        collector.start()
        return Outcome('gc_control', True, 'gc_control: objects frozen, collections between '
                       'ticks')
    collector.stop()
    return Outcome('gc_control', True, 'gc_control: automatic collections')
