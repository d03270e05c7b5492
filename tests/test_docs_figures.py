"""The README's examples and docs/perform.md's figures are what the code
does: every example command line parses, the trace example runs, the face
render example is long enough to show singing, and the figures quoted are
the ones ``tools/figures.py`` computes from the files."""

from __future__ import annotations

import re
import shlex

import pytest

from aria.cli import build_parser, main

from core_fixtures import PROJECT, load_tool


@pytest.fixture(scope="module")
def figures(aria_cache):
    figures_of = load_tool("figures").figures
    return {None: figures_of(None), 6: figures_of(6)}


def example_commands(text: str) -> list[list[str]]:
    """Each ``aria …`` command of indented or fenced example lines, as
    argument lists (comments dropped, ``a & b`` two commands)."""
    commands = []
    for line in re.findall(r"^(?:    )?((?:\.venv/bin/)?aria \S.*)$", text, flags=re.M):
        for part in line.split(" & "):
            words = shlex.split(part, comments=True)
            if words and words[0].endswith("aria"):
                commands.append(words[1:])
    return commands


def readme_examples() -> list[list[str]]:
    text = (PROJECT / "README.md").read_text(encoding="utf-8")
    steps = text[text.index("Some first steps:"):text.index("## The layers in the code")]
    return example_commands(steps)


def perform_examples() -> list[list[str]]:
    text = (PROJECT / "docs" / "perform.md").read_text(encoding="utf-8")
    block = text[text.index("```\n") + 4:]
    return example_commands(block[:block.index("```")])


def option(argv: list[str], name: str) -> str | None:
    return argv[argv.index(name) + 1] if name in argv else None


def test_every_example_line_parses():
    parser, _ = build_parser()
    examples = readme_examples() + perform_examples()
    assert len(examples) >= 15
    for argv in examples:
        args = parser.parse_args(argv)            # a wrong option exits here (SystemExit 2)
        assert args.command == argv[0]


def test_the_readme_trace_example_runs_and_writes_its_png(tmp_path, monkeypatch, capsys):
    (trace,) = [a for a in readme_examples() if a[0] == "trace"]
    monkeypatch.chdir(tmp_path)             # as on a fresh clone: no out/ yet
    assert main(trace) == 0
    png = tmp_path / option(trace, "--png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and "channels moved" in capsys.readouterr().out


def test_face_render_examples_show_the_singer_singing(figures):
    faces = [a for a in readme_examples() + perform_examples()
             if a[0] == "render" and (option(a, "--camera") or "").startswith("face:")]
    assert faces
    for argv in faces:
        bar = option(argv, "--from")
        start = int(bar) if bar else None
        assert start in figures, f"tools/figures.py has no figures for --from {bar}: add them to this test"
        singer = option(argv, "--camera").split(":", 1)[1]
        seconds = float(option(argv, "--seconds") or figures[start]["render_seconds"])
        assert figures[start]["first_vowel"][singer] < seconds - 2, (argv, figures[start]["first_vowel"])


def test_perform_md_quotes_what_tools_figures_prints(figures):
    text = " ".join((PROJECT / "docs" / "perform.md").read_text(encoding="utf-8").split())
    f, from6 = figures[None], figures[6]
    log = f["log"]
    assert log["simulated"]
    wanted = [
        f"**simulated**, {log['bars']} bars of {log['meter']} at about {log['bpm']} BPM, {log['beats']} beats",
        f"to bar {f['render_last_bar']}",
        f"is {f['render_seconds']:.1f} seconds and ends {f['render_ends']}",
        f"first vowel shows at {f['first_vowel']['Giggio']:.2f} s ({from6['first_vowel']['Giggio']:.2f} s "
        "with `--from 6`",
        f"until bar {f['valquiria_wakes_at_bar'].split(':')[0]} ({f['valquiria_wakes']:.2f} s)",
    ]
    missing = [w for w in wanted if w not in text]
    assert missing == [], missing
