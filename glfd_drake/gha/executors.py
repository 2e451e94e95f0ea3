"""Where the chunks of a map build run: in this process, in a local process pool, or on a Dask cluster.

The map build's expensive stages are cut into *chunks* (a block of poses for IK + collision, a block of
edges for the edge checks) whose sizes are build parameters, never derived from the number of workers. A
chunk is a plain dict of numpy arrays and small values, sent to a module-level function of
`glfd_drake.gha.map_chunks`; the function rebuilds (once per worker process, cached by scenario hash) its
own Drake plant and collision checker from the scenario file, so no Drake object is ever pickled. Results
are gathered back in chunk order, so the map is the same whichever executor ran it and in which order the
chunks finished.

Executors (all with one method, `map_chunks`):

* `InProcessExecutor` -- the default; chunks run one after another in the calling process (with the
  caller's own collision checker, which may use all cores through Drake's OpenMP batch queries).
* `ProcessPoolMapExecutor(workers)` -- a `concurrent.futures.ProcessPoolExecutor` of `workers` spawned
  processes (`glfd map --workers N`). If a worker process dies, the pool is rebuilt and only the chunks
  that had not finished are submitted again.
* `DaskMapExecutor(client_or_address)` -- a Dask `distributed.Client` (`glfd map --scheduler
  tcp://HOST:PORT`). The scheduler re-runs the chunks of a lost worker on the others (Dask's
  `distributed.scheduler.allowed-failures`); chunks raising an exception are retried `retries` times.

`ChunkRunner` sits on top: it skips chunks already finished in a `ChunkStore` (a resumed build), writes
each chunk to the store the moment it finishes (so an interrupted build loses only the chunks in flight),
and calls an optional `on_chunk_done(stage, name)` hook (progress bars; tests use it to interrupt a build).
"""

from __future__ import annotations

import concurrent.futures
import math
import multiprocessing
import os
import queue
import re
import signal
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np

from glfd_drake.errors import GlfdInputError

# A process-pool rebuild is retried at most this many times per map_chunks call (a worker that dies on
# every attempt of a chunk is a bug in the chunk, not a lost machine).
_MAX_POOL_REBUILDS = 3

# A local pool takes at most this many worker processes per core (more only adds start-up and memory; each
# worker holds its own plant and checker, about this much memory), and never more than the memory allows.
MAX_WORKERS_PER_CORE = 4
WORKER_MEMORY_BYTES = 250 * 2**20

# How long a Dask scheduler may take to answer, and a build may wait for a first (or any) worker, by default.
DEFAULT_DASK_TIMEOUT_S = 30.0
_SCHEDULER_ADDRESS = re.compile(r"^((tcp|tls|inproc|ucx|ws|wss)://)?[^\s/:]+(:\d{1,5})?$")


class MapExecutor:
    """Runs chunk functions; subclasses say where.

    `map_chunks(function, tasks, on_result)` calls `function(task)` for every task and calls
    `on_result(index, result)` as each finishes (in completion order, in the calling thread); it returns
    when all have finished, or raises the first exception a chunk (or `on_result`) raised, after
    cancelling the chunks not yet started.
    """

    #: Whether chunk functions run in the calling process (then they may use the caller's checker).
    in_process = False
    #: Whether a worker's collision checker should use Drake's OpenMP parallel batch queries.
    worker_parallelize = False

    def map_chunks(self, function: Callable, tasks: Sequence, on_result: Callable) -> None:
        raise NotImplementedError

    def prepare(self, function: Callable, argument) -> None:
        """Lets every worker run `function(argument)` ahead of the first chunk (building its checker
        while the driver sets up); executors that cannot address their workers do nothing."""

    def describe(self) -> str:
        return type(self).__name__

    def close(self) -> None:
        """Releases the executor's processes or connections (if it owns them)."""


class InProcessExecutor(MapExecutor):
    """Runs every chunk in the calling process, one after another (the default)."""

    in_process = True
    worker_parallelize = True

    def map_chunks(self, function, tasks, on_result) -> None:
        for index, task in enumerate(tasks):
            on_result(index, function(task))

    def describe(self) -> str:
        return "in-process"


