"""The compositor's two paths, plain Python for few instances and vectorised
for many, give the same frames: random action files (every curve, triggers,
forever actions, zero-length phases) driven by random commands, each run
through both paths side by side. Also the plain-Python curves and envelopes
against the vectorised ones they stand in for."""

from __future__ import annotations

import numpy as np
import pytest

from aria.actions.compositor import Compositor, Overrides
from aria.actions.curves import CURVE_CLASSES, Impulse, Linear, Noise, RiseTable, Sine, Spline, make_curve
from aria.actions.envelopes import action_envelope, action_envelope_at, envelope, envelope_at

from core_fixtures import actions, plain_expressions

EXPRESSIONS = ("pisca", "rotx", "roty", "rotz", "olho_hor", "bocejo", "assobio", "triste", "feliz", "medo")


def random_curve(rng: np.random.Generator) -> str:
    kind = rng.choice(["constante", "sin", "cos", "linear", "spline", "ruido", "impulso"])
    if kind in ("linear", "spline"):
        n = int(rng.integers(1, 5))
        xs = np.cumsum(rng.uniform(0.1, 2.0, n)) - 0.5
        return kind + "".join(f" {x:.3f} {y:.3f}" for x, y in zip(xs, rng.uniform(-1.5, 1.5, n)))
    if kind == "constante":
        return f"constante {rng.uniform(-1.5, 1.5):.3f}"
    if kind in ("sin", "cos"):
        return f"{kind} {rng.uniform(0.05, 3.0):.3f} {rng.uniform(-1.5, 1.5):.3f} {rng.uniform(-1, 1):.3f}"
    if kind == "ruido":
        return f"ruido {rng.uniform(0.05, 2.0):.3f} {rng.uniform(0.1, 1.5):.3f} {rng.uniform(-0.5, 0.5):.3f}"
    return (f"impulso {rng.uniform(0.1, 1.5):.3f} 1 {rng.uniform(-0.3, 0.5):.3f} "
            f"{rng.choice([0.0, rng.uniform(0.02, 0.4)]):.3f}")


def phases(rng: np.random.Generator, forever_chance: float) -> str:
    if rng.random() < forever_chance:
        return "0 0 0"
    return " ".join(f"{rng.choice([0.0, rng.uniform(0.01, 1.5)]):.3f}" for _ in range(3))


def random_action_file(rng: np.random.Generator) -> str:
    lines = []
    for g in range(int(rng.integers(1, 4))):
        names = [f"a{g}_{i}" for i in range(int(rng.integers(1, 4)))]
        default = f" {names[0]}" if rng.random() < 0.5 else ""
        lines.append(f"ActionGroup G{g} {rng.choice([0.0, 0.3, 1.0])}{default}")
        for name in names:
            timing = phases(rng, 0.3)
            if default and name == names[0] and timing != "0 0 0":
                # A default that falls the instant it starts would restart in the same instant for ever.
                timing = f"{timing.split()[0]} {rng.uniform(0.2, 1.5):.3f} {timing.split()[2]}"
            lines.append(f"  Action {name} {timing}")
            for _ in range(int(rng.integers(1, 4))):
                micro = f"    {rng.choice(EXPRESSIONS)} {rng.choice([0.0, 0.2]):.1f} {phases(rng, 0.5)} {random_curve(rng)}"
                if rng.random() < 0.3:
                    micro += f" triggered_by impulso {rng.uniform(0.2, 1.5):.3f} 1 {rng.uniform(0.0, 0.4):.3f}"
                lines.append(micro)
    lines.append("Action free 0.2 0.5 0.3")
    lines.append(f"  feliz 0 0 0 0 {random_curve(rng)}")
    return "\n".join(lines) + "\n"


