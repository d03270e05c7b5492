"""A newcomer's papercuts (issue 12): output folders made, one exit-code
rule for every command, the CLI's small answers."""

from __future__ import annotations

from aria.cli import main


def test_outputs_go_into_folders_that_do_not_exist_yet(tmp_path, capsys):
    deep = tmp_path / "out" / "traces" / "t.csv"
    assert main(["trace", "giggio", "--seconds", "1", "--fps", "10", "--csv", str(deep)]) == 0
    rows = deep.read_text(encoding="utf-8").splitlines()
    assert len(rows) == 1 + 10 and rows[0].startswith("t,")
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder", encoding="utf-8")
    capsys.readouterr()
    assert main(["trace", "giggio", "--seconds", "1", "--csv", str(blocker / "t.csv")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"aria trace: {blocker}: is a file, not a folder (the output {blocker / 't.csv'} goes inside it)"]
