"""The independent runs of an experiment (seeds, letter counts, models, gain grids, noise levels)
through one :class:`concurrent.futures.Executor`, chosen by a :class:`SweepSpec`:

- ``jobs=1`` (the default, reproducible timing): every run in this process, one after the other;
- ``jobs=N`` (``0``: every core): N local worker processes (spawned, one BLAS thread each);
- ``dask=ADDRESS``: the workers of a Dask distributed scheduler (``pcaif experiment NAME --dask
  tcp://host:8786``), so a lab's cluster runs the same command.

A run is a :class:`Run`: a label, a picklable module-level function and its arguments; its result
depends on those only, so every executor gives the numbers of the serial run, bit for bit (given
the same BLAS threading: the workers use one thread, run the serial sweep with
``OPENBLAS_NUM_THREADS=1`` to compare). Results come back in the order of the runs. A worker that
dies (a killed process) stops the sweep with a :class:`SweepError` naming the runs it held; no run
is retried and the experiment writes no complete result."""

from __future__ import annotations

import multiprocessing
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Executor,
    Future,
    ProcessPoolExecutor,
    wait,
)
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypeVar, cast

from tqdm import tqdm

__all__ = ["SweepSpec", "Run", "SweepError", "run_sweep", "WORKER_ENV"]

R = TypeVar("R")

# the environment of a local worker process: one BLAS thread per worker (N workers on N cores)
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
DEFAULT_CONNECT_TIMEOUT = 20.0


class SweepError(RuntimeError):
    """The sweep could not finish: a worker died, or the executor could not be reached."""


@dataclass(frozen=True)
class SweepSpec:
    """Where the runs of a sweep execute. ``jobs``: local worker processes (1: this process, 0:
    every core); ``dask``: a Dask scheduler address instead (``jobs`` must then stay 1);
    ``connect_timeout``: seconds to reach that scheduler before failing."""

    jobs: int = 1
    dask: str | None = None
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT

    def __post_init__(self) -> None:
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or self.jobs < 0:
            raise ValueError(f"jobs must be an integer ≥ 0 (0: every core), got {self.jobs!r}")
        if self.dask is not None and (not self.dask.strip() or self.jobs != 1):
            raise ValueError("--dask ADDRESS runs on the scheduler's workers: give it alone (not with --jobs), "
                             f"got dask={self.dask!r}, jobs={self.jobs}")
        if not self.connect_timeout > 0:
            raise ValueError(f"connect_timeout must be > 0 seconds, got {self.connect_timeout!r}")

    @property
    def workers(self) -> int:
        """Local worker processes (1: none, the runs stay in this process)."""
        if self.jobs == 0:
            return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        return self.jobs

    def describe(self) -> str:
        if self.dask:
            return f"Dask scheduler {self.dask}"
        return "this process" if self.workers == 1 else f"{self.workers} local processes"


@dataclass(frozen=True)
class Run(Generic[R]):
    """One independent run: ``fn(*args)``, ``fn`` a module-level function (picklable), ``label``
    names it in progress and errors (e.g. ``"ours_n50 p=3 seed=0"``). ``cost``: a relative estimate
    of its time; parallel executors start the costliest runs first (a shorter sweep), the results
    keep the order of the runs, the serial sweep runs them in order."""

    label: str
    fn: Callable[..., R]
    args: tuple[Any, ...] = field(default=())
    cost: float = 1.0