def random_commands(rng: np.random.Generator, file, actors: list[str], span: float) -> list:
    groups = [g.name for g in file.groups] + ["All"]
    commands = []
    for _ in range(int(rng.integers(5, 25))):
        at = float(rng.uniform(0, span))
        actor = str(rng.choice(actors))
        group = str(rng.choice(groups))
        kind = rng.choice(["execute", "execute", "execute", "stop_action", "stop_group", "stop_all",
                           "transparency", "mode", "order"])
        if kind == "execute":
            names = ([a.name for a in file.all_actions()] if group == "All"
                     else list(file.group(group).action_names))
            overrides = Overrides()
            if rng.random() < 0.5:
                overrides = Overrides(intensity=float(rng.uniform(0.2, 1.5)), time_in=float(rng.uniform(0, 0.5)),
                                      time_dur=float(rng.uniform(0, 1.0)), time_out=float(rng.uniform(0, 0.5)))
            commands.append((at, "execute", (actor, group, str(rng.choice(names)), overrides)))
        elif kind == "stop_action":
            commands.append((at, kind, (actor, group, "free" if group == "All" else
                                        str(rng.choice(file.group(group).action_names)))))
        elif kind == "stop_group":
            commands.append((at, kind, (actor, group)))
        elif kind == "stop_all":
            commands.append((at, kind, (actor,)))
        elif kind == "transparency":
            commands.append((at, "set_transparency", (actor, group, float(rng.uniform(0, 1)))))
        elif kind == "mode":
            commands.append((at, "set_mode", (actor, group, str(rng.choice(["over", "add"])))))
        else:
            commands.append((at, "set_order", (actor, list(rng.permutation(groups)))))
    return sorted(commands, key=lambda c: c[0])


def run(text: str, commands: list, actors: list[str], times: np.ndarray, plain_limit: int,
        entry_slack: int = Compositor.ENTRY_SLACK):
    comp = Compositor(seed=5, plain_limit=plain_limit)
    comp.ENTRY_SLACK = entry_slack
    for name in actors:
        comp.add_actor(name, actions(text), plain_expressions())
    frames, levels, pending = [], [], list(commands)
    for t in times:
        while pending and pending[0][0] <= t:
            at, method, args = pending.pop(0)
            getattr(comp, method)(*args, at=at)
        frames.append(comp.evaluate(float(t)))
        levels.append([(r.instance, r.level) for name in actors for g in comp.groups(name) for r in g.running])
    return np.array(frames), levels


@pytest.mark.parametrize("case", range(30))
def test_plain_and_vectorised_paths_composite_the_same(case):
    rng = np.random.default_rng(1000 + case)
    text = random_action_file(rng)
    file = actions(text)
    actors = [f"A{i}" for i in range(int(rng.integers(1, 4)))]
    span = 6.0
    times = np.cumsum(rng.uniform(0.004, 0.08, int(span / 0.04)))
    commands = random_commands(rng, file, actors, span)
    plain, plain_levels = run(text, commands, actors, times, plain_limit=10**9)
    # (its entries made afresh whenever ended instances' make up a fifth of them)
    arrays, array_levels = run(text, commands, actors, times, plain_limit=-1, entry_slack=0)
    # and one that changes path whenever the number of running instances crosses 3 (or, back to
    # the plain path, 2.25)
    mixed, mixed_levels = run(text, commands, actors, times, plain_limit=3)
    assert plain.shape == arrays.shape == mixed.shape
    np.testing.assert_allclose(plain, arrays, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(mixed, arrays, rtol=1e-9, atol=1e-12)
    for a, b, c in zip(plain_levels, array_levels, mixed_levels):
        assert len(a) == len(b) == len(c)     # (instance ids are the process's: each run draws its own)
        np.testing.assert_allclose([x for _, x in a], [x for _, x in b], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose([x for _, x in c], [x for _, x in b], rtol=1e-12, atol=1e-15)
    assert np.abs(arrays).max() > 0          # something moved


def test_each_curve_for_one_seed_equals_its_vectorised_form():
    rng = np.random.default_rng(7)
    curves = [make_curve(cls.names[0], []) for cls in CURVE_CLASSES if cls not in (Linear, Spline)]
    curves += [Sine(0.7, 2, 0.1), Noise(0.3, 0.6, -0.2), Impulse(0.9, 1, 0.15, 0.1), Impulse(0.4, 1, -0.2, 0.05),
               Linear(0, 0, 1, 2, 3, -1), Linear(2, 5), Spline(0, 0, 3.5, 1, 4, -2, 5, -2, 7, 0), Spline(1, 2)]
    for curve in curves:
        seed = int(rng.integers(0, 2**63))
        t = np.sort(rng.uniform(-3, 30, 3000))
        at = curve.scalar(seed)
        np.testing.assert_allclose([at(float(x)) for x in t], curve.value(t, np.uint64(seed)),
                                   rtol=1e-12, atol=1e-15, err_msg=repr(curve))


def test_rise_table_finds_the_edges_latest_rise_finds():
    rng = np.random.default_rng(8)
    for curve in (Impulse(1, 1, 0.15), Sine(0.2), Noise(0.5, 1, 0.3), Noise(0.05, 1, 0.0)):
        seed = int(rng.integers(0, 2**63))
        table = RiseTable(curve, seed)
        t0 = np.sort(rng.uniform(-2, 20, 600))
        t1 = t0 + rng.uniform(0, 1.5, 600)
        expected = curve.latest_rise(t0, t1, np.uint64(seed))
        got = np.array([table.latest(a, b) for a, b in zip(t0, t1)])
        assert 0 < np.isnan(expected).sum() < len(t0)         # both answers occur
        np.testing.assert_array_equal(got, expected)
        # and as a trigger scans: each look from where the last one ended, frame after frame
        scan = RiseTable(curve, seed)
        ends = np.cumsum(rng.uniform(0.001, 0.05, 600)) - 1.0
        expected = curve.latest_rise(ends[:-1], ends[1:], np.uint64(seed))
        np.testing.assert_array_equal([scan.latest(a, b) for a, b in zip(ends[:-1], ends[1:])], expected)


def test_envelopes_for_one_time_equal_the_vectorised_ones():
    rng = np.random.default_rng(9)
    n = 4000
    u = rng.uniform(-1, 5, n)
    tin, tdur, tout = (np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0, 2, n)) for _ in range(3))
    stop_age = np.where(rng.random(n) < 0.5, np.inf, rng.uniform(0, 4, n))
    stop_level = rng.uniform(0, 1, n)
    np.testing.assert_array_equal([envelope_at(*x) for x in zip(u, tin, tdur, tout)], envelope(u, tin, tdur, tout))
    np.testing.assert_array_equal([action_envelope_at(*x) for x in zip(u, tin, tdur, tout, stop_age, stop_level)],
                                  action_envelope(u, tin, tdur, tout, stop_age, stop_level))


