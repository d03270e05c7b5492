"""The kiosk's attract scene on a virtual clock: the invitation from the
first frame, the singers' glances, a visitor's count-in, the bow and the
curtain when they walk away; captions from the installation's profile."""

from __future__ import annotations

import numpy as np
import pytest

from aria.errors import FileError
from aria.performing.kiosk import BOW, GLANCE_EVERY, caption_for
from aria.performing.kiosk_profile import KioskProfile, load_kiosk_profile
from aria.performing.soak import HeadlessKiosk, Visitor, attract_screenshot
from aria.stage.caption import printable

from e2e_fixtures import aria


def test_invitation_glances_count_in_bow_and_curtain(tmp_path):
    profile = load_kiosk_profile(_profile(tmp_path, 'language = "pt"'))
    kiosk = HeadlessKiosk(idle=2.0, profile=profile, source="serial:/dev/ttyUSB0")
    try:
        seen: list[tuple[str, float, str, float]] = []

        def watch() -> None:
            t = kiosk.clock.t
            seen.append((kiosk.kiosk.state, t - kiosk.kiosk.since, *kiosk.kiosk.caption(t)))

        kiosk.run_until(lambda: kiosk.kiosk.state == "attract", 10.0, 10.0)
        watch()
        state, into, text, curtain = seen[0]
        # the first frame of the attract scene already invites, in the profile's language, naming the baton
        assert state == "attract" and into < 1.0
        assert text == "Pegue a batuta — ou levante a mão — e reja\nBatuta: serial:/dev/ttyUSB0"
        assert curtain == 1.0                       # the curtain opens on it …
        glances = kiosk.kiosk.glances
        kiosk.run_for(GLANCE_EVERY * 2, 10.0)
        assert kiosk.kiosk.caption(kiosk.clock.t)[1] == 0.0      # … and is open
        assert kiosk.kiosk.glances - glances == 2, "a singer glances at the audience every few seconds"
        kiosk.visit(Visitor(0.0, "simulated", 8.0, seed=4), fps=10.0, on_frame=watch)
        kiosk.run_for(0.1, 10.0)
        p = kiosk.live.production           # (the attract loop's again by now: its log beats quarters)
        bar = p.performance.beat_grid(p.score).place(0)[1]     # beats a conductor gives bar 1: 6/8 in 2
    finally:
        kiosk.close()
    states = [s[0] for s in seen]
    assert states.index("performing") < states.index("bow") < len(states) - states[::-1].index("attract")
    counts = [s[2] for s in seen if s[0] == "performing" and s[2]]
    # the count-in: the first bar's beats, one by one, then the caption goes
    assert bar == 2 and counts[:1] == ["1"] and set(counts) == {str(b + 1) for b in range(bar)}, (bar, counts)
    bows = [s for s in seen if s[0] == "bow"]
    assert bows[0][2] == "Bravo! Obrigado"
    curtains = [s[3] for s in bows]
    assert curtains == sorted(curtains) and curtains[-1] > 0.9                # the curtain closes over the bow
    assert bows[-1][1] <= BOW + 0.11


def test_caption_rules_and_the_pixel_font():
    p = KioskProfile()
    assert caption_for("performing", 1.0, 2.5, 4, p, "mouse") == ("3", 0.0)
    assert caption_for("performing", 9.0, 4.0, 4, p, "mouse") == ("", 0.0)
    assert caption_for("bow", BOW / 2, 30.0, 4, p, "mouse") == ("Bravo! Thank you", 0.5)
    assert printable("Pegue a batuta — ou levante a mão, e reja!") == "PEGUE A BATUTA - OU LEVANTE A MAO  E REJA."


def _profile(tmp_path, kiosk: str, captions: str = "") -> str:
    path = tmp_path / "kiosk.toml"
    path.write_text(f"[kiosk]\n{kiosk}\nstate_dir = \"{tmp_path / 'state'}\"\n" + (f"\n[captions]\n{captions}\n"
                                                                                   if captions else ""))
    return str(path)


def test_profile_mistakes_name_their_line(tmp_path):
    with pytest.raises(FileError, match=r"kiosk.toml:2: unknown language 'xx'"):
        load_kiosk_profile(_profile(tmp_path, 'language = "xx"'))
    with pytest.raises(FileError, match=r"kiosk.toml:6: caption 'invite': bad placeholder"):
        load_kiosk_profile(_profile(tmp_path, 'language = "en"', 'invite = "Conduct {who}"'))
    custom = load_kiosk_profile(_profile(tmp_path, "idle = 12", 'invite = "Dirija!"'))
    assert custom.idle == 12.0 and custom.caption("invite") == "Dirija!" and custom.caption("bow") == "Bravo! Thank you"
    done = aria("perform", "--kiosk", "--kiosk-profile", _profile(tmp_path, "idle = -1"), check=False,
                env={"DISPLAY": ":0"})
    assert done.returncode == 1 and done.stderr.strip().endswith("kiosk.toml:2: idle must be a positive number of seconds")


def test_screenshot_shows_the_invitation_within_a_second(tmp_path):
    image, text = attract_screenshot(0.9, (480, 270))
    assert text.startswith("Pick up the baton")
    # the caption: white pixel-font text in a dark panel, centred in the lower quarter of the frame
    white = (image.astype(int) > 235).all(axis=2)
    rows = np.nonzero(white[135:].sum(axis=1) > 20)[0] + 135
    cols = np.nonzero(white[200:].sum(axis=0) > 0)[0]
    assert white[200:].sum() > 500 and len(rows) >= 10, (white[200:].sum(), rows)
    assert abs((cols.min() + cols.max()) / 2 - 240) < 25, (cols.min(), cols.max())
