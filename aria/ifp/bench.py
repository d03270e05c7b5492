"""IFP/1.0 benchmark: request → response latency with 1, 50 and 200 clients,
and command → first frame that shows it.

    python -m aria.ifp.bench [--requests N] [--fps F]

Latency: ``aria serve --headless`` runs in a child process (its own GIL, its
frame loop stepping Giggio and Valquiria), and asyncio clients in this
process send requests — half ``GET Actors``, half ``ExecuteAction`` of a
short action — each timed from write to full response. Paced runs (each
client ``--rate`` requests per second, like controllers and kiosks) give the
latency; back-to-back runs (the next request as soon as the answer came)
give the throughput, their latency being mostly queueing.
Visibility: an in-process show records when every frame begins and what it
shows; a client starts an action (TimeIn 0), and the frame that shows it must
be no later than the first frame begun after the response arrived. The last line is the goal's number:
``ifp p99 ms 50 clients: X``."""

from __future__ import annotations

import argparse
import asyncio
import random
import re
import statistics
import subprocess
import sys
import threading
import time

import numpy as np

from aria.paths import PROJECT_ROOT
from aria.ifp.client import AsyncClient, Client
from aria.ifp.server import IFPServer, Limits, ServerThread

PROJECT = PROJECT_ROOT
REQUESTS = ("GET Actors",
            "ACTOR Giggio ExecuteAction Labial AI TimeIn 0 TimeDur 0.05 TimeOut 0")


def _start_server(fps: float) -> tuple[subprocess.Popen, int]:
    process = subprocess.Popen([sys.executable, "-m", "aria", "serve", "--headless", "--port", "0",
                                "--fps", f"{fps:g}", "--max-clients", "512"],
                               cwd=PROJECT, stderr=subprocess.PIPE, text=True)
    line = process.stderr.readline()
    match = re.search(r"IFP/1\.0 on [^ ]+:(\d+)", line)
    if not match:
        process.kill()
        raise RuntimeError(f"aria serve did not start: {line.strip()}")
    return process, int(match.group(1))


async def _client(port: int, requests: int, latencies: list[float], start: asyncio.Event) -> None:
    client = await AsyncClient.connect("127.0.0.1", port, timeout=30)
    try:
        await start.wait()
        for i in range(requests):
            t0 = time.perf_counter()
            response = await client.request(REQUESTS[i % 2])
            latencies.append(time.perf_counter() - t0)
            if not response.ok:
                raise RuntimeError(f"benchmark request failed: {response}")
    finally:
        await client.close()


async def _paced_client(port: int, rate: float, seconds: float, latencies: list[float], start: asyncio.Event,
                        phase: float) -> None:
    client = await AsyncClient.connect("127.0.0.1", port, timeout=30)
    try:
        await start.wait()
        loop = asyncio.get_running_loop()
        t_start = loop.time() + phase
        i = 0
        while True:
            due = t_start + i / rate
            if due - t_start > seconds:
                break
            delay = due - loop.time()
            if delay > 0:
                await asyncio.sleep(delay)
            t0 = time.perf_counter()
            response = await client.request(REQUESTS[i % 2])
            latencies.append(time.perf_counter() - t0)
            if not response.ok:
                raise RuntimeError(f"benchmark request failed: {response}")
            i += 1
    finally:
        await client.close()


async def _paced(port: int, clients: int, rate: float, seconds: float) -> list[float]:
    """Each client sends ``rate`` requests per second (a controller, a kiosk)."""
    latencies: list[float] = []
    start = asyncio.Event()
    tasks = [asyncio.create_task(_paced_client(port, rate, seconds, latencies, start, i / clients / rate))
             for i in range(clients)]
    await asyncio.sleep(0.2)
    start.set()
    await asyncio.gather(*tasks)
    return latencies


async def _latency(port: int, clients: int, requests: int, elapsed: list[float]) -> list[float]:
    """Closed loop: every client sends its next request as soon as it has the answer."""
    latencies: list[float] = []
    start = asyncio.Event()
    tasks = [asyncio.create_task(_client(port, requests, latencies, start)) for _ in range(clients)]
    await asyncio.sleep(0.2)        # every client connected before the clock starts
    t0 = time.perf_counter()
    start.set()
    await asyncio.gather(*tasks)
    elapsed.append(time.perf_counter() - t0)
    return latencies


