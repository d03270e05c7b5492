"""Where the project's own folders are: one definition, so a moved module
cannot count its parents wrong."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
ACTORS_DIR = PROJECT_ROOT / "actors"
DEVICES_DIR = PROJECT_ROOT / "devices"
SCORES_DIR = PROJECT_ROOT / "scores"
