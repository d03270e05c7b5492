"""The action file (thesis Appendix I, Tabela I.2; SPEC §2), parsed into
immutable definitions.

    ActionGroup name [alpha] [defaultAction]
    Action name tin tdur tout [micro-action on the same line]
    expression tstart tin tdur tout curve params… [triggered_by curve params…]

``#`` starts a comment line; blank lines are ignored; keywords and curve names
are case-insensitive, expression and action names are not. A file with any
mistake is rejected whole, with one ``path:line: message`` per mistake."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from aria.actions.curves import Curve, make_curve
from aria.errors import FileError, Problem
from aria.limits import MAX_ACTION_SECONDS, MAX_CURVE_NUMBER, MAX_TEXT_FILE_BYTES

ALL_GROUP = "All"   # the group the system adds, holding every action (thesis 3.3.2 item 6)
TRIGGER_WORDS = ("triggered_by", "trigged_by")   # the thesis spells it both ways


KEYWORDS = ("actiongroup", "action")


def expression_name_problem(name: str) -> str | None:
    """Why ``name`` cannot stand first on a micro-action line (one
    whitespace-free token, not a comment, not a keyword, not a number), or
    None when an action file can use it."""
    if not name:
        return "give the expression a name"
    if any(ch.isspace() for ch in name):
        return f"{name!r}: a name is one word (an action file splits its lines at spaces)"
    if name.startswith("#"):
        return f"{name!r}: a line starting with # is a comment in an action file"
    if name.casefold() in KEYWORDS or name.casefold() in TRIGGER_WORDS:
        return f"{name!r} is an action-file keyword"
    if _is_number(name):
        return f"{name!r}: a name cannot be a number"
    return None


@dataclass(frozen=True)
class MicroActionDef:
    expression: str
    tstart: float
    tin: float
    tdur: float
    tout: float
    curve: Curve
    trigger: Curve | None = None
    line: int = 0


@dataclass(frozen=True)
class ActionDef:
    name: str
    group: str
    tin: float
    tdur: float
    tout: float
    micro: tuple[MicroActionDef, ...]
    line: int = 0

    @property
    def expressions(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(m.expression for m in self.micro))


@dataclass(frozen=True)
class GroupDef:
    name: str
    alpha: float
    default: str | None
    actions: tuple[ActionDef, ...]
    line: int = 0

    def action(self, name: str) -> ActionDef | None:
        for action in self.actions:
            if action.name == name:
                return action
        return None

    @property
    def action_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.actions)


@dataclass(frozen=True)
class ActionFile:
    path: str
    groups: tuple[GroupDef, ...]

    def group(self, name: str) -> GroupDef | None:
        for group in self.groups:
            if group.name == name:
                return group
        return None

    def all_actions(self) -> Iterator[ActionDef]:
        for group in self.groups:
            yield from group.actions

    def action_names_of(self, group: str | None) -> tuple[str, ...]:
        """The names of a group's actions; every action's when the group is
        not one of the file's (None, All): what an unknown name could have meant."""
        definition = self.group(group) if group is not None else None
        actions = definition.actions if definition is not None else tuple(self.all_actions())
        return tuple(a.name for a in actions)

    def find_action(self, name: str) -> ActionDef | None:
        """An action by name in any group (first in file order), for the All group."""
        return next((a for a in self.all_actions() if a.name == name), None)

    @property
    def expressions(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(e for a in self.all_actions() for e in a.expressions))


def _number(token: str, what: str, limit: float = MAX_CURVE_NUMBER) -> float:
    try:
        value = float(token)
    except ValueError:
        raise ValueError(f"{what} must be a number, got {token!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite, got {token!r}")
    if abs(value) > limit:
        raise ValueError(f"{what} must be between -{limit:g} and {limit:g}, got {token!r}")
    return value


def _is_number(token: str) -> bool:
    try:
        return math.isfinite(float(token))
    except ValueError:
        return False


def _times(tokens: list[str], names: tuple[str, ...]) -> list[float]:
    if len(tokens) < len(names):
        missing = " ".join(names[len(tokens):])
        raise ValueError(f"missing {missing} (expected {' '.join(names)})")
    values = [_number(tok, name, math.inf) for tok, name in zip(tokens, names)]
    for value, name in zip(values, names):
        if value < 0:
            raise ValueError(f"{name} must not be negative, got {value:g}")
        if value > MAX_ACTION_SECONDS:
            raise ValueError(f"{name} must be at most {MAX_ACTION_SECONDS:g} s (a day), got {value:g}")
    return values


def _curve(tokens: list[str], where: str) -> Curve:
    if not tokens:
        raise ValueError(f"missing {where} curve name")
    params = [_number(tok, f"{tokens[0]} parameter {i + 1}") for i, tok in enumerate(tokens[1:])]
    return make_curve(tokens[0], params)


def parse_micro_action(tokens: list[str], line: int = 0) -> MicroActionDef:
    """``expression tstart tin tdur tout curve params… [triggered_by curve params…]``."""
    if not tokens:
        raise ValueError("empty micro-action")
    expression = tokens[0]
    tstart, tin, tdur, tout = _times(tokens[1:5], ("tstart", "tin", "tdur", "tout"))
    rest = tokens[5:]
    if not rest:
        raise ValueError(f"micro-action {expression!r} has no curve")
    split = next((i for i, tok in enumerate(rest) if tok.casefold() in TRIGGER_WORDS), None)
    curve = _curve(rest if split is None else rest[:split], "micro-action")
    trigger = None if split is None else _curve(rest[split + 1:], "trigger")
    return MicroActionDef(expression, tstart, tin, tdur, tout, curve, trigger, line)


