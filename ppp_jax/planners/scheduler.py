"""Resumable searches and the scheduler that runs many of them side by side.

A resumable search is a generator of *effects* (:data:`Steps`): where a planner used to call its
backend it writes ``answers = yield from ask(method, queries, *args)``, and ``yield from`` for a
sub-search. Two effects exist: :class:`Request` (a batch of one-movable queries of one backend
method, :data:`~ppp_jax.backends.QUERY_METHODS`) and :class:`Sync` (a function of the backend run
as it is, for the planners that cannot be resumed). The generator's return value is the search's
result.

:func:`drive` answers the effects of one search one by one (what every ``plan_*`` function does);
:func:`schedule` runs many searches in rounds: every round takes the pending request of each active
search, merges the requests by method and extra arguments (identical queries asked once), makes ONE
backend call per group and hands each search its answers. The answers do not depend on the batch,
so every search returns what it returns alone; one search is a chunk of one.

Times: a search's phases are timed with :func:`timed` on the search's own clock (:func:`now`), which
runs while the search computes and advances by its share of each backend call it took part in (the
call's time split by query count); alone, that clock is the wall clock.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from ..backends import QUERY_METHODS, Backend, MemoBackend
from ..queries import PushQuery
from .timing import TimedBackend

T = TypeVar("T")

#: Methods whose answers come from dense cost maps (``(H, W, H, W)`` int32, 4 MiB at 32x32), and the
#: most queries of one merged call to them: a chunk's searches all realizing their plans at once
#: would otherwise hold hundreds of maps.
MAP_METHODS = ("cost_maps", "forward_maps", "neighbourhoods", "push_c_paths")
MAP_PIECE = 16


@dataclass(frozen=True)
class Request:
    """One batch of queries for backend method ``method``, with its extra positional ``args`` (eps,
    costs); answered by the list the method returns."""

    method: str
    queries: tuple[PushQuery, ...]
    args: tuple = ()

    def __post_init__(self) -> None:
        if self.method not in QUERY_METHODS:
            raise ValueError(f"method {self.method!r} is not one of {', '.join(QUERY_METHODS)}")


@dataclass(frozen=True)
class Sync:
    """Run ``fn(backend)`` as it is (a planner that cannot be resumed); answered by its return value."""

    fn: Callable[[Backend], Any]


Effect = Request | Sync
#: A resumable search returning ``T``: it yields effects and is sent their answers.
Steps = Generator[Effect, Any, T]


def ask(method: str, queries: Sequence[PushQuery], *args: Any) -> Steps[list]:
    """The answers of ``backend.<method>(queries, *args)`` as a list; no effect for no query."""
    if not queries:
        return []
    return list((yield Request(method, tuple(queries), args)))


def answer(effect: Effect, backend: Backend) -> Any:
    """What ``backend`` answers to ``effect``."""
    if isinstance(effect, Sync):
        return effect.fn(backend)
    return getattr(backend, effect.method)(list(effect.queries), *effect.args)


def drive(steps: Steps[T], backend: Backend) -> T:
    """Run one search to its end, answering each effect with one backend call; a backend exception
    is raised inside the search, where the planner would have seen it."""
    try:
        effect = next(steps)
        while True:
            try:
                reply = answer(effect, backend)
            except Exception as err:  # noqa: BLE001 - the search decides what a failing call means
                effect = steps.throw(err)
            else:
                effect = steps.send(reply)
    except StopIteration as stop:
        return stop.value


def drive_iter(steps: Generator[Effect | T, Any, None], backend: Backend) -> Iterator[T]:
    """The values of a search that yields values among its effects (a lazy sequence of results), its
    effects answered synchronously by ``backend``."""
    reply: Any = None
    while True:
        try:
            item = steps.send(reply)
        except StopIteration:
            return
        if isinstance(item, Request | Sync):
            reply = answer(item, backend)
        else:
            reply = None
            yield item


class Recorded:
    """A stand-in backend that returns replies fetched ahead (method -> the reply to its one call), so
    a synchronous helper can assemble answers a search asked for as requests."""

    def __init__(self, replies: dict[str, Any]) -> None:
        self.replies = dict(replies)

    def __getattr__(self, method: str) -> Callable[..., Any]:
        if method not in QUERY_METHODS or method not in self.replies:
            raise AttributeError(method)
        reply = self.replies.pop(method)
        return lambda *args, **kwargs: reply


def resume(steps: Generator, reply: Any = None) -> Any:
    """The next item of ``steps`` after sending it ``reply``; None when it is exhausted (for a
    generator that yields values among its effects, consumed item by item)."""
    try:
        return steps.send(reply)
    except StopIteration:
        return None


# --- clocks ---------------------------------------------------------------------------------


class Clock:
    """A search's own time: it runs while the search computes (:meth:`start`/:meth:`stop`) and
    advances by the shares of backend calls (:meth:`add`)."""

    def __init__(self) -> None:
        self.spent = 0.0
        self.since: float | None = None

    def __call__(self) -> float:
        return self.spent + (time.perf_counter() - self.since if self.since is not None else 0.0)

    def start(self) -> None:
        self.since = time.perf_counter()

    def stop(self) -> None:
        self.spent = self()
        self.since = None

    def add(self, seconds: float) -> None:
        self.spent += seconds


#: The clock of the search being stepped (the wall clock outside :func:`schedule`).
_clock: Callable[[], float] = time.perf_counter


def now() -> float:
    """The current search's clock, in seconds."""
    return _clock()