def levels_on_both_paths(text: str, commands: list, times: list[float]) -> tuple[list, list, np.ndarray, np.ndarray]:
    """Each running action's level and the frames, frame by frame, on the plain path and on the vectorised one."""
    runs = []
    for plain_limit in (10**9, -1):
        comp = Compositor(seed=3, plain_limit=plain_limit)
        comp.add_actor("A", actions(text), plain_expressions())
        for at, group, action, overrides in commands:
            comp.execute("A", group, action, overrides, at=at)
        frames, levels = [], []
        for t in times:
            frames.append(comp.evaluate(t))
            levels.append([(g.name, r.action, r.level) for g in comp.groups("A") for r in g.running])
        runs.append((levels, np.array(frames)))
    return runs[0][0], runs[1][0], runs[0][1], runs[1][1]


def test_an_action_without_micro_actions_has_the_same_level_on_both_paths():
    # An action with no micro-actions moves no channel, but its level (what GET Groups shows) follows its
    # envelope. The vectorised path kept it at its level when it started (0): only instances with
    # micro-action rows were in its tables.
    text = ("ActionGroup G 0\n  Action empty 0.2 0.5 0.3\n  Action full 0.2 0.5 0.3\n"
            "    feliz 0 0 0 0 constante 1\n")
    times = [0.0, 0.1, 0.3, 0.6, 0.85, 1.05]
    plain, arrays, _, _ = levels_on_both_paths(text, [(0.0, "G", "empty", Overrides())], times)
    assert [len(frame) for frame in plain] == [1, 1, 1, 1, 1, 0]          # it ends at 1.0
    assert [frame[0][2] for frame in plain[:5]] == pytest.approx([0.0, 0.5, 1.0, 1.0, 0.5])
    assert arrays == plain


def test_the_plain_paths_short_cuts_at_the_envelopes_edges():
    # The plain path skips envelope_at where the answer is sure (holding at 1, past the end); frames exactly
    # at each phase's edges, and a hair either side, give what the vectorised path's envelope gives.
    text = ("ActionGroup G 0\n  Action a 0.25 0.5 0.25\n    feliz 0.125 0.25 0.5 0.125 constante 1\n"
            "    rotx 0 0 0.5 0 sin 2 1\n  Action b 0 0.75 0\n    rotz 0 0.5 0.25 0 constante 1\n")
    edges = sorted({0.125, 0.25, 0.375, 0.75, 0.875, 1.0, 0.5, 0.625})
    times = sorted({max(0.0, e + d) for e in edges for d in (-1e-12, 0.0, 1e-12)})
    commands = [(0.0, "G", "a", Overrides()), (1.5, "G", "b", Overrides())]
    times += [1.5 + x for x in times]
    plain, arrays, plain_frames, array_frames = levels_on_both_paths(text, commands, times)
    np.testing.assert_array_equal(plain_frames, array_frames)
    assert plain == arrays
    assert np.count_nonzero(plain_frames) > 20


