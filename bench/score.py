"""Score readiness: load + phonemize + schedule, per shipped and shared score.

"Ready" is what a performance needs before its first frame: the MusicXML
parsed and played out, every vocal part phonemized and compiled to mouth
events, and the whole timeline placed once at the printed tempo (what the
player and `aria lipsync` do). Cold runs use an empty cache folder (music21
parses the file, espeak-ng runs); cached runs read the pickle. Both are
measured in this process (music21 already imported) and, for Mattinata, in
a fresh interpreter with the imports included. Targets: a
score ready in ≤ 2 s cold and ≤ 0.2 s from the cache.

    .venv/bin/python bench/score.py [--repeat N]

The last line is `score ready ms (mattinata, cached): X`."""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SHARED = ROOT / ".." / "shared" / "scores"


def ready(path: Path, language: str | None) -> tuple[float, int]:
    from aria.intelligence.score.cache import load_score
    from aria.intelligence.score.lipsync import TempoMap, realize
    t0 = time.perf_counter()
    score, tracks = load_score(path, 1, language)
    tempo = TempoMap.of(score)
    shapes = sum(len(realize(track, tempo.time_of)) for track in tracks.values())
    return (time.perf_counter() - t0) * 1e3, shapes


def _fresh_process(path: Path, language: str | None, cache: str) -> float:
    import subprocess
    code = ("import time; t0 = time.perf_counter()\n"
            "from aria.intelligence.score.cache import load_score\n"
            "from aria.intelligence.score.lipsync import TempoMap, realize\n"
            f"score, tracks = load_score({str(path)!r}, 1, {language!r})\n"
            "tempo = TempoMap.of(score)\n"
            "[realize(t, tempo.time_of) for t in tracks.values()]\n"
            "print((time.perf_counter() - t0) * 1e3)\n")
    env = dict(os.environ, ARIA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="cached runs per score (median reported)")
    args = parser.parse_args()
    scores: list[tuple[str, Path, str | None]] = [
        ("mattinata", ROOT / "scores" / "mattinata" / "mattinata.mxl", "it"),
        ("le-serment", ROOT / "scores" / "le-serment" / "le-serment.mxl", "fr"),
    ]
    scores += [(p.stem.split("__")[0], p, None) for p in sorted(SHARED.glob("*.mxl"))]
    with tempfile.TemporaryDirectory(prefix="aria-bench-cache-") as cache:
        os.environ["ARIA_CACHE_DIR"] = cache            # an empty cache: the first run is cold
        import music21  # noqa: F401  (the import itself is not the score's time)
        from aria.intelligence.score import cache as _  # noqa: F401
        results = []
        for name, path, language in scores:
            cold, shapes = ready(path, language)
            cached = statistics.median(ready(path, language)[0] for _repeat in range(args.repeat))
            results.append((name, cold, cached, shapes))
            print(f"{name:<45} cold {cold:7.1f} ms   cached {cached:6.1f} ms   {shapes:4d} shapes")
        # a fresh interpreter each time: imports included (music21 is only
        # imported when a file has to be parsed, never for a cached score)
        for label, folder in (("cold", os.path.join(cache, "fresh")), ("cached", cache)):
            ms = _fresh_process(scores[0][1], scores[0][2], folder)
            print(f"mattinata in a fresh process, {label} (imports included): {ms:.1f} ms")
    worst_cold = max(r[1] for r in results)
    worst_cached = max(r[2] for r in results)
    print(f"worst: cold {worst_cold:.1f} ms (target 2000), cached {worst_cached:.1f} ms (target 200)")
    mattinata = next(r for r in results if r[0] == "mattinata")
    print(f"score ready ms (mattinata, cached): {mattinata[2]:.1f}")
    return 0 if worst_cold <= 2000 and worst_cached <= 200 else 1


if __name__ == "__main__":
    sys.exit(main())
