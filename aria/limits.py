"""Every bound Aria puts on what a user, a file or a client may send, in one
place (the table in docs/limits.md lists them; tests/test_limits.py checks the
table and the code agree). Values past a bound are refused with a clear
message at the boundary where they come in (a file's loader, a command's
arguments, an IFP request), never half-used by the frame loop."""

from __future__ import annotations

import math

# -- values an IFP request or an action file may carry -----------------------
INTENSITY_LIMIT = 10.0          # |Intensity| of ExecuteAction
MAX_ACTION_SECONDS = 86_400.0   # TimeStart/TimeIn/TimeDur/TimeOut, and action-file times: one day
TIME_SCALE_RANGE = (0.01, 100.0)  # ExecuteAnimation TimeScale: 100× faster … 100× slower
MIN_CURVE_PERIOD = 0.01         # s; periodic and noise curves (a faster one aliases at any frame rate)
MAX_CURVE_NUMBER = 1e6          # |any curve parameter| in an action file

# -- files ---------------------------------------------------------------------
MAX_TEXT_FILE_BYTES = 16 << 20   # actor, expression, action, performance, profile, clips files
MAX_TOML_DEPTH = 32             # nested tables/arrays in a TOML file
MAX_TEXTURE_SIDE = 2048         # pixels: a glTF image's longer side; larger ones are scaled down on loading
MAX_MXL_UNCOMPRESSED = 32 << 20  # bytes a .mxl expands to, all members together (real scores: < 1 MiB)
MAX_MUSICXML_BYTES = 32 << 20    # an uncompressed .musicxml/.xml file
MUSICXML_PARSE_SECONDS = 20.0    # music21's parse of one score (real ones take under 1 s)
TEMPO_RANGE = (10.0, 1000.0)     # quarter notes per minute in a score's <sound tempo> / metronome

# -- the command line ------------------------------------------------------------
MAX_SEED = 2**63 - 1             # --seed is 0 … this
MAX_TRACE_FRAMES = 1_000_000     # aria trace: --seconds × --fps (frames × channels floats held in memory)
MAX_RUN_SECONDS = 7 * 86_400.0   # --seconds of render/serve/show/perform/beats: one week

# -- the IFP server ----------------------------------------------------------------
MAX_CLIENTS_PER_ADDRESS = 32     # connections at once from one address (default --max-clients is 512)


def in_range(value: float, low: float, high: float) -> bool:
    """True for a finite ``value`` with low ≤ value ≤ high."""
    return math.isfinite(value) and low <= value <= high
