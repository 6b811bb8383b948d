"""Ending cleanly on SIGTERM and SIGHUP, and worker processes that never outlive the command.

* :func:`termination_as_interrupt` turns SIGTERM and SIGHUP (a terminal that goes away) into a
  :class:`Terminated` exception, a ``KeyboardInterrupt``, in the main thread, so the paths that clean
  up after Ctrl-C run for them too: a staging folder is removed, finished sweep points are kept.
* :func:`worker_pool` is a ``ProcessPoolExecutor`` whose workers are terminated (not waited for) when
  the block ends by an exception or an interruption, and whose workers end by themselves when the
  process that started the pool dies without cleaning up (SIGKILL): on Linux by
  ``prctl(PR_SET_PDEATHSIG)`` when it is their parent, and by a watchdog thread on its pid otherwise
  (a forkserver's workers are the forkserver's children). A forkserver and multiprocessing's resource
  tracker end by themselves once the workers and the main process are gone (they read pipes that
  every one of them holds open).
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sys
import _thread
import threading
import time
from pathlib import Path
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import resource_tracker
import ctypes

__all__ = ["TERMINATION_SIGNALS", "Terminated", "termination_as_interrupt", "terminating", "worker_pool",
           "stop_pool", "die_with_parent", "quiet_abandoned_starts", "alive"]

TERMINATION_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
# How long the workers of an interrupted pool get to end after SIGTERM before they are killed.
STOP_TIMEOUT_S = 5.0
_active = None  # the list of the innermost termination_as_interrupt block, while one is active


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP received; ``signum`` says which (a command exits with 128 + signum)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def termination_as_interrupt():
    """Within the block, SIGTERM and SIGHUP raise :class:`Terminated` in the main thread; the previous
    handlers are restored afterwards. Yields a list that receives the number of each signal caught.

    Only the first signal raises: more of them while the block unwinds (a supervisor that repeats its
    SIGTERM) are recorded and otherwise ignored, so the cleanup, which is bounded, is not cut short.
    Outside the main thread (where Python cannot install handlers) it does nothing; nested in another
    one (``twin view`` serving from the command line), it shares the outer one's handlers and list.
    """
    global _active
    if _active is not None:
        yield _active
        return
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    lost = []  # a Terminated that a ctypes callback swallowed (see below), to be raised again

    def handler(signum, frame):
        if lost:  # the re-delivery of a swallowed interruption (lost_interruption)
            lost.clear()
            raise Terminated(received[0])
        received.append(signum)
        if len(received) == 1:
            raise Terminated(signum)

    # A signal that arrives while Python code runs inside a ctypes callback (numba's object-cache notifications
    # while it compiles, on a first run) raises Terminated there, and ctypes only reports it as unraisable: the
    # interruption would be lost and the command run on. The hook drops that report and delivers the signal to
    # the main thread again, 50 ms later from a timer thread (from the hook itself the handler would run in the
    # hook, where a raise is ignored too), whose handler then raises it where it can propagate (another callback
    # swallowing it starts the same again).
    passed_on = sys.unraisablehook

    def lost_interruption(unraisable):
        if isinstance(unraisable.exc_value, Terminated) and received:
            lost.append(True)
            timer = threading.Timer(0.05, _thread.interrupt_main, (received[0],))
            timer.daemon = True
            timer.start()
            return
        passed_on(unraisable)

    previous = {}
    try:
        for signum in TERMINATION_SIGNALS:
            previous[signum] = signal.signal(signum, handler)
        sys.unraisablehook = lost_interruption
        _active = received
        yield received
    finally:
        _active = None
        if sys.unraisablehook is lost_interruption:
            sys.unraisablehook = passed_on
        for signum, old in previous.items():
            signal.signal(signum, old)


def terminating() -> bool:
    """True once a :func:`termination_as_interrupt` block that is still active has caught a signal: an
    error raised then is most likely the interruption in disguise (pybind11, MuJoCo's bindings, reports a
    ``KeyboardInterrupt`` raised while it converts an argument as a ``TypeError``)."""
    return bool(_active)


def _set_parent_death_signal() -> None:
    """Linux: asks the kernel to SIGKILL this process when its parent (the thread that forked it) ends."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def _watch(pid: int) -> None:
    """Kills this process as soon as process ``pid`` ends (a pidfd where available, else polling)."""
    try:
        descriptor = os.pidfd_open(pid)
    except (AttributeError, OSError):
        descriptor = None
    if descriptor is not None:
        select.select([descriptor], [], [])
    else:
        while True:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            except PermissionError:
                pass
            time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGKILL)


