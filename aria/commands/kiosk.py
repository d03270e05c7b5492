"""``aria kiosk install|status|supervise|screenshot``: setting up and
watching an unattended installation (docs/perform.md, *A kiosk for a season*)."""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from pathlib import Path

from aria.commands.arguments import bounded, parse_size, writable_path
from aria.paths import PROJECT_ROOT

NAME = "kiosk"
HELP = "set up an unattended kiosk (systemd unit, autostart, log rotation), show its status, supervise it"

UNIT = "aria-kiosk.service"
ROTATE_UNIT = "aria-kiosk-logrotate"
ROOT = PROJECT_ROOT


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="kiosk_command", metavar="ACTION")
    install = sub.add_parser("install", help="write the systemd user unit, the desktop autostart entry and a "
                                              "daily log rotation")
    install.add_argument("--config-dir", type=Path, default=None, metavar="DIR",
                         help="where the files go (default $XDG_CONFIG_HOME or ~/.config)")
    install.add_argument("--state-dir", type=Path, default=None, metavar="DIR",
                         help="the kiosk's state file and log (default $XDG_STATE_HOME/aria)")
    install.add_argument("--enable", action="store_true",
                         help="also run systemctl --user daemon-reload and enable --now the units")
    install.add_argument("perform_args", nargs=argparse.REMAINDER, metavar="-- PERFORM ARGS",
                         help="arguments for aria perform --kiosk (after --), e.g. -- --baton serial:/dev/ttyUSB0")
    status = sub.add_parser("status", help="uptime, visitors today, the last error")
    status.add_argument("--state-dir", type=Path, default=None, metavar="DIR")
    supervise = sub.add_parser("supervise", help="run the kiosk and restart it when it crashes or freezes "
                                                  "(what the systemd unit does, without systemd)")
    supervise.add_argument("--watchdog-sec", type=bounded(float, 0.5, 3600.0), default=6.0, metavar="S",
                           help="restart when the frame loop has not pinged for S seconds (default 6)")
    supervise.add_argument("--restart-sec", type=bounded(float, 0.0, 3600.0), default=1.0, metavar="S",
                           help="wait before a restart (default 1)")
    supervise.add_argument("command", nargs=argparse.REMAINDER, metavar="-- COMMAND",
                           help="what to run (default: aria perform --kiosk)")
    shot = sub.add_parser("screenshot", help="render the attract scene with its invitation to a PNG (offscreen)")
    shot.add_argument("-o", "--output", type=writable_path, required=True, metavar="PNG")
    shot.add_argument("--at", type=bounded(float, 0.0, 3600.0), default=0.9, metavar="S",
                      help="seconds into the attract scene (default 0.9)")
    shot.add_argument("--size", type=parse_size, default=(1280, 720), metavar="WxH")
    shot.add_argument("--kiosk-profile", type=Path, metavar="FILE")
    shot.add_argument("--baton", default="mouse", metavar="SOURCE", help="the source the caption names")


def _rest(args: list[str]) -> list[str]:
    return args[1:] if args[:1] == ["--"] else args


def run(args: argparse.Namespace) -> int:
    from aria.performing.kiosk_profile import default_state_dir
    what = args.kiosk_command
    if what is None:
        print("aria kiosk: say install, status, supervise or screenshot (aria kiosk --help)", file=sys.stderr)
        return 2
    if what == "status":
        from aria.performing.watchdog import status_lines
        for line in status_lines(args.state_dir or default_state_dir()):
            print(line)
        return 0
    if what == "supervise":
        from aria.performing.watchdog import supervise
        command = _rest(args.command) or [sys.executable, "-m", "aria", "perform", "--kiosk"]
        try:
            return supervise(command, watchdog_sec=args.watchdog_sec, restart_sec=args.restart_sec)
        except KeyboardInterrupt:
            return 130
    if what == "screenshot":
        return _screenshot(args)
    return _install(args, default_state_dir())


# The files `aria kiosk install` writes, filled in by install_files (str.format: {{ }} are braces).
_SERVICE = """[Unit]
Description=Aria kiosk: virtual singers that follow a conductor
After=graphical-session.target

[Service]
Type=notify
NotifyAccess=main
WorkingDirectory={root}
Environment=XDG_STATE_HOME={state_home}
ExecStart={exec_line}
# a crash: started again in a second; a frozen frame loop (no watchdog ping for 6 s): killed and started
# again, so a visitor waits under 10 s
Restart=on-failure
RestartSec=1
WatchdogSec=6
TimeoutStartSec=90
StandardOutput=append:{log}
StandardError=append:{log}

[Install]
# started at login (with `loginctl enable-linger` even before anyone logs in)
WantedBy=default.target
"""

_ROTATE_SERVICE = """[Unit]
Description=Rotate the Aria kiosk's log

[Service]
Type=oneshot
ExecStart=/usr/sbin/logrotate --state {rotate_state} {rotate_config}
"""

