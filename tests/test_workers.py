"""toolsub.workers: work shared with worker processes gives what it gives in this process, and
a worker that dies leaves its work to this process."""

import os

import pytest

from toolsub.workers import Background, in_background, in_workers, usable_cores


def pid_and_square(x):
    return os.getpid(), x * x


def fails(x):
    raise ValueError(f"no answer for {x}")


def fails_after(seconds):
    import time

    time.sleep(seconds)
    raise ValueError(f"failed after {seconds} s")


def probe(_):
    return os.environ.get("TOOLSUB_PROBE")


def dies_outside(home):
    """Ends the worker it runs in (killed, out of memory); in ``home`` it answers."""
    if os.getpid() != home:
        os._exit(3)
    return "answered at home"


def test_in_workers_in_one_process_keeps_the_order_and_reports_each_result():
    done = []
    assert in_workers(pid_and_square, [1, 2, 3], 1, done.append) == \
        [(os.getpid(), 1), (os.getpid(), 4), (os.getpid(), 9)]
    assert done == [0, 1, 2]


def test_work_run_here_is_run_when_asked_for():
    asked = []
    later = Background.here(lambda x: asked.append(x) or x + 1, 41)
    assert asked == []
    assert later.result() == 42 and asked == [41]


@pytest.mark.slow
@pytest.mark.skipif(usable_cores() < 2, reason="a worker is only started beside a free core")
def test_worker_processes_give_the_results_of_this_process():
    done = []
    results = in_workers(pid_and_square, list(range(6)), 2, done.append)
    assert [square for _, square in results] == [x * x for x in range(6)]
    assert {pid for pid, _ in results} != {os.getpid()}
    assert done == list(range(6))
    with pytest.raises(ValueError, match="no answer for 2"):
        in_workers(fails, [2, 3], 2)
    # The first task's error in the tasks' order, though the second task's worker fails first.
    with pytest.raises(ValueError, match="failed after 0.5 s"):
        in_workers(fails_after, [0.5, 0.0], 2)
    with in_background(pid_and_square, 7) as later:
        pid, square = later.result()
    assert square == 49 and pid != os.getpid()
    with pytest.raises(ValueError, match="no answer for 5"):
        in_background(fails, 5).result()


@pytest.mark.slow
@pytest.mark.skipif(usable_cores() < 2, reason="a worker is only started beside a free core")
def test_a_worker_that_dies_leaves_its_work_to_this_process():
    home = os.getpid()
    assert in_workers(dies_outside, [home, home], 2) == ["answered at home"] * 2
    assert in_background(dies_outside, home).result() == "answered at home"


# Run with its stderr on a pseudo-terminal, as `toolsub train` is from a shell: the workers'
# stderr is that terminal too, and a worker's fit must not draw its bars over this process's.
ON_A_TERMINAL = """
import sys
from toolsub.workers import in_background, in_workers

def terminal(x):
    sys.stderr.write(f"worker line {x}\\n")
    return sys.stderr.isatty()

print(sys.stderr.isatty(), in_workers(terminal, [1, 2], 2), in_background(terminal, 3).result())
"""


@pytest.mark.skipif(usable_cores() < 2 or not hasattr(os, "openpty"),
                    reason="workers start beside a free core; a pseudo-terminal is needed")
def test_a_worker_draws_no_progress_bars_on_the_terminal_it_writes_to():
    import subprocess
    import sys

    leader, follower = os.openpty()
    try:
        done = subprocess.run([sys.executable, "-c", ON_A_TERMINAL], stdout=subprocess.PIPE,
                              stderr=follower, text=True, timeout=120)
        os.close(follower)
        written = b""
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # the terminal closed: everything was read
                break
            if not chunk:
                break
            written += chunk
    finally:
        os.close(leader)
    assert done.returncode == 0
    assert done.stdout.split() == ["True", "[False,", "False]", "False"]
    assert all(f"worker line {x}".encode() in written for x in (1, 2, 3))


@pytest.mark.skipif(usable_cores() < 2, reason="a worker is only started beside a free core")
def test_a_kept_worker_takes_the_toolsub_variables_of_the_process_that_gives_the_task(
        monkeypatch):
    """loky keeps its workers between calls: a worker started under one environment must
    still read the data folder, cache and methods of the process that gives it a task."""
    monkeypatch.setenv("TOOLSUB_PROBE", "first")
    assert in_workers(probe, [0, 1], 2) == ["first", "first"]
    monkeypatch.setenv("TOOLSUB_PROBE", "second")
    assert in_workers(probe, [0, 1], 2) == ["second", "second"]
    monkeypatch.delenv("TOOLSUB_PROBE")
    assert in_workers(probe, [0, 1], 2) == [None, None]
    with in_background(probe, 0) as later:
        assert later.result() is None