def die_with_parent(owner: int) -> None:
    """Worker initializer: the worker ends when process ``owner`` (the one that started the pool) ends.

    Also gives SIGTERM and SIGHUP back their default action (a forked worker inherits the owner's
    :func:`termination_as_interrupt` handlers, which would turn :func:`stop_pool`'s SIGTERM into an
    exception the worker reports and survives)."""
    for signum in TERMINATION_SIGNALS:
        signal.signal(signum, signal.SIG_DFL)
    if os.getppid() == owner:
        _set_parent_death_signal()  # immediate, by the kernel; the watchdog covers a forkserver's workers
    threading.Thread(target=_watch, args=(owner,), daemon=True, name="twin-owner-watchdog").start()
    if not alive(owner):  # it ended before the watch began
        os.kill(os.getpid(), signal.SIGKILL)


def _abandoned_start(error: BaseException, traceback) -> bool:
    """True for the error of a worker that a forkserver forked for a pool that was stopped meanwhile: reading its
    start-up data, it finds the pool's semaphores already removed (FileNotFoundError in SemLock.__setstate__)."""
    if not isinstance(error, FileNotFoundError) or traceback is None:
        return False
    while traceback.tb_next is not None:
        traceback = traceback.tb_next
    code = traceback.tb_frame.f_code
    return code.co_name == "__setstate__" and Path(code.co_filename).parts[-2:] == ("multiprocessing",
                                                                                   "synchronize.py")


def quiet_abandoned_starts() -> None:
    """Makes this process's ``sys.excepthook`` silent for :func:`_abandoned_start` errors (every other one
    is reported as before). For a forkserver, which reports a forked worker's error by ``sys.excepthook``: an
    interruption (Ctrl-C, SIGTERM) in the first seconds of a sweep stops the pool while the forkserver still
    forks workers for it, and each of them would print a traceback of that error, although it has nothing left
    to do and ends with the command (twin.engine.forkserver_start installs this in the forkserver)."""
    passed_on = sys.excepthook

    def hook(kind, error, traceback):
        if not _abandoned_start(error, traceback):
            passed_on(kind, error, traceback)

    sys.excepthook = hook


def alive(pid: int) -> bool:
    """True while process ``pid`` exists (also one of another user's)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def _start_resource_tracker() -> None:
    """Starts multiprocessing's resource tracker (if it is not running) with SIGHUP ignored.

    It ignores SIGINT and SIGTERM itself but not SIGHUP: a closed terminal (SIGHUP to the whole process
    group) would kill it, and the one relaunched in its place prints a traceback for every semaphore it
    is asked to forget. It still ends by itself once every process holding its pipe has ended."""
    if not hasattr(signal, "SIGHUP") or threading.current_thread() is not threading.main_thread():
        return
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # inherited through fork and exec
    try:
        resource_tracker.ensure_running()
    finally:
        signal.signal(signal.SIGHUP, previous)


def stop_pool(pool: ProcessPoolExecutor, timeout: float = STOP_TIMEOUT_S) -> None:
    """Cancels the pending work of ``pool`` and ends its workers: SIGTERM, then SIGKILL after ``timeout``."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # the executor's own record
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            process.terminate()
    deadline = time.monotonic() + timeout
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join(1.0)


@contextlib.contextmanager
def worker_pool(max_workers: int, mp_context=None):
    """A ``ProcessPoolExecutor`` whose workers end with this process (see :func:`die_with_parent`):
    on leaving the block normally it waits for the work; on an exception or an interruption it cancels
    what is pending and terminates the workers (:func:`stop_pool`) instead of waiting for them."""
    if mp_context is not None and mp_context.get_start_method() != "fork":
        _start_resource_tracker()
    pool = ProcessPoolExecutor(max_workers=max_workers, mp_context=mp_context, initializer=die_with_parent,
                               initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)
