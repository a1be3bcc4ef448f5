"""The one error hierarchy of raabb.

Every error raabb raises on purpose derives from :class:`RaabbError` and from the
builtin it behaves like, so callers may catch either. Messages name the parameter,
the allowed range and the value given. The fronts (click, gRPC) map these classes to
exit codes and status codes in one place each.
"""

from __future__ import annotations


class RaabbError(Exception):
    """Base class of every error raabb raises on purpose."""


class InvalidParameter(RaabbError, ValueError):
    """A parameter is outside its allowed range.

    Attributes:
        parameter: the parameter's name as the user spelled it (``--mant``, ``exp_bits``).
        allowed: the allowed range or set, in words.
        value: the value given.
    """

    def __init__(self, parameter: str, allowed: str, value: object, hint: str = "") -> None:
        self.parameter = parameter
        self.allowed = allowed
        self.value = value
        self._init_args = (parameter, allowed, value, hint)
        msg = f"{parameter} must be {allowed}; got {value!r}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)

    def __reduce__(self):
        # raised in a worker process (a proof pool, a cluster), it must arrive whole: the
        # default pickling rebuilds it from the message alone, which this __init__ refuses
        args = getattr(self, "_init_args", None)
        return (type(self), args) if args is not None else super().__reduce__()


class InvalidFormat(InvalidParameter):
    """A floating-point format parameter is out of range."""


class InvalidScene(InvalidParameter):
    """A scene file is malformed; names the file and the place in it (``objects[0].size``)."""


class InvalidVectors(RaabbError, ValueError):
    """A vector file or array is malformed; names the row and the field when known."""

    def __init__(self, message: str, *, row: int | None = None, field: str | None = None,
                 source: str | None = None) -> None:
        self.row = row
        self.field = field
        self.source = source
        where = []
        if source:
            where.append(str(source))
        if row is not None:
            where.append(f"row {row}")
        if field:
            where.append(f"field {field}")
        super().__init__((": ".join([", ".join(where), message])) if where else message)


class PluginError(RaabbError, ValueError):
    """A user algorithm (``file.py:function``) cannot be loaded or is not valid."""


class PluginFailed(PluginError):
    """A user algorithm failed while it ran: it raised, called ``sys.exit``, returned
    something that is not what its kind must return, hung past its time limit, or took
    down the process it ran in (raabb runs plug-ins where that cannot take the caller
    with them: :mod:`raabb.isolation`)."""


class BackendUnavailable(RaabbError, ImportError):
    """A backend's library is missing; says what to install."""


class AlgorithmStyleError(RaabbError, TypeError):
    """An algorithm used a backend value as a Python bool or number (an ``if`` on a value)."""


class Cancelled(RaabbError):
    """Long work was stopped by its caller (``should_stop`` returned true).

    Attributes:
        partial: what was finished before the stop, when the work can say (a sweep's
            :class:`~raabb.sweep.SweepResult` over the vectors done, marked partial), else
            None.
    """

    def __init__(self, message: str = "", partial: object = None) -> None:
        self.partial = partial
        super().__init__(message)


class InternalError(RaabbError, RuntimeError):
    """A bug: an unexpected exception in a worker or isolated process, carried back to the
    front that started it. ``details`` holds the original traceback text."""

    def __init__(self, message: str, details: str = "") -> None:
        self.details = details
        super().__init__(message)


class ClusterError(RaabbError, ConnectionError):
    """A Dask cluster could not be reached, or lost work it cannot redo (a task whose
    every attempt killed its worker); never a verdict."""


class TimedOut(RaabbError, TimeoutError):
    """Isolated work did not finish within its time limit and was killed."""


class SolverError(RaabbError, RuntimeError):
    """A solver misbehaved: models that fail replay, or two solvers that disagree.

    Never a verdict. Carries the paths of the saved queries when there are any.
    """

    def __init__(self, message: str, saved: list[str] | None = None) -> None:
        self.saved = list(saved or [])
        if self.saved:
            message += " (queries saved: " + ", ".join(self.saved) + ")"
        super().__init__(message)


class ReplayMismatch(SolverError):
    """A counterexample did not replay through the gmpy2 model and the exact reference."""
