"""Execution backends for batch collection: run trial tasks and yield their results as they finish.

Every backend runs the same `TrialRunner` (the trial function, `workbench.protocol.trial.run_trial` or a plug-in
with its signature, and the config and recording option every trial of the collection gets) on the same tasks and
yields `(task, result)` pairs in completion order; the caller (`workbench.data.dataset`) persists each pair as it
arrives, so the order of completion never shows in the dataset.

- `serial`: in the calling process, one trial after the other (used for one worker).
- `processes`: a pool of worker processes started with the "spawn" context (a fresh interpreter each, so no
  PyBullet state is inherited by fork); each task calls the trial function, which owns its PyBullet client.
  A worker whose parent dies (`kill -9` of the collector) exits by itself instead of lingering.
- `ray`: the runner as Ray tasks, on an existing cluster (`address`) or a local instance. Ray is an
  optional dependency (`pip install 'tactile-workbench[ray]'`), imported only here and only when asked for.

Only the driver writes files; workers return results. A failure of the trial function itself (an exception
rather than a failed status) is a bug: it propagates with a note naming the trial.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from workbench.core.errors import ConfigError, WorkbenchError
from workbench.protocol.results import TrialResult
from workbench.data.trial_function import TrialFunction

BackendName = Literal["local", "ray"]
BACKENDS: tuple[str, ...] = ("local", "ray")


#: How often (s) a pool worker checks that the process that started it is still alive.
_PARENT_POLL_PERIOD_S = 0.5


@dataclass(frozen=True, order=True)
class TrialTask:
    """One trial to run: which object, under which condition, its index and its derived seed.

    Attributes:
        object_key: catalog key of the object.
        condition: "stabilized" or "benchmark".
        trial: the trial's index for this object (0-based).
        seed: the trial's seed (`workbench.core.seeds.trial_seed`).
    """

    object_key: str
    condition: str
    trial: int
    seed: int

    @property
    def key(self) -> tuple[str, str, int]:
        """The dataset key (object, condition, trial)."""
        return (self.object_key, self.condition, self.trial)

    def describe(self) -> str:
        return f"object={self.object_key!r} condition={self.condition!r} trial={self.trial} seed={self.seed}"


@dataclass(frozen=True)
class TrialRunner:
    """The unit of work of every backend: the trial function with what every trial of a collection is passed.

    Picklable (a frozen dataclass of picklable fields), so one runner travels to worker processes and Ray tasks.

    Attributes:
        trial_fn: the trial function (must be importable by name for the process and Ray backends).
        config: the trial configuration passed as `config=` (None: the function's default).
        record_series: passed as `record_series=`.
    """

    trial_fn: TrialFunction
    config: Any = None
    record_series: bool = False

    def __call__(self, task: TrialTask) -> TrialResult:
        """Run one task; returns the trial function's result."""
        return self.trial_fn(task.object_key, task.condition, task.seed, config=self.config,
                             record_series=self.record_series)


def _run(runner: TrialRunner, task: TrialTask) -> TrialResult:
    """`runner(task)`, as a module-level function (what Ray makes a remote function of)."""
    return runner(task)


def _note(exc: BaseException, task: TrialTask) -> BaseException:
    exc.add_note(f"while running trial {task.describe()}; completed trials are saved, rerun to resume")
    return exc


def iter_serial(tasks: Sequence[TrialTask], runner: TrialRunner) -> Iterator[tuple[TrialTask, TrialResult]]:
    """Run the tasks one after the other in this process.

    Args:
        tasks: the tasks, in the order to run them.
        runner: runs one task.

    Yields:
        `(task, result)` in task order.
    """
    for task in tasks:
        try:
            result = runner(task)
        except Exception as exc:
            raise _note(exc, task)
        yield task, result


def _watch_parent(parent_pid: int) -> None:
    """Pool-worker initializer: exit when the collector that started this worker is gone.

    Pool workers block on their task queue, whose write end they also hold, so the death of the parent
    (`kill -9`) would otherwise leave them idle forever.
    """

    def watch() -> None:
        while True:
            time.sleep(_PARENT_POLL_PERIOD_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="workbench-parent-watch", daemon=True).start()


def iter_processes(
    tasks: Sequence[TrialTask], runner: TrialRunner, *, workers: int
) -> Iterator[tuple[TrialTask, TrialResult]]:
    """Run the tasks on a pool of spawned worker processes, one task per trial.

    One task per trial keeps the tail short: when the queue runs dry, no worker holds more than the trial it
    is running. Tasks are submitted in the given order, so put the long ones first.

    Args:
        tasks: the tasks, in the order to submit them.
        runner: runs one task (pickled once per task: its trial function must be picklable by reference, a
            module-level function).
        workers: the number of worker processes (>= 1).

    Yields:
        `(task, result)` in completion order.

    Raises:
        WorkbenchError: a worker process died (crash or killed); finished trials are already yielded.
    """
    if workers < 1:
        raise ConfigError.out_of_range("workers", workers, "an integer >= 1")
    executor = cf.ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_watch_parent,
        initargs=(os.getpid(),),
    )
    try:
        futures = {executor.submit(runner, task): task for task in tasks}
        for future in cf.as_completed(futures):
            task = futures[future]
            try:
                result = future.result()
            except cf.process.BrokenProcessPool as exc:
                raise WorkbenchError(
                    f"a worker process died while running trial {task.describe()} (crash or killed); "
                    "completed trials are saved, rerun the same command to resume"
                ) from exc
            except Exception as exc:
                raise _note(exc, task)
            yield task, result
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise ConfigError(
            "the ray backend needs Ray, which is not installed; install it with "
            "pip install 'tactile-workbench[ray]' (or use --backend local)"
        ) from exc
    return ray


