"""Argument checks shared by the whole package: one message form that names the argument and what is allowed.

Holds:

- :func:`check_int`: an integer (``bool`` refused) within optional bounds, or ``None`` where allowed.
- :func:`check_number`: a finite real number within optional (open or closed) bounds, or ``None``.
- :func:`check_seed`: a non-negative integer seed (what ``numpy.random.SeedSequence`` accepts).
- :func:`check_choice`: one of a fixed tuple of strings (the module constants that configs also use).
- :func:`check_pair`: a scalar or a pair of scalars, each checked by one of the above (grid resolution, extent).
- :func:`check_text`: a non-empty string (a name, a label).
- :func:`check_bool`: a ``bool`` (``0``, ``1`` and strings such as ``"no"`` refused).
- :func:`check_mapping`: a mapping (keyword arguments, weights, options) as a ``dict``, optionally with allowed keys.
- :func:`check_callable`: a callable.
- :func:`check_array`: a finite float64 array of a given number of dimensions (vectors, bounds, action sequences).
- :func:`check_path`: a file or folder path (``str`` or ``os.PathLike``, not empty), or ``None`` where allowed.

Every public function and constructor of the package checks its arguments first with these, so bad input fails
before any work starts with a message of the form ``"`name` should be ... Received ..."`` (Gymnasium's form).
This module imports nothing of the project, so every layer may use it.

Example:
    >>> check_int(3, "resolution", low=3)
    3
    >>> check_int(2.7, "resolution", low=3)
    Traceback (most recent call last):
    ...
    ValueError: `resolution` should be an int >= 3. Received 2.7
    >>> check_choice("filter", "normalization", ("unit", "filter"))
    'filter'
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, TypeVar, overload

import numpy as np

__all__ = ["check_array", "check_bool", "check_callable", "check_choice", "check_int", "check_mapping",
           "check_number", "check_pair", "check_path", "check_seed", "check_text"]

T = TypeVar("T")


def _bounds_text(low: float | None, high: float | None, low_open: bool = False, high_open: bool = False) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high}")
    return (" " + " and ".join(parts)) if parts else ""


@overload
def check_int(value: Any, name: str, *, low: int | None = None, high: int | None = None,
              optional: Literal[False] = False) -> int: ...


@overload
def check_int(value: Any, name: str, *, low: int | None = None, high: int | None = None,
              optional: bool) -> int | None: ...


def check_int(value: Any, name: str, *, low: int | None = None, high: int | None = None,
              optional: bool = False) -> int | None:
    """``value`` as an ``int`` in ``[low, high]``; ``None`` passes only with ``optional=True``.

    Floats (even ``3.0``), strings and ``bool`` are refused: a silently truncated ``2.7`` would change a result.
    """
    if value is None and optional:
        return None
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok:
        ivalue = int(value)
        ok = (low is None or ivalue >= low) and (high is None or ivalue <= high)
    if not ok:
        none = "None or " if optional else ""
        raise ValueError(f"`{name}` should be {none}an int{_bounds_text(low, high)}. Received {value!r}")
    return ivalue


@overload
def check_number(value: Any, name: str, *, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False, optional: Literal[False] = False) -> float: ...


@overload
def check_number(value: Any, name: str, *, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False, optional: bool) -> float | None: ...


def check_number(value: Any, name: str, *, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False, optional: bool = False) -> float | None:
    """``value`` as a finite ``float`` within the bounds (``low_open``/``high_open`` exclude them)."""
    if value is None and optional:
        return None
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok:
        fvalue = float(value)
        ok = math.isfinite(fvalue)
        if ok and low is not None:
            ok = fvalue > low if low_open else fvalue >= low
        if ok and high is not None:
            ok = fvalue < high if high_open else fvalue <= high
    if not ok:
        none = "None or " if optional else ""
        bounds = _bounds_text(low, high, low_open, high_open)
        raise ValueError(f"`{name}` should be {none}a finite number{bounds}. Received {value!r}")
    return fvalue


@overload
def check_seed(value: Any, name: str = "seed", *, optional: Literal[False] = False) -> int: ...


@overload
def check_seed(value: Any, name: str = "seed", *, optional: bool) -> int | None: ...


def check_seed(value: Any, name: str = "seed", *, optional: bool = False) -> int | None:
    """A seed: an int >= 0 (``numpy.random.default_rng`` and ``SeedSequence`` refuse negative ones)."""
    return check_int(value, name, low=0, optional=optional)


def check_choice(value: Any, name: str, choices: Sequence[str]) -> str:
    """``value`` if it is one of ``choices`` (compared as strings; an Enum member passes by its value)."""
    raw = getattr(value, "value", value)
    if not isinstance(raw, str) or raw not in choices:
        raise ValueError(f"`{name}` should be one of {tuple(choices)}. Received {value!r}")
    return raw


def check_pair(value: Any, name: str, check: Callable[[Any, str], T]) -> tuple[T, T]:
    """A scalar (used for both axes) or a pair, each entry checked by ``check(entry, name)``."""
    if isinstance(value, str):
        raise ValueError(f"`{name}` should be a number or a pair of numbers. Received {value!r}")
    if isinstance(value, Sequence) or (hasattr(value, "__len__") and hasattr(value, "__getitem__")):
        if len(value) != 2:
            raise ValueError(f"`{name}` should be a scalar or a pair. Received {len(value)} entries: {value!r}")
        return check(value[0], name), check(value[1], name)
    checked = check(value, name)
    return checked, checked


def check_text(value: Any, name: str) -> str:
    """``value`` if it is a ``str`` with something other than spaces in it (a name that titles and files show)."""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"`{name}` should be a non-empty str. Received {value!r}")
    return value


def check_bool(value: Any, name: str) -> bool:
    """``value`` if it is a ``bool`` (or ``numpy.bool_``): ``"no"`` would be truthy and ``2`` is no answer."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"`{name}` should be True or False. Received {value!r}")
    return bool(value)


