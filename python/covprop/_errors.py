"""The exception of a numerical failure (docs/python.md#errors)."""


class CovpropError(RuntimeError):
    """A computation did not succeed: its status is not ``"success"``.

    Bad input is never a CovpropError but a ``ValueError`` with the library's one-line message.
    ``summary`` is the computation's summary object (``summary.status``, ``summary.message``, ...);
    every call that raises this takes ``check=False`` to return the summary instead.
    """

    def __init__(self, what, summary):
        status = getattr(summary, "status", "?")
        message = getattr(summary, "message", "")
        super().__init__(f"{what}: {status}" + (f": {message}" if message else ""))
        self.summary = summary
        self.status = status


def _check(what, summary, check):
    """Raises CovpropError unless the summary's status is success (or check is false)."""
    if check and summary.status != "success":
        raise CovpropError(what, summary)
    return summary


def _options(cls, function, kwargs, **named):
    """An options object of the C++ class ``cls`` with the library's defaults, then ``named``
    and ``kwargs`` set by name; an unknown name is a TypeError as for any Python function."""
    o = cls()
    for key, value in list(named.items()) + list(kwargs.items()):
        if key.startswith("_") or not hasattr(o, key):
            raise TypeError(f"{function}() got an unexpected keyword argument '{key}'")
        setattr(o, key, value)
    return o
