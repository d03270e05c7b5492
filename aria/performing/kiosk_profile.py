"""A kiosk's installation profile (``aria perform --kiosk --kiosk-profile FILE``):
the captions in the installation's language and its text, where the state
file and the log go.

```toml
[kiosk]
language = "pt"                 # en, pt, es, it, de, fr built in
idle = 45                       # optional: seconds without conducting before the attract loop
state_dir = "~/.local/state/aria"

[captions]                      # optional: any caption replaced
invite = "Pegue a batuta — ou levante a mão — e reja"
baton = "Batuta: {source}"
count_in = "{count}"
bow = "Bravo! Obrigado"
```

``{source}`` is the baton source (``serial:…``, ``mouse``…), ``{count}``
the beat of the count-in bar."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from aria.errors import FileError
from aria.tomlfile import TomlDocument, reject_unknown_keys

CAPTIONS: dict[str, dict[str, str]] = {
    "en": {"invite": "Pick up the baton — or raise your hand — and conduct", "baton": "Baton: {source}",
           "count_in": "{count}", "bow": "Bravo! Thank you"},
    "pt": {"invite": "Pegue a batuta — ou levante a mão — e reja", "baton": "Batuta: {source}",
           "count_in": "{count}", "bow": "Bravo! Obrigado"},
    "es": {"invite": "Toma la batuta — o levanta la mano — y dirige", "baton": "Batuta: {source}",
           "count_in": "{count}", "bow": "¡Bravo! Gracias"},
    "it": {"invite": "Prendi la bacchetta — o alza la mano — e dirigi", "baton": "Bacchetta: {source}",
           "count_in": "{count}", "bow": "Bravo! Grazie"},
    "de": {"invite": "Nimm den Taktstock — oder heb die Hand — und dirigiere", "baton": "Taktstock: {source}",
           "count_in": "{count}", "bow": "Bravo! Danke"},
    "fr": {"invite": "Prenez la baguette — ou levez la main — et dirigez", "baton": "Baguette : {source}",
           "count_in": "{count}", "bow": "Bravo ! Merci"},
}


def default_state_dir() -> Path:
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "aria"


@dataclass(frozen=True)
class KioskProfile:
    language: str = "en"
    captions: dict[str, str] = field(default_factory=lambda: dict(CAPTIONS["en"]))
    idle: float | None = None
    state_dir: Path = field(default_factory=default_state_dir)

    def caption(self, key: str, **values: object) -> str:
        return self.captions[key].format(**values)


def load_kiosk_profile(path: str | Path) -> KioskProfile:
    """The profile in ``path``; a mistake is a :class:`FileError` naming its line."""
    doc = TomlDocument.load(path)
    data = doc.data
    try:
        reject_unknown_keys(data, {"kiosk", "captions"}, "the file")
        kiosk = data.get("kiosk", {})
        captions = data.get("captions", {})
        if not isinstance(kiosk, dict) or not isinstance(captions, dict):
            raise ValueError("[kiosk] and [captions] must be tables")
        reject_unknown_keys(kiosk, {"language", "idle", "state_dir"}, "[kiosk]")
        reject_unknown_keys(captions, set(CAPTIONS["en"]), "[captions]")
    except ValueError as exc:
        raise FileError.single(path, 1, str(exc)) from None
    language = kiosk.get("language", "en")
    if language not in CAPTIONS:
        raise FileError.single(path, doc.line_of("language", "kiosk"),
                               f"unknown language {language!r} (built in: {', '.join(CAPTIONS)}; "
                               "any other: write every caption under [captions])")
    texts = dict(CAPTIONS[language])
    for key, text in captions.items():
        if not isinstance(text, str):
            raise FileError.single(path, doc.line_of(key, "captions"), f"caption {key!r} must be a string")
        try:
            text.format(source="x", count=1)
        except (KeyError, IndexError, ValueError) as exc:
            raise FileError.single(path, doc.line_of(key, "captions"),
                                   f"caption {key!r}: bad placeholder {exc} (use {{source}} or {{count}})") from None
        texts[key] = text
    idle = kiosk.get("idle")
    if idle is not None and (not isinstance(idle, (int, float)) or isinstance(idle, bool) or idle <= 0):
        raise FileError.single(path, doc.line_of("idle", "kiosk"), "idle must be a positive number of seconds")
    state_dir = kiosk.get("state_dir")
    if state_dir is not None and not isinstance(state_dir, str):
        raise FileError.single(path, doc.line_of("state_dir", "kiosk"), "state_dir must be a path")
    return KioskProfile(language, texts, float(idle) if idle is not None else None,
                        Path(state_dir).expanduser() if state_dir else default_state_dir())