_ROTATE_TIMER = """[Unit]
Description=Rotate the Aria kiosk's log every day

[Timer]
OnCalendar=daily
Persistent=true

[Install]
WantedBy=timers.target
"""

_LOGROTATE = """# the Aria kiosk's log: one file a day, two weeks kept (copytruncate: the kiosk keeps writing)
{log} {{
    daily
    rotate 14
    missingok
    notifempty
    compress
    delaycompress
    copytruncate
}}
"""

# a desktop session: the systemd unit when there is a user manager, else our own supervisor
_DESKTOP = """[Desktop Entry]
Type=Application
Name=Aria kiosk
Comment=Virtual singers that follow a conductor (unattended)
Exec=sh -c {desktop_command}
Path={root}
X-GNOME-Autostart-enabled=true
NoDisplay=true
"""

_PROFILE = """# The kiosk's profile: the captions' language and text, where its state goes (docs/perform.md).
[kiosk]
language = "en"            # en, pt, es, it, de, fr
state_dir = "{state}"

# [captions]               # any caption replaced; {{source}} the baton, {{count}} the count-in beat
# invite = "Pick up the baton — or raise your hand — and conduct"
"""


def install_files(config: Path, state: Path, perform_args: list[str], python: str = sys.executable) -> dict[str, str]:
    """The files ``aria kiosk install`` writes: path (under ``config``) → text."""
    perform = [python, "-m", "aria", "perform", "--kiosk", *perform_args]
    if "--kiosk-profile" not in perform_args:
        profile = config / "aria" / "kiosk.toml"
        perform += ["--kiosk-profile", str(profile)]
    log = state / "kiosk.log"
    supervise = shlex.join([python, "-m", "aria", "kiosk", "supervise", "--", *perform])
    fields = {
        "root": ROOT, "state": state, "state_home": state.parent, "exec_line": shlex.join(perform), "log": log,
        "rotate_state": state / "logrotate.state", "rotate_config": config / "aria" / "logrotate.conf",
        "desktop_command": shlex.quote(f"systemctl --user start {UNIT} 2>/dev/null || exec {supervise} "
                                       f">>{shlex.quote(str(log))} 2>&1"),
    }
    files = {
        f"systemd/user/{UNIT}": _SERVICE.format(**fields),
        f"systemd/user/{ROTATE_UNIT}.service": _ROTATE_SERVICE.format(**fields),
        f"systemd/user/{ROTATE_UNIT}.timer": _ROTATE_TIMER,
        "aria/logrotate.conf": _LOGROTATE.format(**fields),
        "autostart/aria-kiosk.desktop": _DESKTOP.format(**fields),
    }
    if "--kiosk-profile" not in perform_args:
        files["aria/kiosk.toml"] = _PROFILE.format(**fields)
    return files


def _install(args: argparse.Namespace, default_state: Path) -> int:
    config = args.config_dir or Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    state = (args.state_dir or default_state).expanduser().resolve()
    files = install_files(config.expanduser().resolve(), state, _rest(args.perform_args))
    state.mkdir(parents=True, exist_ok=True)
    from aria.tomlfile import write_atomically
    for relative, text in files.items():
        path = config / relative
        if relative == "aria/kiosk.toml" and path.exists():
            print(f"kept {path} (yours)")
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, text)
        print(f"wrote {path}")
    enable = ["systemctl", "--user", "enable", "--now", UNIT, f"{ROTATE_UNIT}.timer"]
    if args.enable:
        for command in (["systemctl", "--user", "daemon-reload"], enable):
            done = subprocess.run(command, capture_output=True, text=True)
            if done.returncode != 0:
                print(f"aria kiosk: {' '.join(command)}: {done.stderr.strip() or done.returncode}", file=sys.stderr)
                return 1
        print(f"enabled {UNIT} (it starts at login) and the daily log rotation")
    else:
        print(f"to start it at every login: systemctl --user daemon-reload && {' '.join(enable)}")
    print(f"status: aria kiosk status   log: {state / 'kiosk.log'}")
    return 0


def _screenshot(args: argparse.Namespace) -> int:
    from aria.errors import FileError
    from aria.performing.kiosk_profile import KioskProfile, load_kiosk_profile
    from aria.performing.soak import attract_screenshot
    from aria.stage.offscreen import save_png
    try:
        profile = load_kiosk_profile(args.kiosk_profile) if args.kiosk_profile else KioskProfile()
    except FileError as exc:
        print(exc, file=sys.stderr)
        return 1
    image, caption = attract_screenshot(args.at, args.size, profile, args.baton)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    save_png(args.output, image)
    print(f"wrote {args.output}: {args.at:g} s into the attract scene, caption {caption!r}")
    return 0
