import numpy as np
import pytest

from aria.actions.envelopes import action_envelope, envelope, envelope_length, micro_envelope


def test_micro_envelope_phases():
    tau = np.array([0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 4.5, 5.0, 6.0])
    # tstart 1, tin 1, tdur 2, tout 1
    np.testing.assert_allclose(micro_envelope(tau, 1, 1, 2, 1), [0, 0, 0, 0.5, 1, 1, 1, 0.5, 0, 0])


def test_zero_times_never_end():
    u = np.array([-0.1, 0, 1, 1e6])
    np.testing.assert_allclose(envelope(u, 0, 0, 0), [0, 1, 1, 1])
    assert envelope_length(0, 0, 0) == float("inf")
    assert envelope_length(0.1, 9.6, 0.3) == pytest.approx(10.0)


def test_instant_rise_and_fall():
    np.testing.assert_allclose(micro_envelope(np.array([2.9, 3.0, 5.4, 5.5, 6.5, 7.5]), 3, 0, 2.5, 2),
                               [0, 1, 1, 1, 0.5, 0])
    np.testing.assert_allclose(envelope(np.array([0, 0.5, 1.0, 1.01]), 0, 1, 0), [1, 1, 0, 0])


def test_stop_falls_from_the_current_level():
    # tin 2: stopped at age 1 (level 0.5), tout 1 → 0.5·(1 − s/1)
    age = np.array([0.5, 1.0, 1.25, 1.5, 2.0, 3.0])
    level = action_envelope(age, 2, 5, 1, np.full(6, 1.0), np.full(6, 0.5))
    np.testing.assert_allclose(level, [0.25, 0.5, 0.375, 0.25, 0.0, 0.0])


def test_stop_never_outlasts_the_natural_fall():
    # Already falling naturally (tout 2, fall from age 3) when stopped at age 4 with level 0.5.
    level = action_envelope(np.array([4.0, 4.5, 5.0]), 1, 2, 2, np.full(3, 4.0), np.full(3, 0.5))
    np.testing.assert_allclose(level, [0.5, 0.25, 0.0])