def test_noise_rows_in_one_call_equal_each_curve_alone():
    # The vectorised path scans every noise-edged trigger and impulse, and evaluates every noise, in one call
    # with each row's own parameters: the same samples, so exactly the same values and edges as curve by curve.
    from aria.actions.curves import NoiseEdges
    rng = np.random.default_rng(11)
    curves = [Noise(1, 1, -0.15), Noise(1, 1, -0.25), Noise(0.05, 0.7, 0.1), Impulse(0.9, 1, 0.15, 0.1).edge_curve(),
              Noise(2.3, 0.35, 0.0)]
    counts = [40, 25, 30, 20, 35]
    rows = NoiseEdges(curves, counts)
    owner = np.repeat(np.arange(len(curves)), counts)
    seeds = rng.integers(0, 2**63, len(owner), dtype=np.uint64)
    t0 = rng.uniform(-1, 20, len(owner))
    t1 = t0 + rng.choice([0.0, 0.016, 0.3, 3.0], len(owner))
    got_sample, got_edge = rows.latest_rise_sample(t0, t1, seeds)
    got_value = rows.value(t1, seeds)
    for i, curve in enumerate(curves):
        mine = owner == i
        sample, edge = curve.latest_rise_sample(t0[mine], t1[mine], seeds[mine])
        np.testing.assert_array_equal(got_sample[mine], sample)
        np.testing.assert_array_equal(got_edge[mine], edge)
        np.testing.assert_array_equal(got_value[mine], curve.value(t1[mine], seeds[mine]))
    assert 0 < np.isnan(got_edge).sum() < len(owner)          # rises found and not found


def test_a_count_at_the_plain_limit_does_not_switch_paths_every_frame():
    # Once on the vectorised path the compositor returns to the plain one only at three quarters of the
    # limit: around 60 singers (about 200 instances) it switched nearly every frame, and each switch made
    # every instance's plain view again (bench/compositor.py --against: four times the cost per frame).
    # Both paths give the same numbers, so the path is read from the compositor's own flag.
    comp = Compositor(seed=1, plain_limit=4)
    lengths = (1.0, 2.0, 3.0, 4.0, 5.0)
    comp.add_actor("A", actions("".join(f"ActionGroup G{i} 0\n  Action x 0 {length} 0\n    feliz 0 0 0 0 constante 1\n"
                                        for i, length in enumerate(lengths))), plain_expressions())
    for i in range(len(lengths)):
        comp.execute("A", f"G{i}", "x", at=0.0)
    paths = []
    for t in (0.5, 1.5, 2.5, 3.5):
        comp.evaluate(t)
        paths.append((len(comp.running()), "plain" if comp._plain_state else "vectorised"))
    assert paths == [(5, "vectorised"), (4, "vectorised"), (3, "plain"), (2, "plain")]


def test_windowed_rises_equal_the_scan_frame_after_frame():
    # The vectorised path looks rising edges up in windows of rises found ahead (curves.RiseWindows):
    # the same samples as scanning each frame's (t0, t1], so exactly the same edges; also with frames that
    # go back (a trigger restarting an impulse), stalls longer than a window, and more rises than it keeps.
    from aria.actions.curves import NoiseEdges, RiseWindows
    rng = np.random.default_rng(12)
    curves = [Noise(1, 1, -0.15), Noise(1, 1, -0.25), Noise(0.05, 0.7, 0.1), Impulse(0.9, 1, 0.15, 0.1).edge_curve(),
              Noise(0.01, 1, 0.0)]
    counts = [30, 20, 25, 15, 10]
    rows = NoiseEdges(curves, counts)
    seeds = rng.integers(0, 2**63, sum(counts), dtype=np.uint64)
    sine = Sine(0.3, 1, 0.1)
    windows, sine_windows = RiseWindows.empty(sum(counts)), RiseWindows.empty(sum(counts))
    t1 = rng.uniform(-0.5, 2.0, sum(counts))
    found = 0
    for frame in range(400):
        t0 = t1
        t1 = t0 + rng.choice([0.0, 1 / 60, 1 / 60, 1 / 60, 0.004, 5.0 if frame % 97 == 0 else 0.02], len(t0))
        if frame % 41 == 0:
            t0 = t0 - rng.uniform(0, 1.0, len(t0)) * (rng.random(len(t0)) < 0.3)
        for curve, state in ((rows, windows), (sine, sine_windows)):
            expected = curve.latest_rise_sample(t0, t1, seeds)
            got = curve.latest_rise_windowed(t0, t1, seeds, state)
            np.testing.assert_array_equal(got[0], expected[0])
            np.testing.assert_array_equal(got[1], expected[1])
        found += np.count_nonzero(~np.isnan(expected[1]))
    assert found > 100      # rises were there to find (about a thousand with this seed), not NaN against NaN