def _initialize_worker(function=None, argument=None) -> None:
    """Process-pool initialiser: one core per worker (BLAS/OpenMP threads would oversubscribe), then the
    optional warm-up (e.g. building the worker's plant and checker)."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    # Ctrl-C and a closed terminal reach the whole process group: the driver handles them (it cancels the
    # chunks and says what was kept); a worker would only print a KeyboardInterrupt traceback of its own.
    for name in ("SIGINT", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    if function is not None:
        try:
            function(argument)
        except Exception:  # noqa: BLE001 - the first chunk repeats the warm-up and reports its error
            pass


class ProcessPoolMapExecutor(MapExecutor):
    """A local pool of `workers` spawned processes (`concurrent.futures.ProcessPoolExecutor`).

    Processes are spawned, not forked: a fork of a process that already runs Drake's OpenMP threads can
    deadlock. Each worker builds its plant and checker as it starts (`prepare`, in parallel with the
    driver's set-up; else on its first chunk) and keeps them for every later chunk and build.

    Args:
        workers: number of worker processes (>= 1).
    """

    def __init__(self, workers: int):
        workers = int(workers)
        if workers < 1:
            raise GlfdInputError(f"--workers: must be at least 1, got {workers}")
        limit, why = max_local_workers()
        if workers > limit:
            raise GlfdInputError(
                f"--workers {workers}: a local pool on this machine takes at most {limit} worker processes "
                f"({why}); use --scheduler for a cluster"
            )
        self.workers = workers
        self._pool = None
        self._warm_up = ()  # (function, argument) each new worker process runs first
        self.num_pool_rebuilds = 0

    def _ensure_pool(self):
        if self._pool is None:
            self._pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_initialize_worker,
                initargs=self._warm_up,
            )
        return self._pool

    def prepare(self, function, argument) -> None:
        """Starts the worker processes now, each running `function(argument)` as it starts (so the
        workers build their checkers in parallel with the driver's own set-up). Also used when the
        pool is rebuilt after a lost process."""
        self._warm_up = (function, argument)
        if self._pool is None:
            pool = self._ensure_pool()
            # Spawned pools start processes on demand: one no-op per worker starts them all.
            for _ in range(self.workers):
                pool.submit(os.getpid)

    def map_chunks(self, function, tasks, on_result) -> None:
        remaining = set(range(len(tasks)))
        rebuilds = 0
        while remaining:
            pool = self._ensure_pool()
            futures = {pool.submit(function, tasks[index]): index for index in sorted(remaining)}
            try:
                for future in concurrent.futures.as_completed(futures):
                    index = futures[future]
                    on_result(index, future.result())
                    remaining.discard(index)
            except concurrent.futures.process.BrokenProcessPool:
                # A worker died (killed, out of memory): the pool is unusable. Keep what finished,
                # rebuild the pool and submit only the unfinished chunks again.
                self._discard_pool()
                rebuilds += 1
                self.num_pool_rebuilds += 1
                if rebuilds > _MAX_POOL_REBUILDS:
                    raise RuntimeError(
                        f"map build: worker processes died {rebuilds} times in one stage; giving up"
                    ) from None
            except BaseException:
                for future in futures:
                    future.cancel()
                raise

    def _discard_pool(self):
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def describe(self) -> str:
        return f"{self.workers} local worker process{'es' if self.workers != 1 else ''}"

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _available_memory_bytes() -> int | None:
    """MemAvailable from /proc/meminfo (Linux), or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def max_local_workers() -> tuple[int, str]:
    """The most local worker processes this machine takes, and why (for the message when it is exceeded)."""
    cores = os.cpu_count() or 1
    limit = MAX_WORKERS_PER_CORE * cores
    why = f"{MAX_WORKERS_PER_CORE} per core, {cores} cores"
    memory = _available_memory_bytes()
    if memory is not None and memory // WORKER_MEMORY_BYTES < limit:
        limit = max(1, memory // WORKER_MEMORY_BYTES)
        why = f"about {WORKER_MEMORY_BYTES >> 20} MB each, {memory / 2**30:.1f} GB available"
    return int(limit), why


def check_scheduler_address(address: str) -> str:
    """Refuses what cannot be a Dask scheduler address before anything connects (e.g. the dashboard's URL)."""
    text = str(address).strip()
    if text.lower().startswith(("http://", "https://")):
        raise GlfdInputError(
            f"--scheduler {address}: an http:// address is the Dask dashboard, not the scheduler; "
            f"give tcp://HOST:PORT (port 8786 by default)"
        )
    if not _SCHEDULER_ADDRESS.match(text):
        raise GlfdInputError(f"--scheduler {address!r}: not a scheduler address; expected tcp://HOST:PORT")
    return text


def _connect_with_deadline(address: str, timeout_s: float):
    """A `distributed.Client` for `address`, or a GlfdInputError after `timeout_s`.

    The Client's own timeout does not cover a listener that accepts the connection and never speaks Dask
    (it waits for the handshake forever), so the connection is made on a daemon thread and abandoned at
    the deadline.
    """
    from distributed import Client  # lazy: Dask is an optional dependency (the `dist` extra)

    outcome = queue.Queue()

    def connect():
        try:
            outcome.put(Client(address, timeout=f"{timeout_s}s"))
        except BaseException as error:  # noqa: BLE001 - handed to the waiting thread
            outcome.put(error)

    threading.Thread(target=connect, name="dask-connect", daemon=True).start()
    try:
        result = outcome.get(timeout=timeout_s + 1.0)
    except queue.Empty:
        raise GlfdInputError(
            f"--scheduler {address}: nothing answered as a Dask scheduler within {timeout_s:g} s "
            f"(is another program listening on that port?)"
        ) from None
    if isinstance(result, BaseException):
        if isinstance(result, KeyboardInterrupt):
            raise result
        raise GlfdInputError(
            f"--scheduler {address}: cannot connect to a Dask scheduler ({type(result).__name__}: {result})"
        ) from None
    return result


class DaskMapExecutor(MapExecutor):
    """Chunks as tasks on a Dask cluster (`distributed.Client`).

    Every worker needs this package installed (same version and model files: a worker checks that the
    scenario it rebuilds hashes like the driver's). Use one thread per worker process
    (`dask worker --nthreads 1 --nworkers N`): each chunk keeps a core busy in Drake's checker.

    Args:
        client: a `distributed.Client`, or a scheduler address ("tcp://HOST:PORT") to connect to.
        retries: re-runs of a chunk that raised an exception (a lost worker is re-run by the scheduler
            without counting against this).
        timeout: seconds the scheduler may take to answer, and a build waits for a worker when the cluster
            has none (at the start, or when every worker has left): then it stops with a message instead
            of waiting forever.
    """

    def __init__(self, client, retries: int = 1, timeout: float = DEFAULT_DASK_TIMEOUT_S):
        from distributed import Client  # lazy: Dask is an optional dependency (the `dist` extra)

        if not (math.isfinite(timeout) and timeout > 0):
            raise GlfdInputError(f"Dask timeout must be positive, got {timeout}")
        self.timeout = float(timeout)
        self._owns_client = not isinstance(client, Client)
        if self._owns_client:
            client = _connect_with_deadline(check_scheduler_address(client), self.timeout)
        self.client = client
        self.retries = int(retries)
        try:
            self._wait_for_a_worker("before the build")
        except BaseException:
            self.close()
            raise

    def _wait_for_a_worker(self, when: str) -> None:
        """Returns once the cluster has a worker; raises a GlfdInputError after `timeout` without one."""
        if self.client.nthreads():
            return
        try:
            self.client.wait_for_workers(1, timeout=self.timeout)
        except TimeoutError:
            address = self.client.scheduler.address
            raise GlfdInputError(
                f"--scheduler {address}: no Dask worker joined within {self.timeout:g} s {when}; "
                f"start workers with `dask worker {address}`"
            ) from None

    def prepare(self, function, argument) -> None:
        """Starts `function(argument)` on every current worker (in parallel) and returns at once."""
        # Not waited for: one task per current worker, pinned to it, so the workers build their checkers
        # while the driver builds its own and the task space (chunks queue behind them); a worker whose
        # warm-up failed repeats it on its first chunk, which reports the error.
        workers = list(self.client.scheduler_info().get("workers", {}))
        self._warm_up = [
            self.client.submit(function, argument, workers=[address], allow_other_workers=False, pure=False)
            for address in workers
        ]

    def map_chunks(self, function, tasks, on_result) -> None:
        from distributed import as_completed  # lazy: Dask is optional (the `dist` extra)

        # pure=False: every submission is a new task, even with equal inputs (e.g. a resubmitted build).
        futures = [self.client.submit(function, task, pure=False, retries=self.retries) for task in tasks]
        index_of = {future.key: index for index, future in enumerate(futures)}
        handled = set()
        try:
            while len(handled) < len(futures):
                # The iterator's timeout runs from its creation: after it, one that covers only the chunks
                # not handled yet (finished or not) takes over, once the cluster is known to have a worker.
                completed = as_completed([f for i, f in enumerate(futures) if i not in handled], timeout=self.timeout)
                while True:
                    try:
                        future = next(completed)
                    except StopIteration:
                        break
                    except TimeoutError:
                        self._wait_for_a_worker("while chunks were waiting (every worker had left)")
                        break
                    index = index_of[future.key]
                    on_result(index, future.result())
                    handled.add(index)
                    future.release()
        except BaseException:
            self.client.cancel(futures)
            raise

    def describe(self) -> str:
        workers = self.client.scheduler_info().get("workers", {})
        return f"Dask scheduler {self.client.scheduler.address} ({len(workers)} workers)"

    def close(self) -> None:
        for future in getattr(self, "_warm_up", ()):
            future.release()
        self._warm_up = []
        if self._owns_client:
            self.client.close()


def as_map_executor(executor=None, workers=None, scheduler=None, dask_timeout=DEFAULT_DASK_TIMEOUT_S) -> MapExecutor:
    """The MapExecutor for a `GhaMap.build(executor=...)` argument or the CLI's options.

    Args:
        executor: None, a MapExecutor, a `distributed.Client`, a scheduler address string, a number of
            local worker processes, or any `concurrent.futures.Executor` (then wrapped; a lost chunk
            surfaces as that executor's error).
        workers: `--workers N` (a local process pool) when `executor` is None.
        scheduler: `--scheduler ADDR` (a Dask cluster) when `executor` is None.
        dask_timeout: the `DaskMapExecutor` timeout for a scheduler address.

    Returns:
        A MapExecutor.
    """
    if executor is not None and (workers is not None or scheduler is not None):
        raise GlfdInputError("give either an executor or workers/scheduler, not both")
    if workers is not None and scheduler is not None:
        raise GlfdInputError(
            "--workers and --scheduler exclude each other (Dask workers are started with `dask worker`)"
        )
    if executor is None:
        if scheduler is not None:
            return DaskMapExecutor(scheduler, timeout=dask_timeout)
        if workers is not None:
            return ProcessPoolMapExecutor(workers)
        return InProcessExecutor()
    if isinstance(executor, MapExecutor):
        return executor
    if isinstance(executor, str):
        return DaskMapExecutor(executor)
    if isinstance(executor, int) and not isinstance(executor, bool):
        return ProcessPoolMapExecutor(executor)
    try:
        from distributed import Client  # lazy: Dask is optional (the `dist` extra)

        if isinstance(executor, Client):
            return DaskMapExecutor(executor)
    except ImportError:  # pragma: no cover - dask is an optional extra
        pass
    if isinstance(executor, concurrent.futures.Executor):
        return FuturesMapExecutor(executor)
    raise TypeError(
        f"executor: expected a MapExecutor, distributed.Client, scheduler address or "
        f"concurrent.futures.Executor, got {type(executor).__name__}"
    )


class FuturesMapExecutor(MapExecutor):
    """Any process-based `concurrent.futures.Executor` the caller owns (e.g. a ProcessPoolExecutor, an MPI
    pool). A lost worker surfaces as that executor's error (use ProcessPoolMapExecutor to survive it)."""

    def __init__(self, executor: concurrent.futures.Executor):
        if isinstance(executor, concurrent.futures.ThreadPoolExecutor):
            # Threads of one process would share its one cached Drake checker (whose implicit contexts
            # are per OpenMP thread, not per Python thread): chunks need processes.
            raise GlfdInputError(
                "executor: a ThreadPoolExecutor would share one Drake collision checker "
                "between threads; use processes (--workers N) or a Dask cluster"
            )
        self.executor = executor

    def map_chunks(self, function, tasks, on_result) -> None:
        futures = {self.executor.submit(function, task): index for index, task in enumerate(tasks)}
        try:
            for future in concurrent.futures.as_completed(futures):
                on_result(futures[future], future.result())
        except BaseException:
            for future in futures:
                future.cancel()
            raise

    def describe(self) -> str:
        return type(self.executor).__name__


class ChunkRunner:
    """Runs named chunks through an executor, skipping those already in a ChunkStore and saving new ones.

    Args:
        executor: a MapExecutor.
        store: an optional ChunkStore (resumable builds); None keeps results in memory only.
        on_chunk_done: optional callable(stage, name), called after each chunk is finished (and saved).
            An exception it raises interrupts the build (after the chunks finished so far are saved).

    Attributes:
        computed: {stage: chunks computed by the executor in this build}.
        loaded: {stage: chunks read from the store (finished by an earlier build)}.
        seconds: {stage: wall time spent in the stage's map_chunks calls}.
        chunk_seconds: {stage: one list per `run` call (a barrier: e.g. one planner round of edge checks)
            of the worker seconds of each chunk computed} -- what a scheduling model of a bigger cluster
            needs (`benchmarks/bench_map_distributed.py`).
        call_seconds: {stage: the wall time of each of those `run` calls} (the same barriers): what a
            barrier took beyond its chunks' worker time is its scheduling and transfer overhead.
    """

    def __init__(self, executor: MapExecutor, store=None, on_chunk_done=None):
        self.executor = executor
        self.store = store
        self.on_chunk_done = on_chunk_done
        self.computed = {}
        self.loaded = {}
        self.seconds = {}
        self.chunk_seconds = {}
        self.call_seconds = {}

    def run(self, stage: str, function: Callable, named_tasks: Sequence) -> list:
        """Results of `function(task)` for every (name, task), in the given order.

        Args:
            stage: label of the stage (for statistics and the hook).
            function: a module-level function (picklable by reference), task dict -> dict of arrays.
            named_tasks: list of (chunk name, task); names are unique within the build.

        Returns:
            list of result dicts, one per task, in order.
        """
        start = time.perf_counter()
        results = [None] * len(named_tasks)
        pending = []
        round_seconds = []  # worker time of each chunk computed in this call, in completion order
        for index, (name, _) in enumerate(named_tasks):
            stored = self.store.load(name) if self.store is not None else None
            if stored is not None:
                results[index] = stored
                self.loaded[stage] = self.loaded.get(stage, 0) + 1
            else:
                pending.append(index)

        def on_result(position, result):
            index = pending[position]
            name = named_tasks[index][0]
            if self.store is not None:
                self.store.save(name, result)
            results[index] = result
            if "seconds" in result:
                round_seconds.append(float(np.sum(result["seconds"])))
            self.computed[stage] = self.computed.get(stage, 0) + 1
            if self.on_chunk_done is not None:
                self.on_chunk_done(stage, name)

        if pending:
            self.executor.map_chunks(function, [named_tasks[index][1] for index in pending], on_result)
        wall = time.perf_counter() - start
        self.seconds[stage] = self.seconds.get(stage, 0.0) + wall
        if round_seconds:
            self.chunk_seconds.setdefault(stage, []).append(round_seconds)
            self.call_seconds.setdefault(stage, []).append(wall)
        return results

    def statistics(self) -> dict:
        return dict(
            executor=self.executor.describe(),
            chunks_computed=dict(self.computed),
            chunks_loaded=dict(self.loaded),
            stage_seconds=dict(self.seconds),
            chunk_seconds={
                stage: [[round(value, 4) for value in values] for values in rounds]
                for stage, rounds in self.chunk_seconds.items()
            },
            call_seconds={stage: [round(value, 4) for value in values] for stage, values in self.call_seconds.items()},
            resume_directory=str(self.store.directory) if self.store is not None else None,
        )
