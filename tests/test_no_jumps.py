"""Switching, stopping and superseding actions at arbitrary times never makes a
channel jump: with constant curves and fades of at least 0.5 s, the largest
change between two frames 2 ms apart stays small, where a jump would be ≥ 0.4.
(An action whose tout is 0 stops at once, as its file says; none here.)"""

import numpy as np
from hypothesis import given, settings, strategies as st

from aria.actions.compositor import Compositor, Overrides

from core_fixtures import actions, plain_expressions

TEXT = """
ActionGroup Low 0 base
  Action base 0.5 3 0.5
    ahh 0 0 0 0 constante 0.6
    ohh 0 0 0 0 constante -0.4
  Action other 0.5 1.5 0.5
    ahh 0 0 0 0 constante -1
ActionGroup High 0.3
  Action up 0.6 1 0.7
    ahh 0 0.5 1 0.5 constante 1
    rotx 0 0 0 0 constante 0.8
  Action down 0.5 0.5 0.9
    ahh 0 0 0 0 constante -0.7
    ohh 0.2 0.5 0.5 0.5 constante 1
  Action hold 0.8 0 0.8
    rotx 0 0 0 0 constante -1
"""

OPERATIONS = st.lists(
    st.tuples(
        st.floats(0.0, 5.0, allow_nan=False),
        st.sampled_from(["run", "run_all", "stop", "stop_group", "transparency_ramp"]),
        st.sampled_from([("Low", "base"), ("Low", "other"), ("High", "up"), ("High", "down"), ("High", "hold")]),
        st.floats(0.5, 1.5)),
    min_size=1, max_size=8)


@settings(max_examples=20, deadline=None)
@given(OPERATIONS)
def test_no_channel_jumps(operations):
    comp = Compositor(seed=0)
    comp.add_actor("A", actions(TEXT), plain_expressions())
    started = []
    for time, kind, (group, action), intensity in sorted(operations):
        if kind == "run":
            started.append(comp.execute("A", group, action, Overrides(intensity=intensity), at=time))
        elif kind == "run_all":
            started.append(comp.execute("A", "All", action, at=time))
        elif kind == "stop":
            comp.stop_action("A", group, action, at=time)
            if started:
                comp.stop(started[-1], at=time + 0.137)
        elif kind == "stop_group":
            comp.stop_group("A", group, at=time)
    dt = 0.002
    previous = None
    largest = 0.0
    for k in range(int(6.5 / dt)):
        v = comp.evaluate(k * dt)[0]
        if previous is not None:
            largest = max(largest, float(np.abs(v - previous).max()))
        previous = v
    # Fades of ≥ 0.5 s change an envelope by ≤ 0.004 per frame; with both
    # envelopes moving, weights ≤ 1, intensity ≤ 1.5 and a handful of overlapping
    # instances the step stays under 0.1; the smallest jump possible here is 0.4.
    assert largest < 0.1, largest
