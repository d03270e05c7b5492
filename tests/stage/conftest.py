"""Fixtures shared by the stage tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def exported_giggio(tmp_path_factory) -> Path:
    """Giggio as VRM 1.0, written by the real `aria export` (the VRM tests' own data)."""
    folder = tmp_path_factory.mktemp("vrm")
    result = subprocess.run([sys.executable, "-m", "aria", "export", "giggio", "-o", str(folder / "giggio.vrm")],
                            cwd=folder, capture_output=True, text=True, timeout=120,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert result.returncode == 0, result.stderr
    return folder / "giggio.vrm"

