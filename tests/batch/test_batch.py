"""ntgdsl.batch.tasks: one loop for every executor. Outcomes in input order, a task's exception as its result,
a worker killed mid-task -> that task run again once, then reported lost; nothing else lost.

The same properties on the process pool and on a ``distributed.LocalCluster`` (two worker processes,
bound to 127.0.0.1; those tests are skipped without ``dask[distributed]``).
"""

from __future__ import annotations

import os
import threading

import faults
import pytest

import missions as small
from ntgdsl.batch.executors import make_executor
from ntgdsl.batch.process_pool import ProcessPool
from ntgdsl.batch.tasks import Serial, Task, TaskStatus, run_tasks
from ntgdsl.io.solve_file import solve_file

SMALL = ["one_robot_one_target", "one_robot_keep_out", "two_robots_before"]


def _solve_tasks(bad_text: str | None = None) -> list[Task]:
    """A solve_file task per small mission (and one bad file in the middle when ``bad_text`` is given)."""
    tasks = [Task(solve_file, (f"<{name}>", getattr(small, name)())) for name in SMALL]
    if bad_text is not None:
        tasks.insert(1, Task(solve_file, ("<bad>", bad_text)))
    return tasks


def _records(outcomes) -> list[dict]:
    """The --json records without the timing."""
    out = []
    for o in outcomes:
        d = dict(o.value.record)
        d.pop("solve_time", None)
        out.append(d)
    return out


@pytest.fixture(scope="module")
def serial_records():
    """The small missions solved in this process, one after the other."""
    return _records(run_tasks(_solve_tasks()))


@pytest.fixture
def cluster(dask_cluster):
    """The session's LocalCluster (conftest.py)."""
    return dask_cluster


# --------------------------------------------------------------------------- the loop, in this process


def test_outcomes_come_in_input_order_and_exceptions_are_results():
    """Serial: values in input order, a raising task is RAISED with its message, in_order sees every index in order."""
    seen, ordered = [], []
    tasks = [Task(faults.square, (3,)), Task(faults.fail, ("broken on purpose",)), Task(faults.square, (4,))]
    out = run_tasks(tasks, Serial(), on_done=lambda o: seen.append(o.index), in_order=lambda o: ordered.append(o.index))
    assert [o.status for o in out] == [TaskStatus.DONE, TaskStatus.RAISED, TaskStatus.DONE]
    assert out[0].value == 9 and out[2].value == 16
    assert out[1].message == "ValueError: broken on purpose" and out[1].attempts == 1
    assert ordered == [0, 1, 2] and sorted(seen) == [0, 1, 2]


def test_after_and_skip():
    """A task waits for its `after` task; `skip` may replace it by a value without running it."""
    started = []
    tasks = [Task(faults.square, (2,)), Task(faults.square, (3,), after=0), Task(faults.square, (5,), after=1)]
    out = run_tasks(
        tasks, on_start=lambda i, k: started.append(i), skip=lambda i, prev: "skipped" if prev.value == 9 else None
    )
    assert [o.value for o in out] == [4, 9, "skipped"]
    assert out[2].status is TaskStatus.SKIPPED and started == [0, 1]
    with pytest.raises(ValueError, match="earlier task"):
        run_tasks([Task(faults.square, (1,), after=0)])


def test_estimates_start_the_longest_first():
    """Ready tasks without an estimate start first in input order, then the longest expected first."""
    started = []
    tasks = [Task(faults.square, (i,), estimate=e) for i, e in enumerate([0.1, None, 5.0, 1.0, None])]
    out = run_tasks(tasks, on_start=lambda i, k: started.append(i))
    assert started == [1, 4, 2, 3, 0]
    assert [o.value for o in out] == [0, 1, 4, 9, 16]


def test_make_executor_choices():
    """One job is this process; several a pool; jobs with a remote scheduler or jobs < 1 are refused."""
    assert isinstance(make_executor(), Serial) and isinstance(make_executor(1), Serial)
    assert isinstance(make_executor(1, isolate=True), ProcessPool)
    assert make_executor(3).slots == 3
    with pytest.raises(ValueError, match="jobs"):
        make_executor(0)
    with pytest.raises(ValueError, match="dask worker"):
        make_executor(2, "tcp://127.0.0.1:1")


# --------------------------------------------------------------------------- worker processes


def test_pool_gives_the_serial_results(serial_records):
    """Two worker processes: the same --json records as one after the other, in input order."""
    with ProcessPool(2) as pool:
        out = run_tasks(_solve_tasks(), pool)
    assert all(o.worker.startswith("pid ") for o in out) and len({o.worker for o in out}) <= 2
    assert _records(out) == serial_records


