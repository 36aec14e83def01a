"""Where the points of a study run: in this process, in a local process pool (the default:
one worker per core) or on a ``dask.distributed`` cluster.

Each executor maps a module-level function over point indices and yields the results in
the order they finish, keeping a bounded number of tasks in flight (so a crash loses at
most those). The function and its arguments are the same on every executor and each
point's computation depends only on the study file and the index, so every executor gives
the same numbers.

* :class:`InProcess`: one after the other, here; for debugging and small studies.
* :class:`ProcessPool`: :class:`concurrent.futures.ProcessPoolExecutor` with the
  ``forkserver`` start method (workers fork from a clean server that has imported
  eigengait once). If a worker process dies (killed, out of memory) the pool is rebuilt
  and the unfinished points are submitted again, up to ``max_restarts`` times. Workers
  end with their driver however it ends (a parent-death signal and a watchdog thread,
  see :func:`_watch_driver`); an interrupted driver (Ctrl-C, SIGTERM) terminates them.
* :class:`Dask`: a ``distributed.Client`` on ``scheduler`` (``tcp://HOST:PORT``, which
  must answer within a few seconds) or on a ``LocalCluster`` of ``n_workers``
  single-threaded worker processes that listens on ``127.0.0.1`` only, without a
  dashboard unless asked (then on a free port). Dask itself re-runs the tasks of a
  worker that died.

The process pool and a local Dask cluster start worker processes that import the main
script again (Python's ``forkserver``/``spawn``): a script that calls
:func:`~eigengait.studies.run_study` at its top level, outside
``if __name__ == "__main__":``, is refused with that advice before any worker starts
(:func:`check_main_guard`).
"""

from __future__ import annotations

import ast
import contextlib
import ctypes
import itertools
import logging
import multiprocessing as mp
import os
import signal
import socket
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from eigengait.errors import SimulationError
from eigengait.studies.spec import StudyError

EXECUTORS = ("local", "process", "dask")
MAX_WORKERS = 1024
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


class StudyInterruptedError(SimulationError):
    """The executor could not finish the study (workers kept dying, the cluster was
    lost); every finished point is stored and ``study resume`` continues."""


class InProcess:
    """Run every point in the calling process."""

    name = "local"
    workers = 1

    def __enter__(self) -> InProcess:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def map_unordered(self, fn: Callable[[int], Any], items: Iterable[int]) -> Iterator[Any]:
        for i in items:
            yield fn(i)


def worker_count(value: int | None, flag: str) -> int:
    """``value`` workers (``None``: one per core), checked: an integer from 1 to
    :data:`MAX_WORKERS` (0 does not mean "all cores")."""
    if value is None:
        return os.cpu_count() or 1
    if isinstance(value, bool) or not isinstance(value, int):
        raise StudyError(f"{flag}: expected a whole number of workers, got {value!r}")
    if not 1 <= value <= MAX_WORKERS:
        raise StudyError(
            f"{flag}: need 1 to {MAX_WORKERS} workers, got {value} (leave it out for one per core)"
        )
    return value


def _driver_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a killed driver not yet reaped is a zombie: dead)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] not in (b"Z", b"X")
    except FileNotFoundError:
        return False
    except OSError:  # no /proc: ask the kernel
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True


def _watch_driver(driver: int, interval: float = 0.5) -> None:
    """Initializer of every pool worker: the worker ends when its driver ``driver`` ends,
    however it ends (SIGKILL included). On Linux the kernel sends SIGKILL when the
    worker's parent (the forkserver) dies (``prctl(PR_SET_PDEATHSIG)``); on every platform
    a daemon thread checks the driver every ``interval`` seconds and exits the process."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):  # a libc without prctl
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(interval)
            if os.getppid() != parent or not _driver_alive(driver):
                os._exit(1)

    threading.Thread(target=watch, name="eigengait-driver-watch", daemon=True).start()


def _is_main_test(node: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either way round)."""
    if not (isinstance(node, ast.Compare) and len(node.ops) == 1):
        return False
    sides = [node.left, node.comparators[0]]
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    consts = [s.value for s in sides if isinstance(s, ast.Constant)]
    return isinstance(node.ops[0], ast.Eq) and names == ["__name__"] and consts == ["__main__"]


