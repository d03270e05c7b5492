"""IFP/1.0's requests against one show, without sockets or threads: the words
of a request and the show time it is stamped with go in, a :class:`Result`
(code, body, what it started, whether it altered the show) comes out.

The transport (:mod:`aria.ifp.server`) frames, limits and authenticates, then
hands the words here; session replay and the recorder (:mod:`aria.ifp.record`)
use this layer directly. Everything reaches the show through its compositor's
and body animator's thread-safe command APIs, and the checks that belong to
the compositor (blend modes, a complete group order, transparency bounds) are
left to it: its ``ValueError`` is answered 400."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

from aria.actions.actionfile import ALL_GROUP
from aria.actions.compositor import Compositor, Overrides, UnknownAction, UnknownActor, UnknownGroup
from aria.ifp.protocol import (ACTION_NOT_FOUND, ACTOR_NOT_FOUND, ANIMATION_NOT_FOUND, BAD_REQUEST,
                               GROUP_NOT_FOUND, NOT_IMPLEMENTED, OK, ProtocolError, bad, format_number,
                               parse_id, parse_number, parse_overrides, shorten)
from aria.limits import TIME_SCALE_RANGE

log = logging.getLogger("aria.ifp")


class ShowLike(Protocol):
    """What IFP needs of a :class:`aria.show.Show`. ``body`` is read at each
    request, so a stage that installs its animator later is seen."""

    compositor: Compositor
    body: Any


@dataclass(frozen=True)
class Started:
    """An action a request started: its instance id, the action (the one drawn,
    for ExecuteActionFromActionGroup) and the actor."""

    instance: int
    action: str
    actor: str


@dataclass(frozen=True)
class Result:
    """What one request did: the status ``code``, the body lines, the
    ``Error:`` text, what it started, whether it altered the show (what a
    recorder keeps: a query or a refused request did not), and whether the
    client asked to close."""

    code: int
    body: tuple[str, ...] = ()
    error: str = ""
    started: Started | None = None
    changed: bool = False
    quit: bool = False

    @property
    def lines(self) -> list[str]:
        """The body as a client reads it, with its ``Error:`` line."""
        return [*self.body, f"Error: {self.error}"] if self.error else list(self.body)


class _Answer(NamedTuple):
    code: int
    body: list[str]
    started: Started | None = None
    quit: bool = False


_Handler = Callable[..., _Answer]


class _Request(NamedTuple):
    handler: _Handler
    changes: bool          # a 200 answer means the show was altered


class Commands:
    """The IFP requests (GET, ACTOR, QUIT; AUTH is the transport's) for the
    actors of ``show``.

    The ids it hands out are remembered per actor until :meth:`forget` (the
    action ended, or the client that started it left), so StopAction accepts
    an id still waiting for its TimeStart."""

    def __init__(self, show: ShowLike):
        self.show = show
        self._issued: dict[int, str] = {}      # instance id → actor

    def attach(self, show: ShowLike) -> None:
        """Drive ``show`` from now on; the ids started on the previous one are forgotten."""
        self.show = show
        self._issued.clear()

    def forget(self, instance: int) -> None:
        self._issued.pop(instance, None)

    @property
    def compositor(self) -> Compositor:
        return self.show.compositor

    def run(self, words: Sequence[str], at: float | None) -> Result:
        """Answer one request (its words, version dropped) with time stamp ``at``
        (show seconds; None: the next frame). Never raises: a bad request, or
        a failure inside a command, is a status code."""
        request = self._REQUESTS.get(words[0].upper()) if words else None
        if request is None:
            return Result(NOT_IMPLEMENTED, error=f"unknown command {shorten(words[0] if words else '')!r}")
        try:
            answer = request.handler(self, list(words[1:]), at)
        except ProtocolError as exc:
            return Result(exc.code, error=exc.message)
        except Exception as exc:      # never let one request take the server down
            log.exception("ifp: request %r failed", " ".join(words)[:200])
            return Result(BAD_REQUEST, error=f"request failed: {shorten(str(exc), 120)}")
        if answer.started is not None:
            self._issued[answer.started.instance] = answer.started.actor
        return Result(answer.code, tuple(answer.body), started=answer.started,
                      changed=request.changes and answer.code == OK, quit=answer.quit)

    # -- QUIT -------------------------------------------------------------------
    def _quit(self, args: Sequence[str], at: float | None) -> _Answer:
        if args:
            raise bad("QUIT takes no arguments: QUIT IFP/1.0")
        return _Answer(OK, [], quit=True)

    # -- GET --------------------------------------------------------------------
    def _get(self, args: Sequence[str], at: float | None) -> _Answer:
        if not args:
            raise bad("GET needs what to get: Actors, Actions, Expressions, Animations or Groups")
        what = args[0].lower()
        rest = args[1:]
        if what == "actors":
            if rest:
                raise bad("GET Actors takes no arguments")
            names = self.compositor.actor_names
            return _Answer(OK, [f"Number of Actors: {len(names)}", "Actor Names: " + " ".join(names)])
        handler = self.GET.get(what)
        if handler is None:
            raise ProtocolError(NOT_IMPLEMENTED, f"unknown GET {shorten(args[0])!r}")
        if len(rest) != 1:
            raise bad(f"GET {args[0]} needs one actor name: GET {args[0]} <ActorName> IFP/1.0")
        actor = self._actor(rest[0])
        return _Answer(OK, handler(self, actor))

    def _get_actions(self, actor: str) -> list[str]:
        groups = self.compositor.actor_actions(actor).groups
        body = [f"Number of ActionGroups: {len(groups)}"]
        for group in groups:
            names = group.action_names
            body += [f"ActionGroup: {group.name}", f"Number of Actions: {len(names)}",
                     "Actions: " + " ".join(names)]
        return body

    def _get_expressions(self, actor: str) -> list[str]:
        # The basic library's channels first (the appendix' example lists
        # ahh ohh …), then the actor's created expressions and their aliases.
        compositor = self.compositor
        names = list(dict.fromkeys([*compositor.actor_channels(actor), *compositor.actor_expressions(actor)]))
        return [f"Number of Expressions: {len(names)}", "Expressions: " + " ".join(names)]

    def _get_animations(self, actor: str) -> list[str]:
        names = tuple(self.show.body.animation_names(actor))
        return [f"Number of Animations: {len(names)}", "Animations: " + " ".join(names)]

    def _get_groups(self, actor: str) -> list[str]:
        groups = self.compositor.groups(actor)
        queued = self.compositor.queued(actor)
        body = [f"Number of ActionGroups: {len(groups)}"]
        for group in groups:
            active = next((running for running in group.running if running.active), None)
            waiting = "; ".join(f"{action} ActionId: {instance}"
                                for name, action, instance in queued if name == group.name)
            body += [f"ActionGroup: {group.name}", f"Transparency: {format_number(group.transparency)}",
                     f"Mode: {group.mode}", f"Default: {group.default or ''}".rstrip(),
                     (f"Active: {active.action} ActionId: {active.instance}" if active else "Active:"),
                     f"Queued: {waiting}".rstrip()]
        return body

    # -- ACTOR ------------------------------------------------------------------
    def _actor(self, name: str) -> str:
        if name not in self.compositor.actor_names:
            raise ProtocolError(ACTOR_NOT_FOUND, f"no actor {shorten(name)!r}; actors: "
                                + shorten(" ".join(self.compositor.actor_names), 120))
        return name

    def _actor_command(self, args: Sequence[str], at: float | None) -> _Answer:
        if len(args) < 2:
            raise bad("ACTOR needs an actor name and a command: ACTOR <ActorName> <Command> … IFP/1.0")
        handler = self.ACTOR.get(args[1].lower())
        if handler is None:
            raise ProtocolError(NOT_IMPLEMENTED, f"unknown ACTOR command {shorten(args[1])!r}")
        actor = self._actor(args[0])
        try:
            return handler(self, actor, list(args[2:]), at)
        except UnknownActor:
            raise ProtocolError(ACTOR_NOT_FOUND, f"no actor {shorten(actor)!r}") from None
        except UnknownGroup as exc:
            raise ProtocolError(GROUP_NOT_FOUND, f"{actor} has no action group {_key(exc)!r}; "
                                + self._known_groups(actor)) from None
        except UnknownAction as exc:
            raise ProtocolError(ACTION_NOT_FOUND, f"{actor}: no action {_key(exc)!r}; "
                                + self._known_actions(actor, args[2] if len(args) > 2 else None)) from None
        except ValueError as exc:       # the compositor's own checks
            raise bad(shorten(str(exc), 200)) from None

    def _known_groups(self, actor: str) -> str:
        return "groups: " + shorten(" ".join(g.name for g in self.compositor.groups(actor)), 200)

    def _known_actions(self, actor: str, group: str | None) -> str:
        """The actions a client could have meant: the group's, or every one."""
        actions = self.compositor.actor_actions(actor)
        where = f"in {group}" if group is not None and actions.group(group) is not None else "of " + actor
        return f"actions {where}: " + shorten(" ".join(actions.action_names_of(group)), 200)

    def _group(self, actor: str, name: str) -> str:
        if name not in {g.name for g in self.compositor.groups(actor)}:
            raise ProtocolError(GROUP_NOT_FOUND, f"{actor} has no action group {shorten(name)!r}; "
                                + self._known_groups(actor))
        return name

    @staticmethod
    def _started(actor: str, group: str, action: str, instance: int) -> _Answer:
        return _Answer(OK, [f"Action {group} {action} ActionId: {instance}", f"Action {instance} started."],
                       Started(instance, action, actor))

    def _execute(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if len(args) < 2:
            raise bad("ExecuteAction needs a group and an action: "
                      "ExecuteAction <ActionGroup> <ActionName> [Intensity v] [TimeStart v] … IFP/1.0")
        group, action = args[0], args[1]
        overrides = Overrides(**parse_overrides(args[2:]))
        instance = self.compositor.execute(actor, group, action, overrides, at=at)
        return self._started(actor, group, action, instance)

    def _execute_random(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if not args:
            raise bad("ExecuteActionFromActionGroup needs a group: "
                      "ExecuteActionFromActionGroup <ActionGroup> IFP/1.0")
        group = args[0]
        overrides = Overrides(**parse_overrides(args[1:]))
        instance, action = self.compositor.execute_random(actor, group, overrides, at=at)
        return self._started(actor, group, action, instance)

    def _stop_action(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if len(args) == 1:
            instance = parse_id(args[0])
            if instance is None:
                raise bad(f"StopAction takes an ActionId or a group and an action, got {shorten(args[0])!r}")
            running = {r.instance for g in self.compositor.groups(actor) for r in g.running}
            # An id this layer handed out may still wait for its TimeStart.
            if instance not in running and self._issued.get(instance) != actor:
                raise ProtocolError(ACTION_NOT_FOUND, f"{actor} runs no action with ActionId {instance}")
            self.compositor.stop(instance, at=at)
            return _Answer(OK, [])
        if len(args) == 2:
            group, action = self._group(actor, args[0]), args[1]
            actions = self.compositor.actor_actions(actor)
            definition = actions.group(group)
            known = (actions.find_action(action) if group == ALL_GROUP
                     else definition.action(action) if definition is not None else None)
            if known is None:
                raise ProtocolError(ACTION_NOT_FOUND, f"{actor}: group {group} has no action {shorten(action)!r}; "
                                    + self._known_actions(actor, group))
            self.compositor.stop_action(actor, group, action, at=at)
            return _Answer(OK, [])
        raise bad("StopAction takes an ActionId, or a group and an action")

    def _stop_group(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if len(args) != 1:
            raise bad("StopActionGroup needs one group: StopActionGroup <ActionGroup> IFP/1.0")
        self.compositor.stop_group(actor, args[0], at=at)
        return _Answer(OK, [])

    def _stop_all(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if args:
            raise bad("StopAll takes no arguments")
        self.compositor.stop_all(actor, at=at)
        return _Answer(OK, [])

    def _execute_animation(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if len(args) == 2 and args[1].lower() != "timescale":
            name, scale_text = args
        elif len(args) == 3 and args[1].lower() == "timescale":
            name, scale_text = args[0], args[2]
        elif len(args) == 1:
            name, scale_text = args[0], None
        else:
            raise bad("ExecuteAnimation takes a name and an optional scale: "
                      "ExecuteAnimation <AnimationName> [TimeScale <factor>] IFP/1.0")
        scale = 1.0 if scale_text is None else parse_number(scale_text, "TimeScale")
        low, high = TIME_SCALE_RANGE
        if not low <= scale <= high:
            raise bad(f"TimeScale must be between {low:g} and {high:g}, got {shorten(scale_text)}")
        body = self.show.body
        if name not in tuple(body.animation_names(actor)):
            raise ProtocolError(ANIMATION_NOT_FOUND, f"{actor} has no animation {shorten(name)!r}")
        try:
            body.play(actor, name, time_scale=scale, at=at)
        except KeyError:
            raise ProtocolError(ANIMATION_NOT_FOUND, f"{actor} has no animation {shorten(name)!r}") from None
        return _Answer(OK, [f"Animation {name} TimeScale: {format_number(scale)}"])

    def _set_transparency(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if len(args) != 2:
            raise bad("SetTransparency needs a group and a value: SetTransparency <ActionGroup> <0..1> IFP/1.0")
        value = parse_number(args[1], "transparency")
        if not 0.0 <= value <= 1.0:
            # said in the protocol's words (the compositor checks it too)
            raise bad(f"transparency must be between 0 (opaque) and 1 (no influence), got {args[1]}")
        self.compositor.set_transparency(actor, self._group(actor, args[0]), value, at=at)
        return _Answer(OK, [])

    def _set_mode(self, actor: str, args: list[str], at: float | None) -> _Answer:
        if len(args) != 2:
            raise bad("SetMode needs a group and a mode: SetMode <ActionGroup> over|add IFP/1.0")
        # The compositor refuses an unknown mode (400) before an unknown group (403).
        self.compositor.set_mode(actor, args[0], args[1].lower(), at=at)
        return _Answer(OK, [])

    def _set_order(self, actor: str, args: list[str], at: float | None) -> _Answer:
        order = [self._group(actor, name) for name in args]
        if ALL_GROUP not in order:
            order.append(ALL_GROUP)   # the automatic group of all actions stays on top unless placed
        # The compositor refuses an order that does not name every group once.
        self.compositor.set_order(actor, order, at=at)
        return _Answer(OK, [])

    GET: dict[str, Callable[["Commands", str], list[str]]] = {
        "actions": _get_actions, "actionfile": _get_actions,
        "expressions": _get_expressions, "expressionfile": _get_expressions,
        "animations": _get_animations, "groups": _get_groups,
    }

    ACTOR: dict[str, _Handler] = {
        "executeaction": _execute,
        "executeactionfromactiongroup": _execute_random,
        "stopaction": _stop_action,
        "stopactiongroup": _stop_group,
        "executeanimation": _execute_animation,
        "settransparency": _set_transparency,
        "setmode": _set_mode,
        "setorder": _set_order,
        "stopall": _stop_all,
    }

    # Every ACTOR command queues into the compositor or the body animator: those
    # alter the show (and are recorded); GET and QUIT only read.
    _REQUESTS: dict[str, _Request] = {
        "GET": _Request(_get, changes=False),
        "ACTOR": _Request(_actor_command, changes=True),
        "QUIT": _Request(_quit, changes=False),
    }
    REQUESTS: tuple[str, ...] = tuple(_REQUESTS) + ("AUTH",)


def _key(exc: KeyError) -> str:
    return shorten(str(exc.args[0]) if exc.args else "?")
