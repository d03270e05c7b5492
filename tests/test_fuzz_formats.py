"""Fuzzing every file format and the IFP commands (issue 15) with a seeded
mutator over the shipped files: each outcome is success or ``path:line:
message`` lines (a FileError), never another exception, never longer than
TIME_LIMIT seconds per input, and the whole run grows the process' peak
memory by less than MEMORY_LIMIT. The loaders are called in-process (the same
functions `aria check` and the show call); a few `aria check` subprocesses
check the exit-code and one-line-per-problem contract."""

from __future__ import annotations

import json
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from aria.actions.actionfile import parse_action_file
from aria.actor import ACTOR_FILE, load_actor, parse_rig
from aria.errors import FileError
from aria.expressions import ExpressionTable
from aria.intelligence.devices.log import parse_log
from aria.intelligence.devices.profile import profile_from_document
from aria.ifp import Commands
from aria.ifp.record import apply_request, read_session
from aria.intelligence.score.musicxml import load_musicxml
from aria.intelligence.score.performance import load_performance
from aria.show import Show
from aria.stage.clips import clips_from_gltf, load_clips_file
from aria.stage.gltf import GlbWriter, MeshData, load_gltf
from aria.tomlfile import TomlDocument

from core_fixtures import PROJECT

TIME_LIMIT = 3.0               # seconds per input (a hang fails the test, it does not stall it)
MEMORY_LIMIT = 512 << 20       # bytes the peak resident memory may grow over one format's run
HOSTILE_NUMBERS = ["nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "0", "-0", "-1", "1e6", "99999999999999999999",
                   "0x10", "1_0", "١", "+", "."]
HOSTILE_LINES = ["[", "]]", "[[cue]]", "= 1", 'x = "', "a = [" * 40, "{", "\x00", "\x1b[2J", "é" * 500,
                 "ActionGroup", "Action", "Action a -1 nan 1e308", "x 0 0 0 0 seno 1e-300 triggered_by",
                 "[device]", "[conductor]", "anticipation = nan", "name = 5", "\ufeff", "\u202e", "  \t  "]


class TooSlow(Exception):
    pass


def _alarm(signum, frame):
    raise TooSlow()


def mutate(text: str, rng: random.Random) -> str:
    """One to four edits a hurried or hostile user might make."""
    lines = text.splitlines()
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(9)
        if not lines:
            lines = [rng.choice(HOSTILE_LINES)]
        i = rng.randrange(len(lines))
        if op == 0:                                   # a number becomes a hostile one
            numbers = list(re.finditer(r"-?[0-9]+(?:\.[0-9]+)?(?:e-?[0-9]+)?", lines[i]))
            if numbers:
                m = rng.choice(numbers)
                lines[i] = lines[i][:m.start()] + rng.choice(HOSTILE_NUMBERS) + lines[i][m.end():]
        elif op == 1:
            del lines[i]
        elif op == 2:
            lines.insert(i, lines[rng.randrange(len(lines))])
        elif op == 3:
            lines.insert(i, rng.choice(HOSTILE_LINES))
        elif op == 4:                                 # cut mid-line (a crash while saving)
            cut = rng.randrange(len(lines[i]) + 1)
            lines = lines[:i] + [lines[i][:cut]]
        elif op == 5:
            j = rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == 6:                                 # a random character anywhere
            pos = rng.randrange(len(lines[i]) + 1)
            lines[i] = lines[i][:pos] + chr(rng.choice([0, 7, 10, 34, 39, 61, 91, 93, 123, 0x85, 0x2028,
                                                        0xFFFD, rng.randrange(32, 0x3000)])) + lines[i][pos:]
        elif op == 7:                                 # a word becomes junk
            words = lines[i].split()
            if words:
                words[rng.randrange(len(words))] = rng.choice(["", "x" * 300, "nan", "-", "#", '"', "true"])
                lines[i] = " ".join(words)
        else:                                         # many copies of a line
            lines[i:i + 1] = [lines[i]] * rng.randint(2, 200)
    return "\n".join(lines) + ("\n" if rng.random() < 0.8 else "")


