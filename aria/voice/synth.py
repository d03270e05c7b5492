"""The singing synthesizer: a source-filter formant voice in numpy.

The voiced sound is additive: every harmonic of f0 below the voice's
``brightness`` gets the amplitude of a glottal source falling as k^-tilt
(−6 dB/octave with radiation), times the magnitude of a cascade of five
formant resonators, |H(f)| = Π Fᵢ² / √((Fᵢ² − f²)² + (Bᵢ f)²), evaluated at
that harmonic. Harmonics are exact multiples of one running phase, so the
pitch is exactly the planned f0 and nothing aliases. Consonants are white
noise through fixed band-pass filters (a band per place: /s/ high, /ʃ/
lower, bursts for /p t k/), nasals and liquids are voiced with their own
formants, stops are a closure (a voice bar for /b d g/) and a burst; the
voice is a little breathy (aspiration noise modulated by the glottal cycle).

Everything a sample depends on is a function of absolute time, computed on
control frames of :data:`HOP` samples: formant, voicing and noise targets
per phone, smoothed over neighbouring frames (coarticulation: formants
glide ~35 ms between phones), f0 from the tones with legato transitions,
portamento where a slurred leap asks for it, and a vibrato that sets in
late on long notes. Only the running phase, the noise generator and the
filters' states carry from one block to the next, so a line renders the
same in one call or a block at a time — the live path and the offline path
are this one class."""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, lfilter, lfilter_zi

from aria.voice.phones import BAND_NAMES, BANDS, Part, parts, split, vowel_formants
from aria.voice.types import Formants, VoiceType

RATE = 44100
HOP = 64                      # samples per control frame (1.45 ms at 44.1 kHz)
FORMANT_SMOOTH = 0.018        # s: half-width of the formant glide window
AMP_SMOOTH = 0.006            # s: half-width of the voicing/noise ramps
BURST_DECAY = 0.007           # s: a stop's burst falls by 1/e
LEGATO = 0.045                # s: an ordinary note-to-note pitch change
PORTAMENTO = 0.16             # s: a slurred leap's glide, ending just after the note
VIBRATO_RAMP = 0.35           # s: the vibrato's depth grows this long
VIBRATO_MIN_NOTE = 0.45       # s: shorter notes keep a straight tone
GAIN = 0.05                   # harmonic amplitudes to samples (a loud vowel peaks near 0.5)


@dataclass(frozen=True)
class Phone:
    """One phone of the timeline: it lasts until the next one starts."""

    start: float
    phoneme: str              # IPA ("" for a rest)
    kind: str                 # vowel, consonant, rest


@dataclass(frozen=True)
class Tone:
    """A sung pitch from ``start`` until the next tone: ``pitch`` a MIDI
    number (fractional allowed), ``level`` 0–1 loudness, ``glide`` True when
    a slurred leap arrives here with portamento, ``length`` its planned
    seconds (vibrato only on long notes; inf: held)."""

    start: float
    pitch: float
    level: float = 0.7
    glide: bool = False
    length: float = math.inf


@dataclass(frozen=True)
class BreathSound:
    start: float
    end: float


@dataclass(frozen=True)
class _Segment:
    start: float
    voicing: float
    formants: Formants
    band: int                 # index in BAND_NAMES or -1
    noise: float
    taps: int
    end: float


