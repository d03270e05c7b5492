"""Beat-tracking F-measure as ``mir_eval.beat.f_measure`` computes it.

mir_eval is not a dependency, so this is the same definition written out:
reference and estimated beats are matched one-to-one when they lie within
``window`` seconds of each other (±70 ms by default); precision is matches
over estimated beats, recall matches over reference beats, F their harmonic
mean, and 0 when either list is empty (as mir_eval returns)."""

from __future__ import annotations

from collections.abc import Sequence


def match_beats(reference: Sequence[float], estimated: Sequence[float],
                window: float = 0.07) -> list[tuple[int, int]]:
    """Index pairs (reference, estimated) matched one-to-one within ``window``.

    Both lists are sorted first. Walking them in time order and matching each
    reference beat with the earliest still-unmatched estimate inside its
    window gives a maximum matching for events on a line (every window has
    the same width, so no later reference beat could have used that estimate
    better), which is what mir_eval's bipartite matching finds."""
    ref = sorted(range(len(reference)), key=lambda i: reference[i])
    est = sorted(range(len(estimated)), key=lambda j: estimated[j])
    pairs: list[tuple[int, int]] = []
    j = 0
    for i in ref:
        r = reference[i]
        # estimates too early for this reference are too early for every later one
        while j < len(est) and estimated[est[j]] < r - window:
            j += 1
        if j < len(est) and abs(estimated[est[j]] - r) <= window:
            pairs.append((i, est[j]))
            j += 1
    return pairs


def f_measure(reference: Sequence[float], estimated: Sequence[float], window: float = 0.07) -> float:
    """F-measure of ``estimated`` beat times against ``reference`` (seconds)."""
    if len(reference) == 0 or len(estimated) == 0:
        return 0.0
    return f_from_counts(len(match_beats(reference, estimated, window)), len(reference), len(estimated))


def f_from_counts(matches: int, reference: int, estimated: int) -> float:
    """F from the number of matched beats and the lengths of both lists
    (summed over many performances, a pooled F)."""
    if matches == 0:
        return 0.0
    precision, recall = matches / estimated, matches / reference
    return 2.0 * precision * recall / (precision + recall)