def check_mapping(value: Any, name: str, *, optional: bool = True,
                  keys: Collection[str] | None = None) -> dict[Any, Any]:
    """``value`` as a ``dict`` (``None`` gives ``{}`` when ``optional``); with ``keys``, only those keys are allowed.

    A list of pairs is refused: ``dict([1])`` fails with a message that names no argument.
    """
    if value is None and optional:
        return {}
    if not isinstance(value, Mapping):
        none = "None or " if optional else ""
        raise ValueError(f"`{name}` should be {none}a mapping (a dict). Received {value!r}")
    out = dict(value)
    if keys is not None:
        unknown = sorted(str(k) for k in out if k not in keys)
        if unknown:
            raise ValueError(f"`{name}` has unknown key(s) {unknown}; allowed: {sorted(keys)}")
    return out


def check_callable(value: Any, name: str, what: str = "a callable") -> Callable[..., Any]:
    """``value`` if it is callable; ``what`` says in the message which callable is expected."""
    if not callable(value):
        raise ValueError(f"`{name}` should be {what}. Received {value!r}")
    return value


def check_array(value: Any, name: str, *, ndim: int | None = None, finite: bool = True,
                non_empty: bool = True) -> np.ndarray:
    """``value`` as a float64 array with ``ndim`` dimensions, finite and non-empty unless told otherwise.

    Strings, ragged lists and objects that are not numbers give a message naming ``name`` (numpy's own
    "could not convert string to float" names nothing).
    """
    if value is None or isinstance(value, str | bytes):
        raise ValueError(f"`{name}` should be an array of numbers. Received {value!r}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"`{name}` should be an array of numbers. Received {value!r} ({e})") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"`{name}` should have {ndim} dimension(s). Received shape {arr.shape}")
    if non_empty and arr.size == 0:
        raise ValueError(f"`{name}` should not be empty. Received shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` should be finite. Received {np.count_nonzero(~np.isfinite(arr))} NaN or inf "
                         "entries")
    return arr


@overload
def check_path(value: Any, name: str, *, optional: Literal[False] = False, what: str = "path") -> Path: ...


@overload
def check_path(value: Any, name: str, *, optional: bool, what: str = "path") -> Path | None: ...


def check_path(value: Any, name: str, *, optional: bool = False, what: str = "path") -> Path | None:
    """``value`` as a :class:`~pathlib.Path`: a ``str`` or ``os.PathLike`` that is not empty (``None`` passes
    only with ``optional=True``).

    An empty text is refused: ``Path("")`` is the current folder, where nothing should be written by accident.
    Bytes, numbers and texts holding a NUL character are refused too (pathlib's own errors name no argument).
    ``what`` says in the message what the path is ("folder", "file path", "path stem").

    Example:
        >>> check_path("runs/a", "chunk_dir")
        PosixPath('runs/a')
        >>> check_path("", "chunk_dir", optional=True, what="folder")
        Traceback (most recent call last):
        ...
        ValueError: `chunk_dir` should be None or a folder (a non-empty str or os.PathLike). Received ''
    """
    if value is None and optional:
        return None
    text: Any = value
    if isinstance(value, os.PathLike):
        try:
            text = os.fspath(value)
        except TypeError:
            text = None
    if not isinstance(text, str) or not text.strip() or "\0" in text:
        none = "None or " if optional else ""
        raise ValueError(f"`{name}` should be {none}a {what} (a non-empty str or os.PathLike). Received {value!r}")
    return Path(text)