def _visibility(fps: float, trials: int) -> tuple[int, list[float]]:
    """Start an action (TimeIn 0) ``trials`` times. Returns how many showed by
    the first frame that began after the response came, and the times from
    sending the request to the start of the frame that showed it."""
    from aria.actor import load_actor
    from aria.show import Frame, Show, run_headless

    show = Show([load_actor("giggio"), load_actor("valquiria")], seed=1)
    ahh = show.actor("Giggio").channels.index("ahh")
    starts: list[float] = []                 # wall time each frame began, by frame index
    values: list[tuple[int, float]] = []
    lock = threading.Lock()
    show.before_frame(lambda t: starts.append(time.perf_counter()))

    def on_frame(frame: Frame) -> None:
        with lock:
            values.append((frame.index, float(frame.vector("Giggio")[ahh])))

    stop = threading.Event()
    loop = threading.Thread(target=run_headless, args=(show, fps),
                            kwargs={"should_stop": stop.is_set, "on_frame": on_frame}, daemon=True)
    loop.start()
    in_time = 0
    delays = []
    with ServerThread(IFPServer(show, port=0, limits=Limits())) as server, Client("127.0.0.1", server.port) as c:
        rng = random.Random(2571)
        for _ in range(trials):
            time.sleep(rng.uniform(0.03, 0.07))     # no phase lock with the frames
            t_send = time.perf_counter()
            action_id = c.execute("Giggio", "Labial", "AI", time_in=0, time_dur=0.03, time_out=0)
            t_response = time.perf_counter()
            c.wait_ended(action_id, timeout=5)
            with lock:
                first_after = next(i for i, t in enumerate(starts) if t > t_response)
                shown = next(i for i, value in values if starts[i] > t_send and value > 0)
            in_time += shown <= first_after
            delays.append(starts[shown] - t_send)
    stop.set()
    loop.join(5)
    return in_time, delays


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.array(values), q))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aria.ifp.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--requests", type=int, default=200, help="requests per client (default 200)")
    parser.add_argument("--fps", type=float, default=60.0, help="the server's frame rate (default 60)")
    parser.add_argument("--clients", type=int, nargs="*", default=[1, 50, 200])
    parser.add_argument("--trials", type=int, default=30, help="visibility trials (default 30)")
    parser.add_argument("--rate", type=float, default=10.0, help="paced requests per second per client (default 10)")
    parser.add_argument("--seconds", type=float, default=3.0, help="length of each paced run (default 3)")
    args = parser.parse_args(argv)

    process, port = _start_server(args.fps)
    results: dict[int, float] = {}
    try:
        for clients in args.clients:
            latencies = asyncio.run(_paced(port, clients, args.rate, args.seconds))
            p50, p99 = _percentile(latencies, 50) * 1000, _percentile(latencies, 99) * 1000
            results[clients] = p99
            print(f"ifp {clients:3d} clients paced {args.rate:g}/s each: {len(latencies)} requests, "
                  f"p50 {p50:.2f} ms, p99 {p99:.2f} ms, max {max(latencies) * 1000:.2f} ms", flush=True)
        for clients in args.clients:
            requests = max(10, args.requests * 50 // clients) if clients > 50 else args.requests
            took: list[float] = []
            latencies = asyncio.run(_latency(port, clients, requests, took))
            elapsed = took[0]
            p50, p99 = _percentile(latencies, 50) * 1000, _percentile(latencies, 99) * 1000
            print(f"ifp {clients:3d} clients back to back: {len(latencies)} requests, "
                  f"{len(latencies) / elapsed:.0f} requests/s, p50 {p50:.2f} ms, p99 {p99:.2f} ms", flush=True)
    finally:
        process.terminate()
        process.wait(10)

    in_time, delays = _visibility(args.fps, args.trials)
    print(f"ifp command → visible: {in_time}/{len(delays)} by the first frame begun after the response; "
          f"send → that frame's start median {statistics.median(delays) * 1000:.1f} ms, "
          f"max {max(delays) * 1000:.1f} ms at {args.fps:g} fps", flush=True)
    if 50 in results:
        print(f"ifp p99 ms 50 clients: {results[50]:.2f}")     # the paced run
    return 0


if __name__ == "__main__":
    sys.exit(main())