def assert_outcome(run: Callable[[], object], path: Path, text: str) -> None:
    """Success, or a FileError whose every problem is one ``path:line: message`` line."""
    signal.setitimer(signal.ITIMER_REAL, TIME_LIMIT)
    try:
        run()
    except FileError as exc:
        for problem in exc.problems:
            line = str(problem)
            # the file itself, or one it names beside it (a performance's score)
            assert Path(problem.path).parent == path.parent and isinstance(problem.line, int) \
                and problem.line >= 0, line
            assert problem.message and "\n" not in problem.message and "Traceback" not in line, line
    except TooSlow:
        pytest.fail(f"{path.name}: over {TIME_LIMIT} s on input:\n{text[:2000]}")
    except Exception as exc:        # the bug the fuzzer is for: show the input that found it
        pytest.fail(f"{path.name}: {type(exc).__name__}: {exc}\ninput:\n{text[:2000]}")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)


def fuzz(seed_text: str, path: Path, load: Callable[[Path], object], count: int, seed: int) -> int:
    """``count`` mutations of ``seed_text`` written to ``path`` and loaded;
    returns how many loaded without a problem (so the seeds stay valid)."""
    rng = random.Random(seed)
    previous = signal.signal(signal.SIGALRM, _alarm)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    good = 0
    try:
        for _ in range(count):
            text = mutate(seed_text, rng)
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
            ok = []
            assert_outcome(lambda: (load(path), ok.append(1)), path, text)
            good += bool(ok)
    finally:
        signal.signal(signal.SIGALRM, previous)
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - peak
    assert grown < MEMORY_LIMIT, f"{path.name}: peak memory grew {grown >> 20} MiB"
    return good


@pytest.fixture(scope="module")
def actor():
    return load_actor("giggio")


GIGGIO = PROJECT / "actors" / "giggio"


def test_fuzz_action_files(tmp_path, actor):
    known = lambda e: actor.expressions.resolve(e) is not None     # noqa: E731
    seed = (GIGGIO / "actions.txt").read_text(encoding="utf-8")
    good = fuzz(seed, tmp_path / "actions.txt",
                lambda p: parse_action_file(p.read_text(encoding="utf-8"), p, known), 1500, seed=1)
    assert 0 < good < 1500


def test_fuzz_actor_files(tmp_path):
    seed = (GIGGIO / ACTOR_FILE).read_text(encoding="utf-8")
    good = fuzz(seed, tmp_path / ACTOR_FILE, lambda p: parse_rig(TomlDocument.load(p)), 1000, seed=2)
    assert 0 < good < 1000


def test_fuzz_expression_files(tmp_path, actor):
    seed = (GIGGIO / "expressions.toml").read_text(encoding="utf-8")
    good = fuzz(seed, tmp_path / "expressions.toml", lambda p: ExpressionTable.load(p, actor.channels), 1500, seed=3)
    assert 0 < good < 1500


def test_fuzz_device_profiles(tmp_path):
    seeds = sorted((PROJECT / "devices").glob("*.toml"))
    good = 0
    for k, profile in enumerate(seeds):
        good += fuzz(profile.read_text(encoding="utf-8"), tmp_path / "profile.toml",
                     lambda p: profile_from_document(TomlDocument.load(p)), 100, seed=40 + k)
    assert 0 < good < 100 * len(seeds)


def test_fuzz_clips_files(tmp_path, actor):
    seed = (GIGGIO / "clips.toml").read_text(encoding="utf-8")
    good = fuzz(seed, tmp_path / "clips.toml", lambda p: load_clips_file(p, actor.rig), 1000, seed=5)
    assert 0 < good < 1000


def test_fuzz_performance_files(tmp_path, actor, valquiria, aria_cache):
    """Against the score and actors loaded once (the score from the cache)."""
    folder = PROJECT / "scores" / "mattinata"
    for name in ("mattinata.mxl", "SOURCES.md"):
        shutil.copy(folder / name, tmp_path / name)
    actors = {"giggio": actor, "valquiria": valquiria, "Giggio": actor, "Valquiria": valquiria}
    seed = (folder / "performance.toml").read_text(encoding="utf-8")
    (tmp_path / "performance.toml").write_text(seed, encoding="utf-8")
    load_performance(tmp_path / "performance.toml", actors)      # the score parsed once, then cached
    good = fuzz(seed, tmp_path / "performance.toml", lambda p: load_performance(p, actors), 400, seed=6)
    assert 0 < good < 400


