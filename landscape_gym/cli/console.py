"""What the two commands (``landscape-gym``, ``landscape-gym-slice``) do at their entry points about output.

Holds:

- :func:`quiet_third_party_noise`, :class:`MujocoWarning`, :data:`SETTOTALMASS`: the third-party warning filter,
  from :mod:`landscape_gym.common.third_party` (the worker process of the SB3 callback calls it too), re-exported.
- :func:`fail`: the one-line error of a command (``landscape-gym: error: `seed` should be ...``), exit code 1; with
  ``HYDRA_FULL_ERROR=1`` the exception is raised instead, traceback and all.
- :func:`refused_by_file_system`, :func:`file_system_message`: an ``OSError`` of a full disk, a read-only file
  system or a missing permission (the user's to fix, not a bug: one line naming the path, exit code 1), and its
  message with the path it was writing.
- :class:`OneLineParser`: the ``argparse`` parser of the other commands; a bad option is one line naming it and exit
  code 1 too (argparse's own: the usage and exit code 2).
- :func:`one_line_compose_errors`, :func:`composed`: Hydra's own errors (a misspelt key, ``seed=1.5``: several
  lines, ``hydra/_internal/utils.py::run_and_report``) as one line too. While Hydra composes, what goes to stderr
  is held; :func:`composed` (called when the task or a Hydra callback starts) lets it through; a composition that
  fails exits with the held lines joined into one.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import io
import os
import re
import sys
from collections.abc import Iterator
from typing import NoReturn

from landscape_gym.common.third_party import SETTOTALMASS, MujocoWarning, quiet_third_party_noise

__all__ = ["SETTOTALMASS", "MujocoWarning", "OneLineParser", "composed", "fail", "file_system_message",
           "one_line_compose_errors", "quiet_third_party_noise", "refused_by_file_system"]


def fail(command: str, error: BaseException, message: str | None = None) -> NoReturn:
    """Print ``error`` (or ``message`` about it) as one line (``<command>: error: <message>``) and exit with code 1.

    With ``HYDRA_FULL_ERROR=1`` in the environment (Hydra's switch, used by every command) it is raised instead.
    """
    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        raise error
    message = " ".join(str(error if message is None else message).split()) or type(error).__name__
    print(f"{command}: error: {message}", file=sys.stderr)
    raise SystemExit(1)


FILE_SYSTEM_ERRNOS: frozenset[int] = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EMFILE, errno.ENFILE, errno.EEXIST,
     errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG})
"""The ``errno`` of a write the file system refused: full (``ENOSPC``, ``EDQUOT``), read-only (``EROFS``), no
permission (``EACCES``, ``EPERM``), too many open files, or a path that cannot be one (a file where a folder should
be: ``EEXIST``, ``ENOTDIR``; a folder where a file should be: ``EISDIR``; too long). Any other ``OSError`` may be a
bug and keeps its traceback."""


def refused_by_file_system(error: BaseException) -> bool:
    """Whether ``error`` is an ``OSError`` whose ``errno`` is one of :data:`FILE_SYSTEM_ERRNOS`."""
    return isinstance(error, OSError) and error.errno in FILE_SYSTEM_ERRNOS


def file_system_message(error: OSError, folder: str | os.PathLike | None = None) -> str:
    """``error`` as one sentence that names a path: its own ``filename``, else ``folder`` (what was being written).

    >>> file_system_message(OSError(errno.ENOSPC, "No space left on device"), "/runs/a")
    'No space left on device (errno 28, ENOSPC) while writing into /runs/a'
    >>> file_system_message(PermissionError(errno.EACCES, "Permission denied", "/runs/a/tb"))
    "[Errno 13] Permission denied: '/runs/a/tb'"
    """
    text = " ".join(str(error).split())
    if error.filename is not None or (folder is not None and os.fspath(folder) in text):
        return text
    code = errno.errorcode.get(error.errno, "") if isinstance(error.errno, int) else ""
    why = error.strerror or text or type(error).__name__
    if error.errno is not None and str(error.errno) not in why:
        why += f" (errno {error.errno}{', ' + code if code else ''})"
    return f"{why} while writing into {folder}" if folder is not None else why


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line, ``<prog>: error: <message> (--help lists the options)``, and
    exit code 1, as every error of the commands (argparse prints the usage first and exits with 2); ``--help`` is
    unchanged."""

    def error(self, message: str) -> NoReturn:
        required = "the following arguments are required: "
        if message.startswith(required):  # parse_intermixed_args lists an optional `nargs="*"` positional too
            optional = {a.dest for a in self._actions if a.nargs in ("*", "?")}
            names = [n for n in message[len(required):].split(", ") if n not in optional]
            message = required + ", ".join(names or message[len(required):].split(", "))
        unknown = "unrecognized arguments: "
        if message.startswith(unknown):  # a misspelt option: the closest ones
            import difflib

            options = [o for a in self._actions for o in a.option_strings if o.startswith("--")]
            close = [m for given in message[len(unknown):].split() if given.startswith("-")
                     for m in difflib.get_close_matches(given.split("=")[0], options, n=1)]
            if close:
                message += f" (did you mean {' or '.join(dict.fromkeys(close))}?)"
        print(f"{self.prog}: error: {' '.join(message.split())} (--help lists the options)", file=sys.stderr)
        raise SystemExit(1)


class _Held(io.TextIOBase):
    """``sys.stderr`` while Hydra composes: the text is kept until :func:`composed` or the end."""

    def __init__(self, real: object) -> None:
        self.real, self.parts = real, []

    def write(self, text: str) -> int:
        self.parts.append(text)
        return len(text)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return bool(getattr(self.real, "isatty", lambda: False)())


def composed() -> None:
    """Hydra has composed the config: stderr is the real one again, with what was held written to it."""
    held = sys.stderr
    if isinstance(held, _Held):
        sys.stderr = held.real
        sys.stderr.write("".join(held.parts))


# The last line of a traceback of an OSError about a path (Hydra making `hydra.run.dir` inside a file, ...).
_PATH_ERROR = re.compile(r"(PermissionError|FileNotFoundError|FileExistsError|NotADirectoryError|IsADirectoryError|"
                         r"OSError): \[Errno \d+\] .*")
_NOISE = ("Set the environment variable HYDRA_FULL_ERROR=1", "object_type=", "reference_type=")


@contextlib.contextmanager
def one_line_compose_errors(command: str) -> Iterator[None]:
    """Around ``hydra.main``: a composition error exits with one line (``HYDRA_FULL_ERROR=1``: as Hydra prints it)."""
    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        yield
        return
    held = _Held(sys.stderr)
    sys.stderr = held
    try:
        yield
    except SystemExit as e:
        if sys.stderr is held and e.code not in (0, None):
            sys.stderr = held.real
            raw = "".join(held.parts)
            lines = [ln.strip() for ln in raw.split("Config search path:")[0].splitlines()]
            lines = [ln for ln in lines if ln and not ln.startswith(_NOISE)]
            if "Traceback (most recent call last):" in raw:  # Hydra's own step failed (making the run folder, ...)
                last = lines[-1] if lines else ""
                if not _PATH_ERROR.match(last):  # not a path the file system refused: a bug, its traceback as is
                    sys.stderr.write(raw)
                    raise
                lines = [last]
            text = "; ".join(ln.rstrip(".") for ln in lines).replace(":; ", ": ")
            print(f"{command}: error: {text} (HYDRA_FULL_ERROR=1 shows the traceback)", file=sys.stderr)
        raise
    finally:
        composed()


@contextlib.contextmanager
def one_line_errors(command: str, out: str | os.PathLike | None) -> Iterator[None]:
    """The offline commands' errors as one line and exit code 1 (:func:`fail`): a bad argument or a missing file,
    and a write the file system refuses (named by its path under ``out``); any other ``OSError`` is a bug and keeps
    its traceback."""
    try:
        yield
    except (ValueError, TypeError, FileNotFoundError) as e:
        fail(command, e)
    except OSError as e:
        if not refused_by_file_system(e):
            raise
        fail(command, e, message=file_system_message(e, out))