@dataclass(frozen=True)
class Deadline:
    """When a search gives up with ``limit``: ``seconds`` after :meth:`start` on the search's own clock
    (:func:`now`; the wall clock when it runs alone), never when ``seconds`` is None. Every stage of
    a planner checks it (:meth:`passed`) between its steps, so a time budget holds to about one step."""

    seconds: float | None = None
    at: float = math.inf

    @classmethod
    def start(cls, seconds: float | None) -> Deadline:
        """The deadline ``seconds`` from now (None: never)."""
        return cls(seconds, math.inf if seconds is None else now() + float(seconds))

    def passed(self) -> bool:
        return now() > self.at

    def left(self) -> float:
        """Seconds left (``inf`` when there is no deadline)."""
        return self.at - now()

    @property
    def reason(self) -> str:
        return f"time budget of {self.seconds:.3g} s reached"


#: No time budget.
NO_DEADLINE = Deadline()


@contextmanager
def timed(timings: dict[str, float], key: str) -> Iterator[None]:
    """Add the time of the ``with`` body on the current search's clock to ``timings[key]`` (the wall
    time when the search runs alone; a body may span effects)."""
    t0 = now()
    try:
        yield
    finally:
        timings[key] = timings.get(key, 0.0) + now() - t0


# --- the scheduler --------------------------------------------------------------------------


@dataclass
class Finished(Generic[T]):
    """How a scheduled search ended: its ``value``, or the ``error`` it raised; ``seconds`` on its
    clock, ``kernel_s`` its share of the backend calls, ``effects`` the effects it made."""

    value: T | None = None
    error: BaseException | None = None
    seconds: float = 0.0
    kernel_s: float = 0.0
    effects: int = 0


@dataclass
class _Search:
    steps: Steps
    clock: Clock = field(default_factory=Clock)
    pending: Effect | None = None
    done: Finished = field(default_factory=Finished)


def _step(search: _Search, reply: Any = None, error: BaseException | None = None) -> None:
    """Resume ``search`` with ``reply`` (or raise ``error`` in it) until its next effect or its end."""
    global _clock
    search.clock.start()
    _clock = search.clock
    try:
        search.pending = search.steps.throw(error) if error is not None else search.steps.send(reply)
        search.done.effects += 1
    except StopIteration as stop:
        search.pending, search.done.value = None, stop.value
    except Exception as err:  # noqa: BLE001 - a failing search ends alone, the others go on
        search.pending, search.done.error = None, err
    finally:
        _clock = time.perf_counter
        search.clock.stop()
        search.done.seconds = search.clock.spent


def _query_key(query: PushQuery) -> tuple:
    """Equal for queries every method answers alike (the robot's cells included)."""
    return (*MemoBackend.key(query), query.robot_start, query.robot_goal)


def _group_key(request: Request) -> tuple:
    return (request.method, request.args)


def _answer_group(group: list[_Search], backend: Backend) -> None:
    """ONE backend call for the requests of ``group`` (one method, one set of extra arguments; cost-map
    methods in pieces of :data:`MAP_PIECE` queries), identical queries asked once; the call's time is
    shared by query count. If the merged call
    fails, each request is asked alone, so only the searches whose own call fails see an error."""
    first: Request = group[0].pending  # type: ignore[assignment]
    index: dict[tuple, int] = {}
    unique: list[PushQuery] = []
    slots: list[list[int]] = []
    for search in group:
        own = []
        for q in search.pending.queries:  # type: ignore[union-attr]
            k = _query_key(q)
            if k not in index:
                index[k] = len(unique)
                unique.append(q)
            own.append(index[k])
        slots.append(own)
    t0 = time.perf_counter()
    piece = MAP_PIECE if first.method in MAP_METHODS else max(len(unique), 1)
    try:
        replies = [
            r
            for lo in range(0, len(unique), piece)
            for r in getattr(backend, first.method)(unique[lo : lo + piece], *first.args)
        ]
    except Exception:  # noqa: BLE001 - fall back to one call per search
        for search in group:
            _answer_alone(search, backend)
        return
    spent = time.perf_counter() - t0
    total = sum(len(s) for s in slots)
    for search, own in zip(group, slots, strict=True):
        share = spent * len(own) / total
        search.clock.add(share)
        search.done.kernel_s += share
        _step(search, [replies[i] for i in own])


def _answer_alone(search: _Search, backend: Backend) -> None:
    """Answer ``search``'s pending effect with its own backend call, all its time its own."""
    timed_backend = TimedBackend(backend)
    t0 = time.perf_counter()
    try:
        reply, error = answer(search.pending, timed_backend), None  # type: ignore[arg-type]
    except Exception as err:  # noqa: BLE001 - raised inside the search
        reply, error = None, err
    search.clock.add(time.perf_counter() - t0)
    search.done.kernel_s += timed_backend.seconds
    _step(search, reply, error)


def schedule(searches: Sequence[Steps[T]], backend: Backend) -> list[Finished[T]]:
    """Run ``searches`` side by side to their ends; one :class:`Finished` per search, in order.

    Each round answers every pending :class:`Sync` effect alone, then every pending
    :class:`Request` in ONE merged call per (method, extra arguments), groups in the order their
    first request appears.
    """
    active = [_Search(s) for s in searches]
    for search in active:
        _step(search)
    while pending := [s for s in active if s.pending is not None]:
        groups: dict[tuple, list[_Search]] = {}
        for search in pending:
            if isinstance(search.pending, Sync):
                _answer_alone(search, backend)
            else:
                groups.setdefault(_group_key(search.pending), []).append(search)  # type: ignore[arg-type]
        for group in groups.values():
            _answer_group(group, backend)
    return [s.done for s in active]
