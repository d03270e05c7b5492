"""The README's first two commands are the ones that set up and run; CI runs
exactly the README's test command."""

import re

from core_fixtures import PROJECT


def readme_commands():
    text = (PROJECT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"^    (\S.*)$", text, flags=re.M)[:2]


def test_ci_runs_exactly_the_readme_test_command():
    main_job, tests = readme_commands()
    assert "aria" in main_job and main_job.startswith("bash scripts/setup.sh && ")
    assert "pytest" in tests and tests.startswith("bash scripts/setup.sh && ")
    ci = (PROJECT / ".ci" / "run").read_text(encoding="utf-8").strip().splitlines()
    assert ci[-1] == tests
