import math
import subprocess
import sys

import numpy as np
import pytest

from aria.actions.curves import (CURVES, MAX_RISE_SAMPLES, Constant, Cosine, Impulse, Linear, Noise, Sine, Spline,
                                 make_curve)
from aria.limits import MIN_CURVE_PERIOD


def test_names_portuguese_english_accents_and_case():
    assert make_curve("Constante", []) == make_curve("constant", [])
    assert isinstance(make_curve("SENO", []), Sine)
    assert isinstance(make_curve("cosseno", []), Cosine) and isinstance(make_curve("coseno", []), Cosine)
    assert isinstance(make_curve("Ruído", []), Noise) and isinstance(make_curve("ruido", []), Noise)
    assert isinstance(make_curve("impulso", []), Impulse)
    with pytest.raises(ValueError, match="unknown curve 'wobble'"):
        make_curve("wobble", [])


def test_defaults_of_tabela_4_3():
    assert Constant().params == (1.0,)
    assert Sine().params == (1.0, 1.0, 0.0)
    assert Cosine().params == (1.0, 1.0, 0.0)
    assert Noise().params == (1.0, 1.0, 0.0)
    assert Impulse().params == (1.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="at most 3"):
        Sine(1, 2, 3, 4)


def test_sin_and_cos_follow_period_amplitude_offset():
    t = np.array([0.0, 0.375, 0.75, 1.5])
    # A·sin(2π(t + x0)/P) with P = 1.5, A = 2, x0 = 0
    np.testing.assert_allclose(Sine(1.5, 2).value(t), [0, 2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(Cosine(1.5, 2).value(t), [2, 0, -2, 2], atol=1e-12)
    np.testing.assert_allclose(Sine(1, 1, 0.25).value(0.0), 1.0)


def test_linear_interpolates_and_holds_at_the_ends():
    curve = Linear(1, 0, 2, 4, 4, 0)
    np.testing.assert_allclose(curve.value(np.array([0, 1, 1.5, 2, 3, 4, 9])), [0, 0, 2, 4, 2, 0, 0])
    with pytest.raises(ValueError, match="pairs"):
        Linear(1, 2, 3)
    with pytest.raises(ValueError, match="increase"):
        Linear(1, 0, 1, 1)


def test_spline_of_tabela_4_5_by_hand():
    curve = Spline(0, 0, 3.5, 1, 4, -2, 5, -2, 7, 0)
    # Through every key, held outside.
    np.testing.assert_allclose(curve.value(np.array([0, 3.5, 4, 5, 7, 8, -1])), [0, 1, -2, -2, 0, 0, 0])
    # t = 2 on [0, 3.5]: s = 4/7, tangents 1/3.5 (end chord) and (-2 - 0)/(4 - 0) = -0.5:
    # h00·0 + h10·3.5·(1/3.5) + h01·1 + h11·3.5·(-0.5) = 0.104956 + 0.606414 + 0.244898
    assert curve.value(2.0) == pytest.approx(0.956268, abs=1e-6)
    # Hermite interpolation is C1: no kink at a key.
    left, right = curve.value(4 - 1e-6), curve.value(4 + 1e-6)
    assert abs(left - right) < 1e-5


def test_noise_is_bounded_smooth_and_reproducible():
    t = np.linspace(0, 200, 200001)
    curve = Noise(0.7, 0.4, 0.1)
    a = curve.value(t, seed=12345)
    assert np.array_equal(a, curve.value(t, seed=12345))
    assert not np.array_equal(a, curve.value(t, seed=12346))
    assert a.min() >= 0.1 - 0.4 - 1e-12 and a.max() <= 0.1 + 0.4 + 1e-12
    assert a.max() - a.min() > 0.4       # it does use its amplitude
    # C2: second differences stay of order dt² everywhere, lattice points included.
    dt = t[1] - t[0]
    second = np.abs(np.diff(a, 2)) / dt**2
    third = np.abs(np.diff(a, 3)) / dt**3
    assert second.max() < 50 and third.max() < 2000     # no jump in value, slope or curvature
    edge = Noise(1.0, 1.0).value(np.array([3 - 1e-7, 3.0, 3 + 1e-7]), seed=9)
    assert np.ptp(edge) < 1e-6


def test_noise_seeds_vectorise_per_row():
    curve = Noise()
    seeds = np.array([1, 2, 3], dtype=np.uint64)
    rows = curve.value(np.full(3, 0.37), seeds)
    assert rows.tolist() == [float(curve.value(0.37, s)) for s in (1, 2, 3)]


def _count_rises(curve, seconds, seed, step=0.02):
    edges = np.arange(0.0, seconds, step)
    found = curve.latest_rise(edges, edges + step, np.full(len(edges), seed, dtype=np.uint64))
    return int(np.count_nonzero(~np.isnan(found)))


def test_impulse_rates_follow_period_and_reference():
    slow = _count_rises(Impulse(1.0, 1.0, 0.15), 2000, seed=4)
    fast = _count_rises(Impulse(0.5, 1.0, 0.15), 2000, seed=4)
    rare = _count_rises(Impulse(1.0, 1.0, 0.6), 2000, seed=4)
    assert 0.2 < slow / 2000 < 1.0            # about one every few periods
    assert fast / slow == pytest.approx(2.0, rel=0.15)
    assert rare < slow / 2


def test_impulse_is_one_for_its_duration_after_each_rise():
    curve = Impulse(0.9, 1.0, 0.15, 0.1)
    t = np.arange(0, 60, 0.001)
    v = curve.value(t, seed=77)
    assert set(np.unique(v)) <= {0.0, 1.0}
    on = np.diff(np.concatenate([[0], v, [0]]))
    starts, ends = np.nonzero(on == 1)[0], np.nonzero(on == -1)[0]
    assert len(starts) > 10
    lengths = (ends - starts) * 0.001
    assert np.all(np.abs(lengths - 0.1) <= 0.0011)
    # Each pulse starts where noise crosses the reference upwards.
    noise = Noise(0.9, 1.0).value(t[starts], seed=77)
    np.testing.assert_allclose(noise, 0.15, atol=0.01)


def test_latest_rise_does_not_depend_on_how_the_time_is_cut():
    curve = Impulse(1.0, 1.0, 0.15)
    whole = curve.latest_rise(np.array([0.0]), np.array([30.0]), 5)[0]
    pieces = [curve.latest_rise(np.array([a]), np.array([a + 0.0333]), 5)[0] for a in np.arange(0, 30, 0.0333)]
    pieces = [p for p in pieces if not math.isnan(p) and p <= 30.0]
    assert pieces[-1] == pytest.approx(whole, abs=1e-12)
    assert Sine(2.0).latest_rise(np.array([0.5]), np.array([2.5]))[0] == pytest.approx(2.0, abs=1e-9)


def test_registry_lists_every_curve_class():
    assert {cls.__name__ for cls in CURVES.values()} == {"Constant", "Sine", "Cosine", "Linear", "Spline",
                                                          "Noise", "Impulse"}


def test_a_rise_scan_from_far_back_is_bounded():
    """Issue 15: the scan stepped period/256 from t0 to t1, so a fast trigger
    (or a frame after a long stall) froze the frame loop. It looks at most
    MAX_RISE_SAMPLES samples back, run in a child so a regression cannot hang
    the suite."""
    code = ("import time, numpy as np\n"
            "from aria.actions.curves import Sine, Noise\n"
            "t = time.perf_counter()\n"
            "r = Sine(0.01).latest_rise(np.zeros(64), np.full(64, 1e6))\n"
            "n = Noise(0.01).latest_rise(np.zeros(64), np.full(64, 3600.0), np.arange(64))\n"
            "print(int(np.isfinite(r).sum()), time.perf_counter() - t)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    found, seconds = done.stdout.split()
    assert int(found) == 64 and float(seconds) < 10
    # The newest rise is still found exactly: a sine of period 0.01 rises at every multiple of 0.01.
    assert Sine(0.01).latest_rise(np.array([0.0]), np.array([1e4 + 0.005]))[0] == pytest.approx(1e4, abs=1e-6)
    assert MAX_RISE_SAMPLES * Sine(MIN_CURVE_PERIOD).grid_step() > 0.5, "a frame's worth of samples and more"
