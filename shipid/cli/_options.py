"""Types of the numeric command-line options, defined once for every subcommand.

Each is an argparse ``type=``: it turns the text of an option into its value or raises
:class:`argparse.ArgumentTypeError` saying what was expected and what came, which argparse prints
as one line (``shipid identify: error: argument --C: expected a positive number, got '0'``) with
exit status 2, before any work starts. This module imports nothing heavy: the parser of every
subcommand is built at each start of ``shipid``.

Examples
--------
>>> positive_float("0.5")
0.5
>>> per_output(positive_float)("5,5,4.5")
[5.0, 5.0, 4.5]
>>> float_list(positive_float)("0,1")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: expected comma-separated values, each a positive number, got '0,1' (0 is not)
"""
from __future__ import annotations

import argparse
import math

__all__ = [
    "DefaultsHelpFormatter",
    "finite_float",
    "float_list",
    "fraction",
    "n_jobs",
    "nonnegative_float",
    "nonnegative_int",
    "open_fraction",
    "per_output",
    "positive_float",
    "positive_int",
    "time_window",
]


def _named(check, expected: str):
    check.expected = expected
    check.__name__ = expected
    return check


def _number(text: str, expected: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None


def _checked(expected: str, accept):
    """An option type reading a float that ``accept`` must hold for (NaN never does)."""
    def check(text: str) -> float:
        value = _number(text, expected)
        if not (math.isfinite(value) and accept(value)):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return _named(check, expected)


finite_float = _checked("a finite number", lambda v: True)
positive_float = _checked("a positive number", lambda v: v > 0)
nonnegative_float = _checked("a number >= 0", lambda v: v >= 0)
fraction = _checked("a number in (0, 1]", lambda v: 0 < v <= 1)
open_fraction = _checked("a probability in (0, 1)", lambda v: 0 < v < 1)


def _integer(expected: str, accept):
    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not accept(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return _named(check, expected)


positive_int = _integer("a positive whole number", lambda v: v >= 1)
nonnegative_int = _integer("a whole number >= 0", lambda v: v >= 0)
#: joblib's workers: -1 for all cores or a positive count (0 workers run nothing).
n_jobs = _integer("-1 (all cores) or a positive number of workers", lambda v: v == -1 or v >= 1)


def _items(text: str, item, expected: str, counts=None) -> list:
    """The comma-separated values of ``text``, each read by ``item``; ``counts``: the numbers of
    values allowed (default any but none)."""
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts or (counts is not None and len(parts) not in counts):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    values = []
    for part in parts:
        try:
            values.append(item(part))
        except argparse.ArgumentTypeError:
            which = f" ({part} is not)" if len(parts) > 1 else ""
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}{which}") from None
    return values


def float_list(item):
    """An option type of comma-separated values, each of type ``item`` (one of the above)."""
    expected = f"comma-separated values, each {item.expected}"
    return _named(lambda text: _items(text, item, expected), expected)


def per_output(item):
    """An option type of one value or three comma-separated values (u, v, r), each an ``item``;
    returns the value or the list of three."""
    expected = f"one or three comma-separated values (u, v, r), each {item.expected}"

    def check(text: str):
        values = _items(text, item, expected, counts=(1, 3))
        return values[0] if len(values) == 1 else values

    return _named(check, expected)


def time_window(text: str) -> tuple:
    """``T0:T1`` in s (either side may be empty) as ``(t0, t1)``, with ``t0 < t1``."""
    expected = "T0:T1 in s with T0 < T1 (either side may be empty)"
    lo, sep, hi = str(text).partition(":")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    try:
        t0 = finite_float(lo) if lo.strip() else None
        t1 = finite_float(hi) if hi.strip() else None
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if t0 is not None and t1 is not None and not t0 < t1:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return (t0, t1)


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """The help formatter of every ``shipid`` parser: an option's help ends with its default.

    Like :class:`argparse.ArgumentDefaultsHelpFormatter`, but ``(default: ...)`` is added only
    where it says something: not for a default of ``None`` or ``False`` (an option that is off
    unless given), not for positional arguments, and not where the help already names its
    default (``(default 0.1)``, ``(default: detect)``). A list default is shown as it is typed
    (``--maneuver other``, not ``['other']``).
    """

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if (not action.option_strings or default is None or default is False
                or default is argparse.SUPPRESS or "default" in text.lower()):
            return text
        if isinstance(default, (list, tuple)):
            shown = " ".join(str(v) for v in default).replace("%", "%%")
        else:
            shown = "%(default)s"
        return f"{text} (default: {shown})"
