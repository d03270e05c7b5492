"""``aria check [--actor ACTOR] FILE…``: validate action, actor, expression,
performance, device-profile, clips and glTF files."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from aria.actions.actionfile import load_action_file
from aria.actor import ACTOR_FILE, find_actor_folder, load_actor, parse_rig
from aria.errors import FileError, Problem
from aria.expressions.created import ExpressionTable
from aria.expressions.library import ChannelSet
from aria.tomlfile import TomlDocument

NAME = "check"
HELP = "validate action, actor, expression, performance, device-profile, clips and glTF files (path:line: message per problem)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE")
    parser.add_argument("--actor", metavar="ACTOR",
                        help="check expression names against this actor (default: the actor folder the file is in)")


def _context_actor(path: Path, actor: str | None) -> Path | None:
    """The actor whose expressions and channels a file is checked against."""
    if actor is not None:
        return find_actor_folder(actor)
    folder = path.resolve().parent
    return folder if (folder / ACTOR_FILE).is_file() else None


def check_actor_file(path: Path, actor: str | None) -> None:
    load_actor(path.parent)


def check_expressions_file(path: Path, actor: str | None) -> None:
    folder = _context_actor(path, actor)
    channels = parse_rig(TomlDocument.load(folder / ACTOR_FILE))[0] if folder else ChannelSet()
    ExpressionTable.load(path, channels)


def check_action_file(path: Path, actor: str | None) -> None:
    folder = _context_actor(path, actor)
    if folder is None:
        load_action_file(path)      # syntax alone
        return
    definition = load_actor(folder)
    load_action_file(path, lambda e: definition.expressions.resolve(e) is not None)


def check_performance_file(path: Path, actor: str | None) -> None:
    from aria.intelligence.score.performance import check_performance_file as check_performance
    check_performance(path, actor)


def check_device_profile(path: Path, actor: str | None) -> None:
    from aria.intelligence.devices.profile import load_profile
    load_profile(path)


def check_clips_file(path: Path, actor: str | None) -> None:
    from aria.stage.clips import load_clips_file
    folder = _context_actor(path, actor)
    if folder is None:
        raise FileError.single(path, 0, "a clips file is checked against its actor: put it in an actor "
                                        "folder or name one with --actor")
    load_clips_file(path, load_actor(folder).rig)


def check_model_file(path: Path, actor: str | None) -> None:
    from aria.stage.clips import clips_from_gltf
    from aria.stage.gltf import load_gltf
    clips_from_gltf(load_gltf(path))      # its animations become clips at run time


def check_vrm_file(path: Path, actor: str | None) -> None:
    from aria.stage.vrm import vrm_problems
    problems = vrm_problems(path)
    if problems:
        raise FileError(problems)


def checker_for(path: Path) -> Callable[[Path, str | None], None]:
    """Pick the checker by file name, then by content for other TOML files."""
    if path.suffix.lower() == ".vrm":
        return check_vrm_file
    if path.suffix in (".glb", ".gltf"):
        return check_model_file
    if path.name == "clips.toml":
        return check_clips_file
    if path.name == "performance.toml" or path.suffix.lower() in (".mxl", ".musicxml"):
        return check_performance_file
    if path.name == ACTOR_FILE:
        return check_actor_file
    if path.suffix == ".toml":
        try:
            doc = TomlDocument.load(path)
        except FileError:
            return check_expressions_file      # reports the syntax error
        if "node" in doc.data:
            return check_actor_file
        if isinstance(doc.data.get("device"), dict):
            return check_device_profile
        return check_expressions_file
    return check_action_file


def check(paths: list[str], actor: str | None = None) -> list[Problem]:
    problems: list[Problem] = []
    for name in paths:
        path = Path(name)
        if not path.is_file():
            problems.append(Problem(name, 0, "no such file"))
            continue
        try:
            checker_for(path)(path, actor)
        except FileError as exc:
            problems.extend(exc.problems)
    return problems


def run(args: argparse.Namespace) -> int:
    problems = check(args.files, args.actor)
    for problem in problems:
        print(problem, file=sys.stderr)
    if not problems:
        print(f"{len(args.files)} file{'s' if len(args.files) != 1 else ''} OK")
    return 1 if problems else 0
