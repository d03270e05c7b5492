"""The benchmark runs end to end (tiny sizes) and prints its goal line."""

from __future__ import annotations

import re

from aria.ifp import bench


def test_bench_smoke(capsys):
    assert bench.main(["--clients", "1", "50", "--requests", "4", "--seconds", "0.3", "--trials", "3",
                       "--fps", "100"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert re.fullmatch(r"ifp p99 ms 50 clients: \d+\.\d\d", lines[-1])
    assert re.match(r"ifp command → visible: 3/3 by the first frame begun after the response", lines[-2])
    assert len(lines) == 6
