"""Asking the operating system to run a timing thread before ordinary work.

The accompaniment's sends are due to the millisecond; a render loop, a
browser or a video encoder on the same cores makes an ordinary thread wake
late by tens of milliseconds. Linux runs a ``SCHED_FIFO`` thread as soon as
it is runnable (root or ``CAP_SYS_NICE``, or an rtprio limit in
``/etc/security/limits.conf``); failing that a negative nice value helps
against other processes. Neither can help when the whole machine is paused
(a virtual machine's host taking its CPUs away): ``bench/conductor.py``
measures that apart."""

from __future__ import annotations

import os
import threading


def raise_priority(priority: int = 20) -> str:
    """Raise the calling thread's scheduling priority as far as allowed;
    returns what it got, for the console and the log."""
    policy = getattr(os, "SCHED_FIFO", None)
    if policy is not None:
        try:
            # pid 0 is the calling thread on Linux, not the whole process; a
            # program it starts (ffmpeg, espeak-ng) must not inherit the priority
            os.sched_setscheduler(0, policy | getattr(os, "SCHED_RESET_ON_FORK", 0), os.sched_param(priority))
            return f"real-time priority {priority} (SCHED_FIFO)"
        except OSError:          # PermissionError without the capability
            pass
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -10)
        return "nice -10"
    except (AttributeError, OSError):
        return "normal priority (no permission to raise it)"
