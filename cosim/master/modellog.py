"""What an FMU said through its logger callback: each distinct message once, with how often it
came, so that a model warning at every step costs one line to show and a bounded memory to keep.

``ModelLog`` is one instance's; ``merged`` puts several in the order their messages first came.
A ``stream`` (instance, status, text), when given, also receives every message as it comes (the
command line's ``--log-level all``, FMPy's logger)."""
from __future__ import annotations

import itertools
from dataclasses import dataclass

WARNING, ERROR = 1, 3  # fmi2Status / fmi3Status numbers (component.Status)
LABELS = ("ok", "warning", "discard", "error", "fatal", "pending")
"""The level each status number logs a message at, as FMPy and fmusim print it."""

_ORDER = itertools.count()  # first arrivals across every instance of the process: merged() sorts by it


@dataclass(frozen=True)
class Message:
    """``text`` logged by ``instance`` at ``status`` (an fmi2Status number), ``count`` times."""

    instance: str
    status: int
    text: str
    count: int
    order: int  # when it first came, among every instance's messages

    @property
    def level(self) -> str:
        """"warning", "error", ...: the status as a word."""
        return level_of(self.status)

    def __str__(self) -> str:
        """"motor: warning: current above the rating (300 times)"."""
        return line(self.instance, self.status, self.text) + (f" ({self.count} times)" if self.count > 1 else "")


def level_of(status: int) -> str:
    """The status number as a word: "warning", "error", ..."""
    return LABELS[status] if 0 <= status < len(LABELS) else str(status)


def line(instance: str, status: int, text: str) -> str:
    """One message as the command line shows it: "instance: level: text"."""
    return f"{instance}: {level_of(status)}: {text}"


class ModelLog:
    """One instance's messages.  At most ``DISTINCT`` distinct ones are kept (a model whose text
    changes at every step, a time or a value in it, would otherwise hold every one); the rest are
    counted, by status, as one message saying so (OVERFLOW)."""

    DISTINCT = 200
    OVERFLOW = f"(other messages, each new, beyond the first {DISTINCT} kept)"

    def __init__(self, instance: str, stream=None):
        self.instance = instance
        self.stream = stream
        self._kept: dict[tuple[int, str], list[int]] = {}  # (status, text) -> [count, order]
        self._others: dict[int, list[int]] = {}  # status -> [count, order] of the messages beyond the DISTINCT kept
        self.errors = 0  # messages at fmi2Error or worse
        self._last_error = self._last_warning = ""

    def add(self, status: int, text: str) -> None:
        if status >= ERROR:
            self.errors += 1
        if status == ERROR:  # not fmi2Fatal: pythonfmu's fatal messages only say that a Python call failed
            self._last_error = text
        if status >= WARNING:
            self._last_warning = text
        entry = self._kept.get((status, text))
        if entry is not None:
            entry[0] += 1
        elif len(self._kept) < self.DISTINCT:
            self._kept[(status, text)] = [1, next(_ORDER)]
        else:
            self._others.setdefault(status, [0, next(_ORDER)])[0] += 1
        if self.stream is not None:
            self.stream(self.instance, status, text)

    def last_problem(self) -> str:
        """The FMU's own explanation of a failure, as it logged it: its last fmi2Error message,
        else its last warning or worse ("" if none)."""
        return (self._last_error or self._last_warning).strip()

    def messages(self, least: int = WARNING) -> list[Message]:
        """The distinct messages at ``least`` or worse, in the order they first came."""
        kept = [Message(self.instance, status, text, count, order)
                for (status, text), (count, order) in self._kept.items() if status >= least]
        return kept + [Message(self.instance, status, self.OVERFLOW, count, order)
                       for status, (count, order) in self._others.items() if status >= least]


TRACEBACK = "Traceback (most recent call last):"


def one_line(text: str) -> str:
    """A logged explanation on one line: its text before a Python traceback (the exception the
    traceback ends with is named before it by our libraries), its whitespace made single spaces."""
    head, found, _ = text.partition(TRACEBACK)
    return " ".join((head if found and head.strip() else text).split())


def merged(logs, least: int = WARNING) -> list[Message]:
    """Every log's messages at ``least`` or worse, in the order they first came."""
    return sorted((m for log in logs for m in log.messages(least)), key=lambda m: m.order)
