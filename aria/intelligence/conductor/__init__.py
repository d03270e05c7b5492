"""The conductor: ictus detection, tempo following and the one musical clock (SPEC §6)."""