def test_pool_worker_killed_mid_task_is_retried_once(tmp_path):
    """SIGKILL of the worker running a task: that task runs again (attempt 2) and succeeds; the others are untouched."""
    marker = tmp_path / "pid"
    killer = threading.Thread(target=faults.kill_when_written, args=(marker,), daemon=True)
    killer.start()
    tasks = [
        Task(faults.square, (2, 0.2)),
        Task(faults.wait_to_be_killed, (str(marker),)),
        Task(faults.square, (3, 0.2)),
        Task(faults.square, (4,)),
    ]
    with ProcessPool(2) as pool:
        out = run_tasks(tasks, pool)
    killer.join(5)
    assert [o.status for o in out] == [TaskStatus.DONE] * 4
    assert out[1].attempts == 2 and out[1].value.startswith("second attempt")
    assert [o.attempts for o in out] == [1, 2, 1, 1] and [out[0].value, out[2].value, out[3].value] == [4, 9, 16]


def test_pool_task_that_always_kills_its_worker_is_lost_after_one_retry():
    """A task that ends its process every time is LOST after 2 attempts with the exit code; the others finish."""
    tasks = [Task(faults.square, (i, 0.05)) for i in range(4)]
    tasks.insert(2, Task(faults.die, (7,), label="crasher"))
    with ProcessPool(2) as pool:
        out = run_tasks(tasks, pool)
    assert out[2].status is TaskStatus.LOST and out[2].attempts == 2
    assert "exit code 7" in out[2].message and "2 attempts" in out[2].message
    assert [o.value for i, o in enumerate(out) if i != 2] == [0, 1, 4, 9]


def test_pool_kills_a_task_past_its_timeout_and_goes_on():
    """A task over its timeout is TIMED_OUT (its worker killed); the next tasks get a fresh worker."""
    with ProcessPool(1) as pool:
        out = run_tasks([Task(faults.square, (2, 30.0), timeout=0.3), Task(faults.square, (3,))], pool)
    assert out[0].status is TaskStatus.TIMED_OUT and "killed" in out[0].message
    assert out[1].value == 9


# --------------------------------------------------------------------------- Dask


def _dask(cluster, **kw):
    from ntgdsl.batch.dask_ import DaskCluster

    return DaskCluster(cluster.scheduler_address, **kw)


@pytest.mark.slow
def test_dask_gives_the_serial_results(cluster, serial_records):
    """On a LocalCluster: the same records as serially, in input order; the bad file is `invalid`, the others
    planned."""
    with _dask(cluster) as ex:
        assert ex.slots == 2 and "2 worker processes" in ex.description
        out = run_tasks(_solve_tasks(bad_text='[mission]\nname = "x"\nbogus = 1\n'), ex)
    assert all(o.worker.startswith("tcp://127.0.0.1:") for o in out)
    bad = out.pop(1).value
    assert bad.status == "invalid" and "unknown key 'bogus'" in bad.error
    assert _records(out) == serial_records


@pytest.mark.slow
def test_dask_worker_killed_mid_task_is_retried_once(cluster, tmp_path):
    """SIGKILL of the Dask worker process running a task: it runs again elsewhere and succeeds; nothing else is lost."""
    marker = tmp_path / "pid"
    killer = threading.Thread(target=faults.kill_when_written, args=(marker,), daemon=True)
    killer.start()
    tasks = [
        Task(faults.square, (2, 0.1)),
        Task(faults.wait_to_be_killed, (str(marker),)),
        Task(faults.square, (3, 0.1)),
        Task(faults.square, (4,)),
    ]
    with _dask(cluster) as ex:
        out = run_tasks(tasks, ex)
        ex.client.wait_for_workers(2, timeout=60)  # the nanny's replacement, for the next test
    killer.join(5)
    assert [o.status for o in out] == [TaskStatus.DONE] * 4
    assert out[1].attempts == 2 and out[1].value.startswith("second attempt")
    assert int(marker.read_text()) != os.getpid()
    assert [out[0].value, out[2].value, out[3].value] == [4, 9, 16]


@pytest.mark.slow
def test_dask_task_that_always_kills_its_worker_is_lost(cluster):
    """On Dask too: a task killing every worker it runs on is LOST after 2 attempts; the others finish."""
    tasks = [Task(faults.square, (2,)), Task(faults.die, (3,)), Task(faults.fail, ("bad",)), Task(faults.square, (5,))]
    with _dask(cluster) as ex:
        out = run_tasks(tasks, ex)
        ex.client.wait_for_workers(2, timeout=60)
    assert out[1].status is TaskStatus.LOST and out[1].attempts == 2 and "died" in out[1].message
    assert out[2].status is TaskStatus.RAISED and out[2].message == "ValueError: bad" and out[2].attempts == 1
    assert (out[0].value, out[3].value) == (4, 25)


@pytest.mark.slow
def test_dask_unreachable_scheduler_is_a_batch_error():
    """A scheduler address nobody listens on gives a BatchError saying what to check."""
    pytest.importorskip("distributed", reason="dask[distributed] not installed (pip install 'ntg[cluster]')")
    from ntgdsl.batch.dask_ import DaskCluster
    from ntgdsl.errors import BatchError

    with pytest.raises(BatchError, match="cannot reach the Dask scheduler"):
        DaskCluster("tcp://127.0.0.1:9", connect_timeout=1.0)
