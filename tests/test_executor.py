"""The batch seam: task order, failures per task, the same results serially and in a pool."""

import pytest

from cfb_pin.errors import ConfigError
from cfb_pin.executor import ExecutorSettings, TaskFailure, run_tasks


def _square_or_fail(task):
    if task["x"] < 0:
        raise ValueError(f"negative x {task['x']}")
    return {"x": task["x"], "square": task["x"] ** 2}


TASKS = [{"x": x} for x in (3, -1, 5, 0, 7, 2)]


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_back_in_task_order_with_failures_in_place(workers):
    seen = []
    results = run_tasks(
        _square_or_fail, TASKS, ExecutorSettings(workers=workers), on_result=lambda i, r: seen.append(i)
    )
    assert sorted(seen) == list(range(len(TASKS)))
    assert isinstance(results[1], TaskFailure) and results[1].index == 1
    assert "ValueError: negative x -1" in results[1].error and "Traceback" in results[1].details
    assert [r["square"] for i, r in enumerate(results) if i != 1] == [9, 25, 0, 49, 4]


def test_pool_and_serial_agree():
    assert run_tasks(_square_or_fail, TASKS, ExecutorSettings(workers=1)) == run_tasks(
        _square_or_fail, TASKS, ExecutorSettings(workers=2)
    )


def test_no_tasks_and_bad_settings():
    assert run_tasks(_square_or_fail, []) == []
    with pytest.raises(ConfigError, match="workers"):
        ExecutorSettings(workers=0)
    assert ExecutorSettings(workers=1000).worker_count(3) <= 3
