#!/usr/bin/env python3
"""Fetch the REAL conducting takes that ``bench/conductor.py`` scores into
``devices/logs/real/conducting-tutor/`` (git-ignored: the data carry no
licence that allows redistribution; see ``devices/logs/real/SOURCE.md`` and
``LICENCE.md``). Each file is pinned to the commit it was read at and
checked as a take after downloading; a file that fails is one line and the
rest go on.

    .venv/bin/python tools/fetch_real_conducting.py [--out DIR] [--base URL]"""

from __future__ import annotations

import argparse
import sys
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from aria.errors import FileError  # noqa: E402
from aria.intelligence.conductor.takes import read_tutor_csv  # noqa: E402

REPOSITORY = "salgian/Conducting_Tutor_F25"
BASE = "https://raw.githubusercontent.com"
FOLDER = "ml/ml_data_extraction/training_data"
A = "af924b5a7cee1c347bd3280e20195dcc3b222a38"
D = "dcd527ba978a1606d705b0c7e01bd07017a1a99c"
# take → the commit it was read at (the repository's files, March 2026)
TAKES = {
    "conducting_2_4_20260304_112625.csv": D, "conducting_2_4_20260304_112715.csv": A,
    "conducting_2_4_20260304_112758.csv": D, "conducting_2_4_20260304_112856.csv": A,
    "conducting_2_4_20260304_113207.csv": A, "conducting_2_4_20260304_113307.csv": D,
    "conducting_2_4_20260304_113412.csv": A, "conducting_2_4_20260304_113530.csv": D,
    "conducting_3_4_20260304_112052.csv": A, "conducting_3_4_20260304_113802.csv": A,
    "conducting_3_4_20260304_113947.csv": A, "conducting_3_4_20260304_114105.csv": A,
    "conducting_3_4_20260304_114232.csv": A, "conducting_3_4_20260304_114442.csv": A,
    "conducting_3_4_20260304_114634.csv": A, "conducting_3_4_20260304_114724.csv": D,
    "conducting_3_4_20260304_114820.csv": D, "conducting_4_4_20260304_111531.csv": A,
    "conducting_4_4_20260304_114917.csv": A, "conducting_4_4_20260304_222911.csv": D,
    "conducting_4_4_20260304_223023.csv": A, "conducting_4_4_20260304_223553.csv": A,
    "conducting_4_4_20260304_223628.csv": D, "conducting_4_4_20260304_223708.csv": D,
}


def fetch(out: Path, base: str = BASE, timeout: float = 20.0) -> tuple[int, int]:
    """Download every take into ``out``; returns (fetched, failed)."""
    out.mkdir(parents=True, exist_ok=True)
    fetched = failed = 0
    for name, commit in TAKES.items():
        url = f"{base.rstrip('/')}/{REPOSITORY}/{commit}/{FOLDER}/{name}"
        try:
            with urllib.request.urlopen(url, timeout=timeout) as reply:
                data = reply.read()
            with tempfile.TemporaryDirectory() as folder:
                check = Path(folder) / name
                check.write_bytes(data)
                read_tutor_csv(check)         # a take, or a clear line saying why not
        except (urllib.error.URLError, OSError, FileError) as exc:
            print(f"{url}: {exc}", file=sys.stderr)
            failed += 1
            continue
        (out / name).write_bytes(data)
        fetched += 1
    return fetched, failed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "devices" / "logs" / "real" / "conducting-tutor")
    parser.add_argument("--base", default=BASE, help="where the repository's raw files are served")
    args = parser.parse_args(argv)
    fetched, failed = fetch(args.out, args.base)
    print(f"{fetched} takes in {args.out}" + (f", {failed} failed" if failed else ""))
    return 0 if fetched and not failed else 1


if __name__ == "__main__":
    sys.exit(main())