def _glb() -> bytes:
    writer = GlbWriter()
    writer.add_node("root")
    writer.add_node("head", "root", translation=(0, 1, 0))
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    writer.set_mesh("head", "head", [MeshData(p, np.array([[0, 0, 1]] * 3, float), np.array([0, 1, 2]),
                                              targets={"smile": (p * 0.1, np.zeros((3, 3)))})], ("smile",))
    writer.add_animation("nod", [("head", "rotation", "LINEAR", np.array([0.0, 1.0]),
                                  np.array([[0, 0, 0, 1], [0.2, 0, 0, 0.98]], float))],
                         extras={"loop": True, "fade": 0.3})
    return writer.to_bytes()


def _mutate_json(value, rng: random.Random):
    """One leaf of a glTF's JSON replaced by something hostile."""
    hostile = [None, -1, 0, 2**31, 1e308, float("nan"), "", "x" * 1000, [], {}, [0] * 50, True, {"a": [1]}]
    if isinstance(value, dict) and value and rng.random() < 0.8:
        key = rng.choice(list(value))
        value[key] = _mutate_json(value[key], rng)
        return value
    if isinstance(value, list) and value and rng.random() < 0.8:
        i = rng.randrange(len(value))
        value[i] = _mutate_json(value[i], rng)
        return value
    return rng.choice(hostile)


def test_fuzz_gltf_models(tmp_path):
    glb = _glb()
    length = int.from_bytes(glb[12:16], "little")
    document, binary = json.loads(glb[20:20 + length]), glb[20 + length:]
    rng = random.Random(7)
    previous = signal.signal(signal.SIGALRM, _alarm)
    good = 0
    try:
        for i in range(600):                  # pygltflib takes ~20 ms a file
            path = tmp_path / ("model.gltf" if i % 3 == 0 else "model.glb")
            changed = json.loads(json.dumps(document))
            for _ in range(rng.randint(1, 3)):
                changed = _mutate_json(changed, rng)
            if path.suffix == ".gltf":
                data = json.dumps(changed, allow_nan=True).encode()
            else:
                chunk = json.dumps(changed, allow_nan=True).encode()
                chunk += b" " * (-len(chunk) % 4)
                data = (b"glTF" + (2).to_bytes(4, "little") + (12 + 8 + len(chunk) + len(binary)).to_bytes(4, "little")
                        + len(chunk).to_bytes(4, "little") + b"JSON" + chunk + binary)
                if rng.random() < 0.3:                  # and sometimes the bytes themselves
                    cut = rng.randrange(len(data))
                    data = data[:cut] + bytes([rng.randrange(256)]) + data[cut + 1:]
            path.write_bytes(data)
            ok = []
            # the model as the stage takes it: its animations become clips
            assert_outcome(lambda: (clips_from_gltf(load_gltf(path)), ok.append(1)), path, json.dumps(changed)[:2000])
            good += bool(ok)
    finally:
        signal.signal(signal.SIGALRM, previous)
    assert 0 < good < 600


def test_fuzz_musicxml(tmp_path):
    """music21 takes ~50 ms a file, so fewer inputs here: 150 mutations of a
    small song, each a real parse."""
    from test_hostile_files import musicxml
    seed = musicxml().replace("><", ">\n<")
    good = fuzz(seed, tmp_path / "song.musicxml", load_musicxml, 150, seed=8)
    assert good < 150


def test_fuzz_device_logs(tmp_path):
    """A device log never raises: bad lines are counted and skipped."""
    seed = (PROJECT / "devices" / "logs" / "osc-session.jsonl").read_text(encoding="utf-8")
    seed = "\n".join(seed.splitlines()[:60])
    rng = random.Random(9)
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for _ in range(2000):
            text = mutate(seed, rng)
            assert_outcome(lambda: parse_log(text.splitlines(), "log.jsonl"), tmp_path / "log.jsonl", text)
    finally:
        signal.signal(signal.SIGALRM, previous)


