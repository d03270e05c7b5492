"""Scores and lip-sync (SPEC §5): MusicXML in, phonemes, Preston Blair mouth
shapes placed like a singer, performance files and the score player."""
