import threading
import time

from aria.supervise import Supervisor


def wait_for(condition, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.01)
    return False


def test_a_crashing_part_is_restarted_with_backoff_and_the_others_go_on(caplog):
    delays = []
    supervisor = Supervisor(initial_delay=0.01, max_delay=0.04)
    supervisor.sleep = lambda d: (delays.append(d), supervisor.stopping.wait(d))
    crashes = {"n": 0}
    ticks = {"n": 0}

    def flaky(stop: threading.Event) -> None:
        crashes["n"] += 1
        if crashes["n"] <= 4:
            raise RuntimeError(f"device vanished #{crashes['n']}")
        stop.wait()

    def steady(stop: threading.Event) -> None:
        while not stop.is_set():
            ticks["n"] += 1
            stop.wait(0.005)

    flaky_state = supervisor.add("baton", flaky)
    steady_state = supervisor.add("ifp", steady)
    assert wait_for(lambda: flaky_state.starts == 5 and flaky_state.running)
    before = ticks["n"]
    assert wait_for(lambda: ticks["n"] > before)
    supervisor.stop()
    assert flaky_state.crashes == 4 and flaky_state.last_error == "RuntimeError: device vanished #4"
    assert delays[:4] == [0.01, 0.02, 0.04, 0.04]          # doubling up to the ceiling
    assert steady_state.starts == 1 and steady_state.crashes == 0
    assert not flaky_state.running and not steady_state.running
    assert "baton crashed" in caplog.text


def test_stop_ends_parts_that_watch_the_event():
    supervisor = Supervisor()
    state = supervisor.add("server", lambda stop: stop.wait())
    assert wait_for(lambda: state.running)
    started = time.monotonic()
    supervisor.stop()
    assert time.monotonic() - started < 1.0 and state.starts == 1