def test_fuzz_ifp_session_logs(tmp_path):
    lines = ['{"aria_ifp_log": 1, "actors": ["Giggio"], "seed": 1}']
    lines += [json.dumps({"t": 0.5 * i, "conn": 1, "request": r, "id": 100 + i})
              for i, r in enumerate(["ACTOR Giggio ExecuteAction Emocoes feliz Intensity 0.5",
                                     "ACTOR Giggio StopAction 100", "ACTOR Giggio ExecuteAnimation bow TimeScale 2"])]
    good = fuzz("\n".join(lines) + "\n", tmp_path / "session.jsonl", read_session, 1500, seed=10)
    assert 0 < good < 1500


IFP_SEEDS = ["ACTOR Giggio ExecuteAction Emocoes feliz Intensity 0.5 TimeDur 2",
             "ACTOR Giggio ExecuteActionFromActionGroup Emocoes 1 2 3 4 5",
             "ACTOR Giggio ExecuteAnimation dance TimeScale 2", "ACTOR Giggio StopAction 100000",
             "ACTOR Giggio StopAction Emocoes feliz", "ACTOR Giggio StopActionGroup Emocoes",
             "ACTOR Giggio SetTransparency Emocoes 0.5", "ACTOR Giggio StopAll", "GET Actors",
             "GET Actor Giggio", "GET Groups Giggio", "ACTOR Giggio SetOrder Emocoes Respiracao"]


def test_fuzz_ifp_commands():
    """Thousands of mutated commands through the server's dispatch, each
    followed by frames of the real show (clip player included): every answer
    is a status code, and no command breaks a later frame."""
    show = Show([load_actor("giggio")], seed=11)
    commands = Commands(show)
    rng = random.Random(12)
    codes: dict[int, int] = {}
    t = 0.0
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for i in range(2000):
            words = rng.choice(IFP_SEEDS).split()
            for _ in range(rng.randint(0, 3)):
                k = rng.randrange(len(words))
                words[k] = rng.choice(HOSTILE_NUMBERS + ["", "TimeScale", "Intensity", "TimeDur", "IFP/1.0",
                                                         "x" * 300, "Giggio", "dance", "idle", "١", "\u202e"])
            request = " ".join(w for w in words if w)
            signal.setitimer(signal.ITIMER_REAL, TIME_LIMIT)
            try:
                result = apply_request(commands, request, t)
                code, body = result.code, result.lines
                if i % 2:
                    show.step(t)           # what the command queued meets a frame
                    t += 1 / 30
            except TooSlow:
                pytest.fail(f"over {TIME_LIMIT} s after {request!r}")
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            assert code in (200, 300, 400, 401, 402, 403, 404, 405), (request, code)
            assert all(isinstance(line, str) and "\n" not in line for line in body)
            codes[code] = codes.get(code, 0) + 1
    finally:
        signal.signal(signal.SIGALRM, previous)
    assert codes.get(200, 0) > 100 and codes.get(400, 0) > 100, codes
    frame = show.step(t + 1.0)
    assert all(np.all(np.isfinite(frame.vector(a.name))) for a in show.actors)


@pytest.mark.parametrize("name, seed", [("actions.txt", "actions.txt"), ("expressions.toml", "expressions.toml"),
                                        ("clips.toml", "clips.toml"), ("actor.toml", "actor.toml")])
def test_aria_check_contract_on_mutated_files(tmp_path, name, seed):
    """The CLI: exit 0 with "OK", or exit 1 and every stderr line ``path:line: message``."""
    rng = random.Random(13)
    folder = tmp_path / "probe"
    shutil.copytree(GIGGIO, folder)
    for _ in range(2):
        text = mutate((GIGGIO / seed).read_text(encoding="utf-8"), rng)
        (folder / name).write_text(text, encoding="utf-8")
        done = subprocess.run([sys.executable, "-m", "aria", "check", str(folder / name)], capture_output=True,
                              text=True, cwd=PROJECT, timeout=60)
        assert done.returncode in (0, 1) and "Traceback" not in done.stderr, done.stderr
        if done.returncode:
            lines = done.stderr.strip().splitlines()
            assert lines and all(re.match(rf"{re.escape(str(folder))}/[^:]+:[0-9]+: \S", ln) for ln in lines), lines
        else:
            assert "OK" in done.stdout