class _ActionFileParser:
    """One action file, line by line: groups, their actions, the micro-actions
    under each; every mistake kept with its line."""

    def __init__(self, path: str, known_expression: Callable[[str], bool] | None):
        self.path, self.known_expression = path, known_expression
        self.problems: list[Problem] = []
        self.groups: list[dict] = []
        self.group_names: set[str] = set()
        self.current_action: dict | None = None

    def line(self, number: int, tokens: list[str]) -> None:
        keyword = tokens[0].casefold()
        try:
            if keyword == "actiongroup":
                self.group(number, tokens)
            elif keyword == "action":
                self.action(number, tokens)
            else:
                if self.current_action is None:
                    raise ValueError(f"micro-action {tokens[0]!r} outside an Action"
                                     if self.groups else f"{tokens[0]!r} before any ActionGroup")
                self.micro(tokens, number)
        except ValueError as exc:
            self.problems.append(Problem(self.path, number, str(exc)))

    def group(self, number: int, tokens: list[str]) -> None:
        self.current_action = None
        if len(tokens) < 2:
            raise ValueError("ActionGroup needs a name")
        name = tokens[1]
        if name == ALL_GROUP:
            raise ValueError(f"group name {ALL_GROUP!r} is reserved for the group of all actions")
        if name in self.group_names:
            raise ValueError(f"group {name!r} defined twice")
        self.group_names.add(name)
        args = tokens[2:]
        alpha = 0.0
        if args and _is_number(args[0]):
            alpha = float(args.pop(0))
            if not 0.0 <= alpha <= 1.0:
                raise ValueError(f"alpha (transparency) must be in [0, 1], got {alpha:g}")
        if len(args) > 1:
            raise ValueError(f"unexpected {' '.join(args[1:])!r} after the default action")
        self.groups.append({"name": name, "alpha": alpha, "default": args[0] if args else None,
                            "actions": [], "names": set(), "line": number})

    def action(self, number: int, tokens: list[str]) -> None:
        self.current_action = None
        if not self.groups:
            raise ValueError("Action before any ActionGroup")
        if len(tokens) < 2:
            raise ValueError("Action needs a name and tin tdur tout")
        name = tokens[1]
        group = self.groups[-1]
        if name in group["names"]:
            raise ValueError(f"action {name!r} defined twice in group {group['name']!r}")
        tin, tdur, tout = _times(tokens[2:5], ("tin", "tdur", "tout"))
        action = {"name": name, "tin": tin, "tdur": tdur, "tout": tout, "micro": [], "line": number}
        group["actions"].append(action)
        group["names"].add(name)
        self.current_action = action
        if len(tokens) > 5:          # Tabela 4.2: the micro-action on the same line
            self.micro(tokens[5:], number)

    def micro(self, tokens: list[str], number: int) -> None:
        micro = parse_micro_action(tokens, number)
        if self.known_expression is not None and not self.known_expression(micro.expression):
            raise ValueError(f"unknown expression {micro.expression!r}")
        self.current_action["micro"].append(micro)

    def check_defaults(self) -> None:
        for group in self.groups:
            default = group["default"]
            if default is not None and default not in group["names"]:
                self.problems.append(Problem(self.path, group["line"], f"default action {default!r} is not an "
                                                                       f"action of group {group['name']!r}"))
            elif default is not None:
                action = next(a for a in group["actions"] if a["name"] == default)
                if action["tin"] + action["tdur"] <= 0 < action["tout"]:
                    # it would fall the instant it starts, and return at once: the frame loop froze
                    self.problems.append(Problem(
                        self.path, action["line"], f"default action {default!r} of group {group['name']!r} falls "
                        "as it starts (tin + tdur is 0): give it a rise or hold, or make all three times 0 "
                        "(runs until stopped)"))

    def result(self) -> ActionFile:
        return ActionFile(self.path, tuple(
            GroupDef(g["name"], g["alpha"], g["default"],
                     tuple(ActionDef(a["name"], g["name"], a["tin"], a["tdur"], a["tout"], tuple(a["micro"]),
                                     a["line"]) for a in g["actions"]),
                     g["line"])
            for g in self.groups))


def parse_action_file(text: str, path: str | Path = "<actions>",
                      known_expression: Callable[[str], bool] | None = None) -> ActionFile:
    """Parse a whole file; raise :class:`FileError` listing every mistake.

    ``known_expression`` checks micro-action expression names against an actor
    (created expressions and basic-library channels); without it only syntax is
    checked."""
    parser = _ActionFileParser(str(path), known_expression)
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if stripped and not stripped.startswith("#"):
            parser.line(number, stripped.split())
    parser.check_defaults()
    if parser.problems:
        raise FileError(parser.problems)
    return parser.result()


def load_action_file(path: str | Path, known_expression: Callable[[str], bool] | None = None) -> ActionFile:
    try:
        if Path(path).stat().st_size > MAX_TEXT_FILE_BYTES:
            raise FileError.single(path, 1, f"larger than the {MAX_TEXT_FILE_BYTES >> 20} MiB limit")
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise FileError.single(path, 0, f"cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise FileError.single(path, 1, "not UTF-8 text") from None
    return parse_action_file(text, path, known_expression)