def iter_ray(
    tasks: Sequence[TrialTask], runner: TrialRunner, *, workers: int, address: str | None = None
) -> Iterator[tuple[TrialTask, TrialResult]]:
    """Run the tasks as Ray tasks (one CPU each) and yield results as they arrive (`ray.wait`).

    If Ray is already initialised in this process, that session is used and left running. Otherwise
    `ray.init(address=address)` joins an existing cluster, or, without an address, a local instance with
    `workers` CPUs is started (no dashboard, worker logs not forwarded) and shut down at the end.
    The trial function must be importable on the Ray workers (installed, or on their PYTHONPATH).

    Args:
        tasks: the tasks, in the order to submit them.
        runner: runs one task (put in the object store once).
        workers: CPUs of the local instance (ignored when joining a cluster).
        address: a Ray cluster address ("auto", "ray://host:10001", "host:6379"), or None for a local instance.

    Yields:
        `(task, result)` in completion order.

    Raises:
        ConfigError: Ray is not installed.
    """
    ray = _import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        if address is not None:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    pending: dict[Any, TrialTask] = {}
    try:
        remote = ray.remote(num_cpus=1)(_run)
        runner_ref = ray.put(runner)
        pending = {remote.remote(runner_ref, task): task for task in tasks}
        while pending:
            ready, rest = ray.wait(list(pending), num_returns=1)
            if rest:
                more, _ = ray.wait(rest, num_returns=len(rest), timeout=0)
                ready += more
            for ref in ready:
                task = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as exc:
                    raise _note(exc, task)
                yield task, result
    finally:
        for ref in pending:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # already finished or the session is gone; nothing left to stop
                pass
        if started_here:
            ray.shutdown()


def run_tasks(
    tasks: Sequence[TrialTask], runner: TrialRunner, *, backend: str, workers: int, address: str | None = None
) -> Iterator[tuple[TrialTask, TrialResult]]:
    """Dispatch to a backend: "local" with one worker runs in-process, with more a spawned pool; "ray" on Ray.

    Args:
        tasks: the tasks, in the order to submit them.
        runner: runs one task.
        backend: "local" or "ray".
        workers: the number of worker processes (local) or CPUs of a local Ray instance.
        address: Ray cluster address (ray only).

    Yields:
        `(task, result)` in completion order.

    Raises:
        ConfigError: unknown backend, or Ray missing.
    """
    if not tasks:
        return iter(())
    if backend == "ray":
        return iter_ray(tasks, runner, workers=workers, address=address)
    if backend != "local":
        raise ConfigError.out_of_range("backend", backend, f"one of {', '.join(BACKENDS)}")
    if workers == 1:
        return iter_serial(tasks, runner)
    return iter_processes(tasks, runner, workers=workers)
