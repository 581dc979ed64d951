"""The command's process: one-line argument errors, SIGTERM as an exception, deferred inside a
library call, and which pids live."""
import os
import signal
import subprocess
import sys
import time

import pytest

from sfaloc import process
from sfaloc.process import ArgumentParser, Terminated, exit_on_sigterm, pid_alive, sigterm_deferred


def test_argument_errors_are_one_line_with_exit_2(capsys):
    ap = ArgumentParser(prog="tool")
    ap.add_argument("--n", type=int, required=True)
    with pytest.raises(SystemExit) as ex:
        ap.parse_args(["--n", "x"])
    assert ex.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("error: argument --n: invalid int value: 'x'") and err.endswith("see tool --help")


def test_sigterm_raises_terminated_and_a_second_kills():
    previous = exit_on_sigterm()
    try:
        with pytest.raises(Terminated) as ex:
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):  # the handler runs between bytecodes
                pass
        assert ex.value.code == 143
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # a second one would kill at once
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_sigterm_inside_a_deferred_section_is_raised_as_it_ends():
    previous = exit_on_sigterm()
    reached_end_of_section = False
    try:
        with pytest.raises(Terminated):
            with sigterm_deferred():
                with sigterm_deferred():  # nested: only the outermost end raises
                    os.kill(os.getpid(), signal.SIGTERM)
                    for _ in range(1000):
                        pass
                reached_end_of_section = True
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert reached_end_of_section
    with sigterm_deferred():  # nothing pending any more
        pass


def test_pid_alive():
    assert pid_alive(os.getpid())
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    assert not pid_alive(proc.pid)
    assert not pid_alive(2 ** 40)


def test_ctrl_c_is_a_clean_stop_like_sigterm_and_the_handlers_are_put_back():
    before_int, before_term = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    previous = process.exit_on_sigterm()
    try:
        with pytest.raises(process.Terminated) as stop:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)
        assert stop.value.code == 130 and stop.value.how == "interrupted (Ctrl-C)"
        assert signal.getsignal(signal.SIGINT) == signal.SIG_DFL  # a second Ctrl-C would kill at once
        signal.signal(signal.SIGINT, process.on_sigterm)
        with pytest.raises(process.Terminated) as stop:
            with process.sigterm_deferred():  # inside a library call: raised as the section ends
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.2)
        assert stop.value.code == 130
    finally:
        process.restore_signals(previous)
    assert signal.getsignal(signal.SIGINT) == before_int and signal.getsignal(signal.SIGTERM) == before_term


def test_a_deferred_section_in_another_thread_does_not_hold_back_the_main_threads_stop():
    """Signal handlers run in the main thread, so only its sections defer: a worker thread that
    writes a file (an atomic write is a deferred section) while the main thread is stopped must
    not keep the stop for itself (raised in the worker, the main thread would run on)."""
    import threading

    inside, release = threading.Event(), threading.Event()
    worker_raised = []

    def worker():
        try:
            with sigterm_deferred():
                inside.set()
                release.wait(10)
        except Terminated:
            worker_raised.append(True)

    previous = exit_on_sigterm()
    t = threading.Thread(target=worker)
    try:
        t.start()
        assert inside.wait(10)
        with pytest.raises(Terminated) as stop:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
        assert stop.value.code == 143
    finally:
        release.set()
        t.join(10)
        process.restore_signals(previous)
    assert not worker_raised
