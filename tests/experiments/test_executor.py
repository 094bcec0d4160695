"""The job executor (itd_pin.experiments.executor): a Ctrl-C stops the process pool's
workers at once, whatever they run and whatever SIGTERM handler they inherited."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from itd_pin.experiments.executor import map_jobs


def _sigterm_disposition(_job: int) -> str:
    return repr(signal.getsignal(signal.SIGTERM))


def _stubborn(_job: int) -> int:
    """A job that outlives SIGTERM (its own handler ignores it) for a minute."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    time.sleep(60)
    return os.getpid()


@pytest.fixture
def python_sigterm_handler():
    """The parent holds a Python SIGTERM handler, as the CLI does (its workers inherit it)."""
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: None)
    yield
    signal.signal(signal.SIGTERM, previous)


def test_workers_end_on_sigterm_by_its_default_action(python_sigterm_handler):
    """A Python handler inherited from the parent would wait for the compiled call in
    progress to return (Ctrl-C stopped ``reproduce`` up to 8.4 s late)."""
    assert map_jobs(_sigterm_disposition, [0, 1], "process") == [repr(signal.SIG_DFL)] * 2


def test_ctrl_c_stops_even_a_worker_that_ignores_sigterm_within_a_second():
    """Issue 26: SIGINT honoured within a second; a worker that outlives SIGTERM is killed
    after ``STOP_TIMEOUT_S``, none is left running."""
    import multiprocessing

    main = threading.main_thread().ident
    sent = []

    def interrupt():
        sent.append(time.monotonic())
        signal.pthread_kill(main, signal.SIGINT)

    timer = threading.Timer(2.0, interrupt)  # the workers have started their jobs
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            map_jobs(_stubborn, [0, 1], "process")
        stopped = time.monotonic()
    finally:
        timer.cancel()
    assert sent and stopped - sent[0] < 1.0, stopped - sent[0]
    assert multiprocessing.active_children() == []
