"""Python's ``logging`` inside an FMU, to the host's FMI logger.  Every FMU the toolchain builds
carries this file (as ``<package>/_fmi_logging.py``, beside its own copy of pythonfmu or PythonFMU3,
whose ``__init__`` calls ``install``) and runs it there; the toolchain itself reads only CATEGORIES.

A record of the FMU's own loggers (``logging.getLogger(__name__)`` in the slave script or in any
module it carries) goes, when the slave emits it during a call of one of its instances, to that
instance's log queue, which the slave library hands to the host with the call's status:

- the category is the level's name (DEBUG, INFO, WARNING, ERROR, CRITICAL);
- the message's status is fmi2OK below WARNING and fmi2Warning from it, a tag of the message
  only: the call's status is what the method answered (pythonfmu's rule), so a record never
  changes it (an exception does);
- the text is the record's message, as the handler formats it (``%(message)s``).

The instance is the slave whose method runs, innermost, on the thread that emitted the record. A
record emitted outside any call (a thread of the model's own, an import) reaches only the
handlers the process has.  The libraries decide what the host gets: every record with logging on
(only the categories the host chose, if it chose any), and with logging off only the warnings of
a call that does not return fmi2OK.  The FMU's loggers pass every
level (so that a host that turns logging on gets DEBUG); the process's other loggers keep theirs.
"""
from __future__ import annotations

import logging
import sys

# The categories the records come in, for the modelDescription's LogCategories.
CATEGORIES = {
    "DEBUG": "Python logging's DEBUG records of the model (with logging on)",
    "INFO": "Python logging's INFO records of the model (with logging on)",
    "WARNING": "Python logging's WARNING records of the model (messages of status Warning)",
    "ERROR": "Python logging's ERROR records of the model (messages of status Warning: the call goes on)",
    "CRITICAL": "Python logging's CRITICAL records of the model (messages of status Warning: the call goes on)",
}
OK, WARNING = 0, 1  # fmi2OK, fmi2Warning


class Message:
    """A queued log message as the slave library reads it (pythonfmu's LogMsg has the same)."""

    __slots__ = ("category", "msg", "status")

    def __init__(self, status: int, category: str, msg: str):
        self.status, self.category, self.msg = status, category, msg


def is_slave(candidate) -> bool:
    """A pythonfmu or PythonFMU3 slave: an instance of a class named Fmi2Slave or Fmi3Slave
    (each FMU has its own copy of its package, so the class is known by its name) with a log
    queue."""
    return isinstance(getattr(candidate, "log_queue", None), list) and \
        any(cls.__name__ in ("Fmi2Slave", "Fmi3Slave") for cls in type(candidate).__mro__)


def calling_slave(frame):
    """The slave whose method is the innermost on the stack from ``frame`` outwards, or None."""
    while frame is not None:
        code = frame.f_code
        if code.co_argcount and code.co_varnames[0] == "self":
            candidate = frame.f_locals.get("self")
            if is_slave(candidate):
                return candidate
        frame = frame.f_back
    return None


class ToFmiLog(logging.Handler):
    """The handler on the FMU's loggers: each record to the queue of the slave that emitted it."""

    def emit(self, record: logging.LogRecord) -> None:
        slave = calling_slave(sys._getframe(1))
        if slave is None:
            return
        try:
            text = self.format(record)
        except Exception:
            self.handleError(record)
            return
        slave.log_queue.append(Message(OK if record.levelno < logging.WARNING else WARNING, record.levelname, text))


def install(*names: str) -> ToFmiLog:
    """The handler on the loggers ``names`` (the FMU's slave module and its package), which then
    pass every level."""
    handler = ToFmiLog(logging.DEBUG)
    for name in names:
        logger = logging.getLogger(name)
        logger.setLevel(logging.DEBUG)
        logger.addHandler(handler)
    return handler
