"""Device adapters (serial trackers, HID, MIDI, OSC, mouse), their profiles,
and time-stamped JSON-lines logs of everything they send (SPEC §3)."""
