"""The one seam for batch work: run plain-data tasks serially or in a local process pool.

Every batch job (scan, Pareto refinement, tolerance chunks, catalogue rows) hands a module-level function and a
list of plain-data tasks (dicts, lists, numbers, strings) to :func:`run_tasks`. Results come back in task order,
whatever ran them; ``on_result`` runs in the calling process as each task finishes, so the caller writes its files
(atomically) and a run interrupted by Ctrl-C keeps what finished. A task that raises gives a :class:`TaskFailure`
in its slot and the others still run.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError

__all__ = ["ExecutorSettings", "TaskFailure", "run_tasks"]


@dataclass(frozen=True)
class ExecutorSettings:
    """Where batch tasks run.

    Attributes:
        workers: Local worker processes (None: one per core, capped at the number of tasks; 1: in this process).
    """

    workers: int | None = None

    def __post_init__(self):
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise ConfigError(
                f"workers must be a positive integer, got {self.workers!r}", key="workers", value=self.workers
            )

    def worker_count(self, n_tasks: int) -> int:
        """Processes to start for ``n_tasks`` tasks (never more than the cores or the tasks)."""
        cores = os.cpu_count() or 1
        wanted = cores if self.workers is None else self.workers
        return max(1, min(wanted, cores, n_tasks))


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: which one and why (the other tasks still ran).

    Attributes:
        index: Position of the task in the list given to :func:`run_tasks`.
        error: ``"ExceptionType: message"``.
        details: The formatted traceback from the process that ran it.
    """

    index: int
    error: str
    details: str = ""


def _call(payload):
    function, index, task = payload
    try:
        return index, function(task)
    except Exception as exc:  # noqa: BLE001 - reported per task, the batch goes on
        return index, TaskFailure(index, f"{type(exc).__name__}: {exc}", traceback.format_exc())


def _ignore_interrupts():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool(workers: int):
    """A process pool whose workers ignore Ctrl-C (the caller handles it and terminates them).

    Workers are forked on Linux (no re-import of the caller's main module), spawned elsewhere.
    """
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    return multiprocessing.get_context(method).Pool(workers, initializer=_ignore_interrupts)


def run_tasks(
    function: Callable[[Any], Any],
    tasks: Sequence[Any],
    settings: ExecutorSettings | None = None,
    *,
    on_result: Callable[[int, Any], None] | None = None,
    label: str | None = None,
    progress: bool = False,
) -> list:
    """Run ``function(task)`` for every task and return the results in task order.

    Args:
        function: A module-level function (picklable by reference) of one plain-data task, returning plain data.
        tasks: The tasks; each must carry everything the function needs (problem, settings, seed).
        settings: Where to run them (default: a local pool, one process per core).
        on_result: Called in this process as ``on_result(index, result)`` when a task finishes (in completion
            order); ``result`` may be a :class:`TaskFailure`.
        label: Progress-bar description.
        progress: Show a progress bar over the tasks.

    Returns:
        One entry per task, in task order: the function's return value or a :class:`TaskFailure`.
    """
    settings = ExecutorSettings() if settings is None else settings
    tasks = list(tasks)
    results: list = [None] * len(tasks)
    if not tasks:
        return results
    workers = settings.worker_count(len(tasks))
    bar = None
    pool = _pool(workers) if workers > 1 else None  # started before tqdm's monitor thread, so forks inherit none
    try:
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(tasks), desc=label or "tasks", unit="task")
        payloads = [(function, i, task) for i, task in enumerate(tasks)]
        outcomes = pool.imap_unordered(_call, payloads) if pool is not None else map(_call, payloads)
        for index, result in outcomes:
            results[index] = result
            if on_result is not None:
                on_result(index, result)
            if bar is not None:
                bar.update(1)
    except BaseException:
        if pool is not None:
            pool.terminate()
        raise
    finally:
        if bar is not None:
            bar.close()
        if pool is not None:
            pool.close()
            pool.join()
    return results