class VoiceSynth:
    """Renders one singer's line, block after block, from ``position``.

    ``extend`` adds phones, tones and breaths (they must not start before
    what was rendered: live, the score player hands them over just before
    they are due); ``render(n)`` gives the next ``n`` samples."""

    def __init__(self, voice: VoiceType, rate: int = RATE, seed: int = 0, offset: float = 0.0):
        self.voice = voice
        self.rate = int(rate)
        self.offset = float(offset)            # seconds of the timeline at sample 0
        self.position = 0                      # next sample to render
        self.phones: list[Phone] = []
        self.tones: list[Tone] = []
        self.breaths: list[BreathSound] = []
        self._rng = np.random.default_rng(seed)
        self._phase = 0.0
        nyq = self.rate / 2.0
        self._filters = []
        for name in BAND_NAMES + ("asp",):
            lo, hi, _ = BANDS.get(name, (900.0, 6500.0, 1.0))
            b, a = butter(2, [lo / nyq, min(hi, nyq * 0.95) / nyq], btype="band")
            self._filters.append((b, a, lfilter_zi(b, a) * 0.0))
        seeds = np.random.default_rng(seed + 7919).uniform(0, 2 * np.pi, 6)
        self._drift_phases = seeds
        self._dirty = True
        self._frame = 0                        # next control frame to make
        self._pending = np.zeros(0, np.float32)
        self._segments: list[_Segment] = []
        self._seg_starts: list[float] = []
        self._bursts: list[tuple[float, int, float]] = []
        self._tone_arrays: tuple[np.ndarray, ...] = ()

    # -- the timeline --------------------------------------------------------------
    def extend(self, phones: Iterable[Phone] = (), tones: Iterable[Tone] = (),
               breaths: Iterable[BreathSound] = ()) -> None:
        phones, tones, breaths = list(phones), list(tones), list(breaths)
        if phones:
            self.phones.extend(phones)
            self.phones.sort(key=lambda p: p.start)
        if tones:
            self.tones.extend(tones)
            self.tones.sort(key=lambda t: t.start)
        if breaths:
            self.breaths.extend(breaths)
        if phones or tones or breaths:
            self._dirty = True

    def _compile(self) -> None:
        """Phones → constant segments (a phone's parts) and burst events."""
        voice = self.voice
        phones = self.phones
        segments: list[_Segment] = []
        bursts: list[tuple[float, int, float]] = []
        # the vowel a consonant borrows its formants from: the next one, else the last
        vowels: list[Formants | None] = [vowel_formants(voice, p.phoneme) if p.kind == "vowel" else None
                                         for p in phones]
        nxt: list[Formants | None] = [None] * len(phones)
        following = None
        for i in range(len(phones) - 1, -1, -1):
            if vowels[i] is not None:
                following = vowels[i]
            nxt[i] = following
        neutral = vowel_formants(voice, "ə")
        for i, p in enumerate(phones):
            end = phones[i + 1].start if i + 1 < len(phones) else math.inf
            if p.kind == "rest" or not p.phoneme:
                segments.append(_Segment(p.start, 0.0, nxt[i] or neutral, -1, 0.0, 0, end))
                continue
            if p.kind == "vowel":
                segments.append(_Segment(p.start, 1.0, vowels[i], -1, 0.0, 0, end))
                continue
            pieces: list[Part] = []
            for ph in split(p.phoneme):
                pieces.extend(parts(voice, ph))
            if not pieces:
                continue
            length = (end if math.isfinite(end) else p.start + 0.1) - p.start
            total = sum(q.share for q in pieces)
            t = p.start
            for q in pieces:
                d = length * q.share / total
                formants = q.formants or nxt[i] or neutral
                band = BAND_NAMES.index(q.band) if q.band else -1
                segments.append(_Segment(t, q.voicing, formants, band, q.noise, q.taps, t + d))
                if q.burst:
                    bursts.append((t + d, BAND_NAMES.index(q.burst), 1.0))
                t += d
        self._segments = segments
        self._seg_starts = [s.start for s in segments]
        self._bursts = sorted(bursts)
        tones = self.tones
        starts = np.array([t.start for t in tones])
        begin, end = starts.copy(), starts.copy()
        for i in range(1, len(tones)):
            # each tone's transition from the previous one: [begin, end]
            if tones[i].glide:
                begin[i], end[i] = starts[i] - PORTAMENTO + 0.03, starts[i] + 0.03
            else:
                begin[i], end[i] = starts[i] - LEGATO / 2, starts[i] + LEGATO / 2
            begin[i] = max(begin[i], end[i - 1])
        self._tone_arrays = (starts, np.array([t.pitch for t in tones]), np.array([t.level for t in tones]),
                             begin, end, np.array([t.length for t in tones]))
        self._dirty = False

    # -- control frames ------------------------------------------------------------
    def _targets(self, times: np.ndarray):
        """Per frame: voicing, formants (F, B), noise level per band."""
        n = times.size
        nb = len(BAND_NAMES)
        voicing = np.zeros(n)
        freqs = np.zeros((n, 5))
        widths = np.ones((n, 5)) * 100.0
        noise = np.zeros((n, nb))
        if not self._segments:
            neutral = vowel_formants(self.voice, "ə")
            freqs[:] = [f for f, _ in neutral]
            widths[:] = [b for _, b in neutral]
            return voicing, freqs, widths, noise
        idx = np.searchsorted(np.asarray(self._seg_starts), times, side="right") - 1
        first = self._segments[0].formants
        for j in np.unique(idx):
            sel = idx == j
            if j < 0:
                freqs[sel] = [f for f, _ in first]
                widths[sel] = [b for _, b in first]
                continue
            s = self._segments[j]
            v = s.voicing
            if s.taps:
                x = (times[sel] - s.start) / max(1e-3, s.end - s.start)
                dips = sum(np.exp(-(((x - (k + 0.5) / s.taps) / 0.12) ** 2)) for k in range(s.taps))
                voicing[sel] = v * (1.0 - 0.8 * dips)
            else:
                voicing[sel] = v
            freqs[sel] = [f for f, _ in s.formants]
            widths[sel] = [b for _, b in s.formants]
            if s.band >= 0:
                noise[sel, s.band] = s.noise
        return voicing, freqs, widths, noise

    def _bursts_at(self, times: np.ndarray, noise: np.ndarray) -> None:
        if not self._bursts:
            return
        lo = bisect.bisect_left(self._bursts, (times[0] - 8 * BURST_DECAY, -1, 0.0))
        for tb, band, level in self._bursts[lo:]:
            if tb > times[-1]:
                break
            dt = times - tb
            on = (dt >= 0) & (dt < 6 * BURST_DECAY)
            noise[on, band] += level * np.exp(-dt[on] / BURST_DECAY)

    def _breaths_at(self, times: np.ndarray, noise: np.ndarray) -> None:
        h = BAND_NAMES.index("h")
        for b in self.breaths:
            if b.end <= times[0] or b.start >= times[-1]:
                continue
            x = (times - b.start) / max(1e-3, b.end - b.start)
            on = (x >= 0) & (x < 1)
            noise[on, h] += 0.9 * np.sin(np.pi * x[on]) ** 2

    def _pitch(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(MIDI pitch with transitions and vibrato, loudness level) per frame."""
        n = times.size
        if not self.tones:
            return np.full(n, 60.0), np.full(n, 0.7)
        starts, pitches, levels, begin, end, lengths = self._tone_arrays
        i = np.clip(np.searchsorted(begin, times, side="right") - 1, 0, len(starts) - 1)
        prev = pitches[np.maximum(i - 1, 0)]
        span = np.maximum(end[i] - begin[i], 1e-6)
        x = np.clip((times - begin[i]) / span, 0.0, 1.0)
        ease = 0.5 - 0.5 * np.cos(np.pi * x)
        pitch = np.where(i > 0, prev + (pitches[i] - prev) * ease, pitches[i])
        before = times < begin[0]
        pitch[before] = pitches[0]
        level = np.where(i > 0, levels[np.maximum(i - 1, 0)] + (levels[i] - levels[np.maximum(i - 1, 0)]) * x,
                         levels[i])
        # vibrato: late on long notes, depth growing, one phase for the whole line
        v = self.voice
        since = times - starts[i]
        depth = np.clip((since - v.vibrato_delay) / VIBRATO_RAMP, 0.0, 1.0)
        depth[lengths[i] < VIBRATO_MIN_NOTE] = 0.0
        depth[before] = 0.0
        vib = (v.vibrato_cents / 100.0) * depth * np.sin(2 * np.pi * v.vibrato_rate * times)
        # a little slow drift (±6 cents), fixed by the seed, a function of time only
        ph = self._drift_phases
        drift = 0.03 * (np.sin(2 * np.pi * 0.31 * times + ph[0]) + np.sin(2 * np.pi * 0.73 * times + ph[1]))
        return pitch + vib + drift, level

    # -- samples ---------------------------------------------------------------------
    def render(self, n: int) -> np.ndarray:
        """The next ``n`` samples (float32). Blocks are made in whole control
        frames and handed out as asked, so the samples do not depend on how
        a caller cuts them."""
        out = [self._pending] if self._pending.size else []
        have = self._pending.size
        while have < n:
            m = max(HOP, -(-(n - have) // HOP) * HOP)
            chunk = self._chunk(m)
            out.append(chunk)
            have += chunk.size
        joined = np.concatenate(out) if len(out) > 1 else (out[0] if out else np.zeros(0, np.float32))
        self._pending = joined[n:]
        self.position += n
        return joined[:n]

    def _chunk(self, m: int) -> np.ndarray:
        """``m`` samples (a multiple of HOP) from the next control frame on."""
        if self._dirty:
            self._compile()
        rate = self.rate
        c0 = self._frame
        count = m // HOP
        self._frame += count
        wf = int(round(FORMANT_SMOOTH * rate / HOP))
        wa = int(round(AMP_SMOOTH * rate / HOP))
        frames = np.arange(c0 - wf, c0 + count + 1 + wf)
        times = frames * HOP / rate + self.offset
        voicing, freqs, widths, noise = self._targets(times)
        self._bursts_at(times, noise)
        self._breaths_at(times, noise)
        pitch, level = self._pitch(times)
        size = count + 1
        freqs = _smooth(freqs, wf, size)
        widths = _smooth(widths, wf, size)
        voicing = _smooth(voicing, wa, size)
        noise = _smooth(noise, max(1, wa // 3), size)
        keep = slice(wf, wf + size)
        pitch, level = pitch[keep], level[keep]
        f0 = 440.0 * 2.0 ** ((pitch - 69.0) / 12.0)
        ramp = np.arange(HOP) / HOP

        def at_samples(x: np.ndarray) -> np.ndarray:
            return (x[:-1, None] + (x[1:] - x[:-1])[:, None] * ramp[None, :]).reshape(-1)

        phase = self._phase + np.cumsum(2 * np.pi * at_samples(f0) / rate)
        self._phase = float(phase[-1] % (2 * np.pi))
        phase = np.mod(phase, 2 * np.pi).astype(np.float32)

        v = self.voice
        tilt = v.tilt + 0.35 * (0.7 - level)                 # softer: darker
        top = min(v.brightness, 0.45 * rate)
        kmax = max(1, int(top / max(40.0, float(f0.min()))))
        k = np.arange(1, kmax + 1, dtype=np.float64)[:, None]
        fk = k * f0[None, :]                                 # (K, C + 1)
        amp = k ** (-tilt[None, :]) * _tract(fk, freqs, widths)
        amp *= (voicing * level * GAIN)[None, :]
        amp[fk > top] = 0.0
        # harmonics under 1e-6 (120 dB under full scale, far under a 16-bit
        # step) are not worth their sines
        loud = np.flatnonzero(amp.max(axis=1) > 1e-6)
        kmax = int(loud[-1]) + 1 if loud.size else 1
        amp = amp[:kmax].astype(np.float32)
        kk = np.arange(1, kmax + 1, dtype=np.float32)[:, None]
        sines = np.sin(kk * phase[None, :]).reshape(kmax, count, HOP)
        # amplitudes ramp linearly across each frame: Σ (A0 + r·dA) sin
        voiced = np.einsum("kc,kcj->cj", amp[:, :-1], sines)
        voiced += ramp[None, :].astype(np.float32) * np.einsum("kc,kcj->cj", amp[:, 1:] - amp[:, :-1], sines)
        out = voiced.reshape(-1).astype(np.float64)

        white = self._rng.standard_normal(m)
        # aspiration: noise pulsed by the glottal cycle, under the voiced sound
        asp_level = at_samples(voicing * level) * v.breathiness
        if np.any(asp_level > 0):
            pulsed = white * (0.35 + 0.65 * (0.5 + 0.5 * np.cos(phase)) ** 2)
            out += 0.45 * asp_level * self._band(len(BAND_NAMES), pulsed)
        for j, name in enumerate(BAND_NAMES):
            env = noise[:, j]
            if not np.any(env > 1e-6):
                continue
            out += at_samples(env * level.clip(0.35, 1.0)) * BANDS[name][2] * self._band(j, white)
        return out.astype(np.float32)

    def _band(self, j: int, x: np.ndarray) -> np.ndarray:
        b, a, zi = self._filters[j]
        y, zf = lfilter(b, a, x, zi=zi)
        self._filters[j] = (b, a, zf)
        return y


def _tract(fk: np.ndarray, freqs: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """|H| of five cascaded formant resonators at the harmonics ``fk`` (K, C)."""
    out = np.ones_like(fk)
    f2 = fk * fk
    for i in range(freqs.shape[1]):
        fi = freqs[None, :, i]
        bi = widths[None, :, i]
        out *= (fi * fi) / np.sqrt((fi * fi - f2) ** 2 + (bi * fk) ** 2)
    return out


def _smooth(x: np.ndarray, w: int, size: int) -> np.ndarray:
    """The middle ``size`` frames of a moving average over 2w+1 frames
    along the first axis (``x`` has at least w frames of margin each side)."""
    c = np.cumsum(x, axis=0)
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), c], axis=0)
    valid = (c[2 * w + 1:] - c[:-2 * w - 1]) / (2 * w + 1)
    first = (len(valid) - size) // 2
    return valid[first:first + size]


def render_line(voice: VoiceType, phones: Sequence[Phone], tones: Sequence[Tone], seconds: float,
                breaths: Sequence[BreathSound] = (), rate: int = RATE, seed: int = 0,
                block: int = 8192) -> np.ndarray:
    """A whole line offline: ``seconds`` of samples from time 0."""
    synth = VoiceSynth(voice, rate, seed)
    synth.extend(phones, tones, breaths)
    total = int(round(seconds * rate))
    out = np.zeros(total, np.float32)
    for s in range(0, total, block):
        out[s:s + block] = synth.render(min(block, total - s))
    return out