class _InlineExecutor(Executor):
    """The serial executor: ``submit`` runs the call at once, in this process."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        fut: Future[Any] = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            fut.set_exception(exc)
        return fut


def _started_dir_call(started: str, index: int, fn: Callable[..., R], args: tuple[Any, ...]) -> R:
    """In a local worker: mark run ``index`` as held by this process, then run it."""
    Path(started, str(index)).write_text(str(os.getpid()))
    return fn(*args)


@contextmanager
def _environ(values: dict[str, str]) -> Iterator[None]:
    """``values`` in os.environ while the block runs (the spawned workers inherit them)."""
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _dask_executor(spec: SweepSpec) -> tuple[Executor, Callable[[], None]]:
    assert spec.dask is not None
    try:
        import distributed  # lazy: dask only for --dask (optional, see docs/sweeps.md)
    except ImportError as exc:
        raise SweepError(f"--dask needs the dask and distributed packages ({exc}); scripts/setup.sh installs them") from exc
    try:
        client: Any = cast(Any, distributed).Client(spec.dask, timeout=spec.connect_timeout, set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError; or whatever a server that is no scheduler sends back
        raise SweepError(f"cannot reach the Dask scheduler at {spec.dask} within {spec.connect_timeout:g} s: "
                         f"{type(exc).__name__}: {exc}") from exc
    return client.get_executor(pure=False), client.close


def run_sweep(spec: SweepSpec, runs: Sequence[Run[R]], desc: str = "runs", progress: bool | None = None,
              on_result: Callable[[int, R], None] | None = None) -> list[R]:
    """Every run through the executor of ``spec``; their results in the order of ``runs``.

    ``on_result(i, result)`` is called in this process as each run finishes (in completion order),
    e.g. to write what is done so far. ``progress``: a tqdm bar of the runs done across workers
    (None: when stderr is a terminal). A run that raises stops the sweep with its exception (the
    pending runs are cancelled); a worker that dies raises :class:`SweepError`."""
    runs = list(runs)
    results: dict[int, R] = {}
    bar = tqdm(total=len(runs), desc=desc, unit="run", disable=(None if progress is None else not progress),
               dynamic_ncols=True, mininterval=0.5)
    try:
        if spec.dask:
            executor, close = _dask_executor(spec)
            try:
                _drive(executor, runs, results, bar, on_result, lambda i, r: (r.fn, *r.args), None, spec)
            finally:
                executor.shutdown(wait=False)
                close()
        elif spec.workers == 1 or len(runs) <= 1:
            _drive(_InlineExecutor(), runs, results, bar, on_result, lambda i, r: (r.fn, *r.args), None, spec)
        else:
            started = tempfile.mkdtemp(prefix="pcaif-sweep-")
            try:
                with _environ(WORKER_ENV):
                    pool = ProcessPoolExecutor(max_workers=min(spec.workers, len(runs)),
                                               mp_context=multiprocessing.get_context("spawn"))
                    try:
                        _drive(pool, runs, results, bar, on_result,
                               lambda i, r: (_started_dir_call, started, i, r.fn, r.args), started, spec)
                    finally:
                        pool.shutdown(wait=True, cancel_futures=True)
            finally:
                shutil.rmtree(started, ignore_errors=True)
    finally:
        bar.close()
    return [results[i] for i in range(len(runs))]


def _drive(executor: Executor, runs: list[Run[R]], results: dict[int, R], bar: Any,
           on_result: Callable[[int, R], None] | None, call: Callable[[int, Run[R]], tuple[Any, ...]],
           started: str | None, spec: SweepSpec) -> None:
    futures: dict[Future[Any], int] = {}
    parallel = not isinstance(executor, _InlineExecutor)
    order = sorted(range(len(runs)), key=lambda i: -runs[i].cost) if parallel else range(len(runs))
    for i in order:
        r = runs[i]
        fn, *args = call(i, r)
        fut = executor.submit(fn, *args)
        futures[fut] = i
        if fut.done():  # the inline executor: handle it now, in order
            _collect(fut, runs, results, bar, on_result, futures, started, spec)
    pending = {f for f in futures if not f.done()}
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for fut in sorted(done, key=futures.__getitem__):
            _collect(fut, runs, results, bar, on_result, futures, started, spec)


def _collect(fut: Future[Any], runs: list[Run[R]], results: dict[int, R], bar: Any,
             on_result: Callable[[int, R], None] | None, futures: dict[Future[Any], int],
             started: str | None, spec: SweepSpec) -> None:
    i = futures[fut]
    try:
        result = fut.result()
    except BrokenProcessPool as exc:
        raise SweepError(_died_message(runs, results, futures, started, spec, f"a worker process died ({exc})")) from exc
    except Exception as exc:
        if type(exc).__name__ in ("KilledWorker", "CommClosedError", "FutureCancelledError"):  # Dask: worker lost
            raise SweepError(f"run {runs[i].label}: the Dask worker running it was lost ({type(exc).__name__}: {exc}); "
                             f"{len(results)} of {len(runs)} runs done, none retried") from exc
        if hasattr(exc, "add_note"):  # Python ≥ 3.11
            exc.add_note(f"in sweep run {runs[i].label} ({spec.describe()})")
        raise
    results[i] = result
    bar.update(1)
    if on_result is not None:
        on_result(i, result)


def _died_message(runs: list[Run[Any]], results: dict[int, Any], futures: dict[Future[Any], int],
                  started: str | None, spec: SweepSpec, what: str) -> str:
    finished = {i for f, i in futures.items() if f.done() and not f.cancelled() and f.exception() is None}
    held = []
    if started is not None:
        for f in sorted(Path(started).iterdir(), key=lambda p: int(p.name)):
            i = int(f.name)
            if i not in finished:
                held.append(f"{runs[i].label} (pid {f.read_text() or '?'})")
    where = "; runs held by the workers when it died: " + ", ".join(held) if held else "; no run had started"
    return (f"{what} on {spec.describe()}{where}. {len(finished)} of {len(runs)} runs done; the sweep stopped "
            "(no run retried, no complete result written)")