def test_noise_rises_found_by_pieces_equal_every_sample_scanned():
    # NoiseEdges finds a window's rises sampling only the pieces of a cell where the noise may change sign
    # (the ends' values and a slope bound rule the others out): exactly the rises of every sample scanned.
    from aria.actions.curves import NoiseEdges, _rises_between
    rng = np.random.default_rng(13)
    rises = 0
    for curve in (Noise(1, 1, -0.15), Noise(2.3, 0.35, 0.0), Noise(1, 1, -0.999), Noise(0.6, 1, 0.3),
                  Noise(0.05, 0.7, 0.1), Noise(4.0, 0.001, 0.0), Noise(1, -0.8, 0.1), Noise(1.5, -1.2, -0.3)):
        rows = NoiseEdges([curve], [200])
        seeds = rng.integers(0, 2**63, 200, dtype=np.uint64)
        lo = np.floor(rng.uniform(-2e3, 1e5, 200))
        hi = lo + rng.integers(1, 4000, 200)
        expected = _rises_between(rows._sampler(seeds), np.arange(200), lo, hi, rows.h)
        got = rows._rises_between(seeds, np.arange(200), lo, hi)
        for a, b in zip(got, expected):
            np.testing.assert_array_equal(a, b, err_msg=repr(curve))
        rises += np.count_nonzero(np.isfinite(expected[1]))
    assert rises > 0        # some curves cross zero here: the comparison is not of empty answers only


def test_envelopes_from_their_parts_equal_the_envelopes():
    # The vectorised path evaluates envelopes from each row's times made once (envelope_parts): the same
    # numbers as envelope and action_envelope, at phase edges, zero and subnormal phases, and -0 included.
    from aria.actions.envelopes import action_envelope_from, envelope_from, envelope_parts
    rng = np.random.default_rng(14)
    n = 50000

    def times() -> np.ndarray:
        return np.where(rng.random(n) < 0.3, 0.0, np.where(rng.random(n) < 0.1, rng.choice([1e-308, 5e-324]), rng.uniform(0, 2, n)))
    tin, tdur, tout = times(), times(), times()
    which = rng.random(n)
    u = np.where(which < 0.1, tin, np.where(which < 0.2, tin + tdur + tout, np.where(which < 0.25, tin + tdur,
                 np.where(which < 0.3, rng.choice([0.0, -0.0], n), rng.uniform(-1, 5, n)))))
    stop_age = np.where(rng.random(n) < 0.5, np.inf, np.where(rng.random(n) < 0.2, u, rng.uniform(0, 4, n)))
    stop_level = rng.uniform(0, 1, n)
    total, divisor, falls, forever = envelope_parts(tin, tdur, tout)
    for got, expected in ((envelope_from(u, tin, total, divisor, forever), envelope(u, tin, tdur, tout)),
                          (action_envelope_from(u, tin, total, divisor, falls, forever, stop_age, stop_level),
                           action_envelope(u, tin, tdur, tout, stop_age, stop_level))):
        np.testing.assert_array_equal(got, expected)
        assert np.array_equal(np.signbit(got), np.signbit(expected))


