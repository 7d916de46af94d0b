"""The launcher's children: one reaper, so every way of asking reads the child's own exit code."""
import subprocess
import sys
import threading

import pytest

from swarm_mission.launch import Child, Process


def test_a_child_waited_on_from_two_threads_reads_its_own_exit_code_and_keeps_its_account():
    # Popen.wait (waitpid) in one thread beside a wait4 in another once read ECHILD and took
    # it for 0: a node that exited 2 on a bad parameter read as a clean exit.
    for _ in range(20):
        child = Child([sys.executable, '-c', 'import sys; sys.exit(2)'])
        got: list[int | None] = []
        stop = threading.Event()

        def poll_hard() -> None:
            while not stop.is_set():
                got.append(child.poll())
        t = threading.Thread(target=poll_hard)
        t.start()
        try:
            assert child.wait(30.0) == 2
        finally:
            stop.set()
            t.join()
        assert set(got) <= {None, 2}
        assert child.usage is not None and child.usage['cpu_s'] >= 0.0
        assert child.usage['rss_mb'] > 0.0


def test_a_childs_wait_times_out_as_popens_does():
    child = Child([sys.executable, '-c', 'import signal; signal.pause()'])  # until killed
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            child.wait(0.2)
        assert child.poll() is None
    finally:
        child.kill()
        assert child.wait(10.0) == -9


def test_a_process_reports_its_exit_code_and_output(tmp_path):
    p = Process('three', [sys.executable, '-c', 'print("hello"); raise SystemExit(3)'], tmp_path)
    assert p.wait(30.0) == 3
    assert p.popen.wait(1.0) == 3 and p.usage is not None
    p.stop(1.0)  # joins the log reader
    assert p.has_line('hello')
