"""Envelopes (thesis 4.4.1.3, SPEC §2) as pure vectorised functions.

A micro-action envelope is 0 during tstart, rises 0→1 over tin, holds over
tdur, falls 1→0 over tout and is 0 after. An action envelope is the same with
no tstart. When tin, tdur and tout are all 0 the envelope never ends (Tabela
I.3's ``Action respirar 0 0 0``)."""

from __future__ import annotations

import math

import numpy as np


def _safe_div(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    den = np.asarray(den, dtype=float)
    with np.errstate(over="ignore"):        # a tiny fade (TimeIn 1e-308) overflows to inf: the same as none
        return np.divide(num, den, out=np.full(np.broadcast(num, den).shape, np.inf), where=den > 0)


def envelope(u: np.ndarray, tin: np.ndarray, tdur: np.ndarray, tout: np.ndarray) -> np.ndarray:
    """Level at time ``u`` since the envelope started (negative u → 0)."""
    u = np.asarray(u, dtype=float)
    tin = np.asarray(tin, dtype=float)
    tdur = np.asarray(tdur, dtype=float)
    tout = np.asarray(tout, dtype=float)
    forever = (tin == 0) & (tdur == 0) & (tout == 0)
    # tin = 0 rises at once; tout = 0 falls at once: inf slopes do exactly that.
    rise = np.where(tin > 0, _safe_div(u, tin), np.where(u >= 0, np.inf, -np.inf))
    remaining = tin + tdur + tout - u
    fall = np.where(tout > 0, _safe_div(remaining, tout), np.where(remaining > 0, np.inf, -np.inf))
    level = np.clip(np.minimum(rise, fall), 0.0, 1.0)
    return np.where(u < 0, 0.0, np.where(forever, 1.0, level))


def micro_envelope(tau: np.ndarray, tstart: float, tin: float, tdur: float, tout: float) -> np.ndarray:
    """A micro-action's envelope at ``tau`` seconds since it (re)started."""
    return envelope(np.asarray(tau, dtype=float) - tstart, tin, tdur, tout)


def action_envelope(age: np.ndarray, tin: np.ndarray, tdur: np.ndarray, tout: np.ndarray,
                    stop_age: np.ndarray, stop_level: np.ndarray) -> np.ndarray:
    """An action's envelope, with its fall after a stop.

    Stopped at ``stop_age`` with level L, it falls as L·(1 − s/tout) — never a
    jump — and never later than its natural fall would (``inf`` = not stopped)."""
    natural = envelope(age, tin, tdur, tout)
    since = np.asarray(age, dtype=float) - stop_age
    falling = np.where(np.asarray(tout) > 0,
                       stop_level * np.clip(1.0 - _safe_div(since, tout), 0.0, 1.0),
                       0.0)
    return np.where(since >= 0, np.minimum(natural, falling), natural)


def envelope_length(tin: float, tdur: float, tout: float) -> float:
    """Seconds until the envelope is back at 0; ``inf`` for the never-ending one."""
    total = tin + tdur + tout
    return float("inf") if total == 0 else total


# The same three functions on plain floats, for the compositor's few-actors
# path (numpy's per-call set-up costs more than this arithmetic); tested equal.

def envelope_at(u: float, tin: float, tdur: float, tout: float) -> float:
    """:func:`envelope` for one time."""
    if u < 0:
        return 0.0
    if tin == 0 and tdur == 0 and tout == 0:
        return 1.0
    rise = u / tin if tin > 0 else math.inf
    remaining = tin + tdur + tout - u
    fall = remaining / tout if tout > 0 else (math.inf if remaining > 0 else -math.inf)
    return min(max(min(rise, fall), 0.0), 1.0)


def action_envelope_at(age: float, tin: float, tdur: float, tout: float,
                       stop_age: float, stop_level: float) -> float:
    """:func:`action_envelope` for one instance."""
    natural = envelope_at(age, tin, tdur, tout)
    since = age - stop_age
    if since < 0:
        return natural
    falling = stop_level * min(max(1.0 - since / tout, 0.0), 1.0) if tout > 0 else 0.0
    return min(natural, falling)


# The same two vectorised functions for the compositor's many-actors path, from
# each row's times made once when it starts (a frame then costs a few numpy
# calls instead of some forty); tested equal to the ones above.
TINY = 5e-324    # the smallest float above 0: x / TINY is ≥ 1 for any x > 0, 0 for x = 0, < 0 for x < 0


def envelope_parts(tin: np.ndarray, tdur: np.ndarray, tout: np.ndarray) -> tuple[np.ndarray, ...]:
    """(total, fall divisor, has a fall, forever) of each row's times, for
    :func:`envelope_from` and :func:`action_envelope_from`: total is summed as
    :func:`envelope` sums it; a zero tout divides as TINY (the same clipped slopes)."""
    tin, tdur, tout = (np.asarray(x, dtype=float) for x in (tin, tdur, tout))
    return (tin + tdur + tout, np.where(tout > 0, tout, TINY), (tout > 0).astype(float),
            (tin == 0) & (tdur == 0) & (tout == 0))


def envelope_from(u: np.ndarray, tin: np.ndarray, total: np.ndarray, divisor: np.ndarray,
                  forever: np.ndarray) -> np.ndarray:
    """:func:`envelope` at ``u`` from :func:`envelope_parts` (the same numbers)."""
    # A zero tin rises at once: u / 0 is inf, or NaN at u = 0, which fmin passes over.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        level = np.fmin(u / tin, (total - u) / divisor)
    np.clip(level, 0.0, 1.0, out=level)
    return np.where(forever, u >= 0, level)


def action_envelope_from(age: np.ndarray, tin: np.ndarray, total: np.ndarray, divisor: np.ndarray,
                         falls: np.ndarray, forever: np.ndarray, stop_age: np.ndarray,
                         stop_level: np.ndarray) -> np.ndarray:
    """:func:`action_envelope` from :func:`envelope_parts` (the same numbers)."""
    natural = envelope_from(age, tin, total, divisor, forever)
    since = age - stop_age
    with np.errstate(over="ignore"):
        falling = np.clip(1.0 - since / divisor, 0.0, 1.0)
    falling = stop_level * falling * falls
    return np.where(since >= 0, np.minimum(natural, falling), natural)