def test_a_reused_micro_row_forgets_the_rise_window_of_the_one_before():
    # A micro-action row given back and taken by the next instance kept its rise window's start (only its end
    # was reset): an impulse with a TimeStart scans negative times at its start, the new row's first look lay
    # inside the old window, and the old seed's rises were read as the new one's (seed 9: 1 → 0 at 0.47 s).
    text = "ActionGroup G 0\n  Action a 0 0 0\n    feliz 0.3 0 0 0 impulso 0.2 1 0.0 0.5\n"
    times = np.arange(0, 2, 1 / 60)
    commands = [(0.0, "execute", ("A", "G", "a", Overrides())), (0.05, "execute", ("A", "G", "a", Overrides()))]
    for seed in range(12):
        frames = []
        for plain_limit in (10**9, -1):
            comp = Compositor(seed=seed, plain_limit=plain_limit)
            comp.add_actor("A", actions(text), plain_expressions())
            for at, method, args in commands:
                getattr(comp, method)(*args, at=at)
            frames.append(np.array([comp.evaluate(float(t)) for t in times]))
        np.testing.assert_array_equal(frames[0], frames[1], err_msg=f"seed {seed}")
        assert np.abs(frames[0]).max() > 0


def burst_action_file(rng: np.random.Generator) -> str:
    """Impulses with long durations and TimeStarts, noises, sines at the period limits, triggers."""
    def curve() -> str:
        kind = int(rng.integers(0, 4))
        if kind == 0:
            return (f"impulso {rng.choice([0.01, 0.05, 0.3, 1.0, 50.0, 5000.0])} {rng.choice([1, -1, 0.5])} "
                    f"{rng.uniform(-0.3, 0.5):.3f} {rng.choice([0.05, 0.5, 1.5, 3.0])}")
        if kind == 1:
            return f"ruido {rng.choice([0.01, 0.2, 1.0, 900.0])} {rng.choice([1, -0.7])} {rng.uniform(-0.5, 0.5):.3f}"
        return f"sin {rng.choice([0.01, 0.5, 1000.0])} 1 0" if kind == 2 else "constante 0.7"
    lines = []
    for g in range(3):
        lines.append(f"ActionGroup G{g} {rng.choice([0.0, 0.3])}")
        for a in range(2):
            lines.append(f"  Action a{a} {rng.choice(['0 0 0', '0.1 0.5 0.2', '0 1.5 0'])}")
            for _ in range(int(rng.integers(1, 4))):
                micro = (f"    {rng.choice(['feliz', 'triste', 'rotx', 'pisca'])} {rng.choice([0.0, 0.3, 1.2])} "
                         f"{rng.choice(['0 0 0', '0.1 0.4 0.1'])} {curve()}")
                if rng.random() < 0.4:
                    micro += f" triggered_by impulso {rng.choice([0.05, 0.4, 2.0])} 1 {rng.uniform(0, 0.4):.3f}"
                lines.append(micro)
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("case", [0, 1, 2, 3, 4, 15])     # 15 failed before the reused rows' windows were emptied
@pytest.mark.parametrize("base", [0.0, 1e6])
def test_bursts_of_executions_composite_the_same_on_both_paths(case, base):
    # The same group executed again within a few frames (its rows given back and taken again in one frame),
    # stop_all just after, jumps of 3 and 40 s, at the start of a show and after 11.6 days of kiosk uptime.
    rng = np.random.default_rng(9000 + case)
    text = burst_action_file(rng)
    actors = [f"A{i}" for i in range(int(rng.integers(1, 12)))]
    steps = rng.choice([1 / 60, 1 / 60, 1 / 30, 0.004], 400)
    steps[rng.random(len(steps)) < 0.01] = rng.choice([3.0, 40.0])
    times = base + np.cumsum(steps)
    commands = []
    for _ in range(int(rng.integers(20, 80))):
        at = base + float(rng.uniform(0, times[-1] - base))
        for j in range(int(rng.integers(1, 4))):
            commands.append((at + j * float(rng.choice([0.0, 0.01, 0.05])), "execute",
                             (str(rng.choice(actors)), f"G{rng.integers(0, 3)}", f"a{rng.integers(0, 2)}", Overrides())))
        if rng.random() < 0.3:
            commands.append((at + 0.02, "stop_all", (str(rng.choice(actors)),)))
    commands.sort(key=lambda c: c[0])
    plain, _ = run(text, commands, actors, times, plain_limit=10**9)
    arrays, _ = run(text, commands, actors, times, plain_limit=-1)
    mixed, _ = run(text, commands, actors, times, plain_limit=3)
    np.testing.assert_allclose(arrays, plain, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(mixed, plain, rtol=1e-9, atol=1e-12)
    assert np.abs(plain).max() > 0
