"""The accompaniment: notes in beats, scheduled through the musical clock to
a MIDI output port or the built-in synthesizer (offline to WAV)."""