def check_main_guard(executor: str) -> None:
    """Refuse to start worker processes from the top level of a script that is not under
    ``if __name__ == "__main__":``: every worker would import the script again and start
    the study again (and die trying)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if not path or not path.endswith(".py"):
        return  # interactive, -c, a notebook: the workers do not re-import __main__
    frame = sys._getframe(1)
    while frame is not None and not (
        frame.f_code.co_name == "<module>" and frame.f_globals is vars(main)
    ):
        frame = frame.f_back
    if frame is None:
        return  # not called while the main script's top level runs
    try:
        tree = ast.parse(Path(path).read_text())
    except (OSError, SyntaxError, ValueError):
        return
    line = frame.f_lineno
    for node in ast.walk(tree):
        if not (isinstance(node, ast.If) and node.body and _is_main_test(node.test)):
            continue
        if node.body[0].lineno <= line <= (node.body[-1].end_lineno or 0):
            return  # the guarded branch (not its else)
    raise StudyError(
        f"the {executor} executor starts worker processes, which import {path} again; its"
        f" line {line} runs the study at the script's top level, so every worker would start"
        ' it again. Put the study under `if __name__ == "__main__":` (or use'
        ' executor="local", which runs in this process)'
    )


class ProcessPool:
    """A local process pool of ``workers`` processes (default: all cores)."""

    name = "process"

    def __init__(self, workers: int | None = None, *, max_restarts: int = 3) -> None:
        self.workers = worker_count(workers, "--workers")
        self.max_restarts = max_restarts
        self.restarts = 0
        self._pool: ProcessPoolExecutor | None = None

    def _start(self) -> ProcessPoolExecutor:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["eigengait.studies.runner"])
        return ProcessPoolExecutor(
            self.workers, mp_context=ctx, initializer=_watch_driver, initargs=(os.getpid(),)
        )

    def __enter__(self) -> ProcessPool:
        check_main_guard(self.name)
        self._pool = self._start()
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if self._pool is None:
            return
        if exc_type is not None:  # interrupted or failed: do not wait for running points
            self._terminate()
        self._pool.shutdown(wait=exc_type is None, cancel_futures=True)
        self._pool = None

    def _terminate(self) -> None:
        # ProcessPoolExecutor has no public way to stop running tasks before Python 3.14
        # (terminate_workers); its worker table is the documented-in-source _processes
        for proc in list(getattr(self._pool, "_processes", {}).values()):
            proc.terminate()

    def map_unordered(self, fn: Callable[[int], Any], items: Iterable[int]) -> Iterator[Any]:
        source = iter(items)
        pending: deque = deque()  # resubmissions after a crash, before new items
        inflight: dict = {}
        window = 4 * self.workers
        while True:
            while len(inflight) < window:
                if not pending:
                    pending.extend(itertools.islice(source, 1))
                    if not pending:
                        break
                i = pending[0]
                try:
                    inflight[self._pool.submit(fn, i)] = i
                except BrokenProcessPool:  # a worker died between two submissions
                    self._restart(pending, inflight)
                    continue
                pending.popleft()
            if not inflight:
                return
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                i = inflight.pop(fut)
                try:
                    result = fut.result()
                except BrokenProcessPool:
                    broken = True
                    pending.appendleft(i)
                    continue
                yield result
            if broken:
                self._restart(pending, inflight)

    def _restart(self, pending: deque, inflight: dict) -> None:
        self.restarts += 1
        if self.restarts > self.max_restarts:
            raise StudyInterruptedError(
                f"worker processes died {self.restarts} times; the finished points are "
                "stored: run `eigengait study resume DIR` to finish the study",
                status="workers_died",
            )
        logging.getLogger("eigengait.studies").warning(
            "a worker process died; restarting the pool (%d of %d)",
            self.restarts,
            self.max_restarts,
        )
        pending.extendleft(sorted(inflight.values(), reverse=True))
        inflight.clear()
        self._terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._start()


class Dask:
    """A ``dask.distributed`` cluster: an existing scheduler or a local one."""

    name = "dask"

    def __init__(
        self,
        scheduler: str | None = None,
        n_workers: int | None = None,
        *,
        dashboard: bool = False,
        timeout: float = 10.0,
    ) -> None:
        if scheduler is not None and n_workers is not None:
            raise StudyError("give either --scheduler or --dask-local, not both")
        if scheduler is not None and not scheduler.startswith(("tcp://", "tls://", "inproc://")):
            raise StudyError(f"--scheduler: expected tcp://HOST:PORT, got {scheduler!r}")
        if scheduler is not None and dashboard:
            raise StudyError("--dashboard: only for a local cluster (--dask-local)")
        self.scheduler = scheduler
        self.n_workers = worker_count(n_workers, "--dask-local")
        self.dashboard = dashboard
        self.timeout = timeout
        self.cluster = None
        self.client = None

    @property
    def workers(self) -> int:
        if self.client is None:
            return self.n_workers
        return max(1, len(self.client.scheduler_info(n_workers=-1).get("workers", {})))

    @property
    def address(self) -> str:
        return self.client.scheduler.address

    @property
    def dashboard_link(self) -> str | None:
        return self.client.dashboard_link if self.dashboard and self.client else None

    def __enter__(self) -> Dask:
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:  # pragma: no cover - dask is a dependency
            raise StudyError("the dask executor needs dask[distributed] installed") from err
        if self.scheduler is None:
            check_main_guard("dask")
            if self.dashboard:
                import importlib.util

                if importlib.util.find_spec("bokeh") is None:
                    raise StudyError(
                        "--dashboard: the Dask dashboard needs bokeh (pip install bokeh)"
                    )
            # the scheduler always serves HTTP (health, JSON): on a free loopback port, and
            # with the dashboard only when asked
            self.cluster = LocalCluster(
                n_workers=self.n_workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                scheduler_kwargs={"dashboard": self.dashboard},
                silence_logs=logging.ERROR,
            )
            self.client = Client(self.cluster)
        else:
            _check_reachable(self.scheduler, self.timeout)
            try:
                self.client = Client(self.scheduler, timeout=self.timeout)
            except (OSError, TimeoutError) as err:
                raise StudyError(
                    f"--scheduler: no Dask scheduler answered at {self.scheduler} within "
                    f"{self.timeout:g} s ({type(err).__name__}: {err})"
                ) from None
        return self

    def __exit__(self, *exc) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None

    def map_unordered(self, fn: Callable[[int], Any], items: Iterable[int]) -> Iterator[Any]:
        from distributed import as_completed

        source = iter(items)
        seq = as_completed(with_results=False)

        def submit() -> None:
            for i in itertools.islice(source, 1):
                seq.add(self.client.submit(fn, i, pure=False))

        for _ in range(4 * self.workers):
            submit()
        for fut in seq:
            try:
                result = fut.result()
            except Exception as err:  # KilledWorker after repeated worker deaths
                raise StudyInterruptedError(
                    f"dask could not run a point ({type(err).__name__}: {err}); the finished "
                    "points are stored: run `eigengait study resume DIR`",
                    status="workers_died",
                ) from err
            finally:
                fut.release()
            submit()
            yield result


def _check_reachable(address: str, timeout: float) -> None:
    """Fail at once, naming the address, when nothing listens at a ``tcp://`` scheduler
    (``distributed`` would retry until its timeout)."""
    if not address.startswith("tcp://"):
        return
    hostport = address.removeprefix("tcp://").rstrip("/")
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise StudyError(f"--scheduler: expected tcp://HOST:PORT, got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as err:
        raise StudyError(
            f"--scheduler: no Dask scheduler reachable at {address} ({err.strerror or err});"
            " check the address and that the scheduler runs"
        ) from None


def make_executor(
    executor: str | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    dashboard: bool = False,
):
    """The executor named ``executor`` (default ``process``; ``--scheduler`` and
    ``--dask-local`` imply ``dask``). ``dashboard``: a local Dask cluster serves its
    dashboard (on a free port, see ``StudyResult.dashboard``)."""
    if scheduler is not None or dask_local is not None:
        if executor not in (None, "dask"):
            raise StudyError(f"--scheduler/--dask-local need --executor dask, not {executor!r}")
        executor = "dask"
    executor = executor or "process"
    if dashboard and executor != "dask":
        raise StudyError(f"--dashboard: only for the dask executor, not {executor!r}")
    if executor == "local":
        if workers is not None:
            worker_count(workers, "--workers")
        return InProcess()
    if executor == "process":
        return ProcessPool(workers)
    if executor == "dask":
        n = dask_local if dask_local is not None else workers
        flag = "--dask-local" if dask_local is not None else "--workers"
        if n is not None:
            worker_count(n, flag)
        return Dask(scheduler, n, dashboard=dashboard)
    raise StudyError(f"--executor: unknown executor {executor!r}; choose {', '.join(EXECUTORS)}")


__all__ = [
    "EXECUTORS",
    "Dask",
    "InProcess",
    "ProcessPool",
    "StudyInterruptedError",
    "check_main_guard",
    "make_executor",
]
