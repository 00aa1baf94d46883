"""Slices that were skipped, late or failed: counted, warned about once per reason, written to TensorBoard.

Holds:

- :class:`SliceFaults`: the account of one run's slices that did not go as planned. :meth:`~SliceFaults.skip`
  counts a skipped slice (``landscape/skipped``: the count so far), :meth:`~SliceFaults.late` one that training
  waited for, :meth:`~SliceFaults.error` a slice that raised (``landscape/errors``, and the error as a
  ``landscape/error`` text). Each reason is warned about once (:class:`LandscapeWarning`); ``verbose`` prints
  every occurrence. The SB3 callback and the CMA-ES hook share it, so their runs report the same way.
- :data:`ON_ERROR`: what an error in a slice does: ``"warn"`` (count it, log it, go on) or ``"raise"``.
- :data:`SKIP_REASONS`: why a slice can be skipped or late.
- :class:`LandscapeWarning`: the warning category (filter it with ``warnings.filterwarnings``).
- :class:`SliceError`: an error of a slice raised again in the training thread (``on_error="raise"``).
- :func:`write_run_animation`: a run's animation at its end
  (:func:`landscape_gym.runs.animation.animate_run`), an error in it a warning, never one of training.

A slice that fails is also a skipped slice (reason ``"error"``): ``landscape/skipped`` counts every slice that
was due and has no landscape, ``landscape/errors`` the ones of them that failed.
"""

from __future__ import annotations

import os
import traceback
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from landscape_gym.common.validation import check_choice

__all__ = ["ON_ERROR", "SKIP_REASONS", "LandscapeWarning", "SliceError", "SliceFaults", "write_run_animation"]

ON_ERROR: tuple[str, ...] = ("warn", "raise")
"""``"warn"``: a failing slice is counted, logged and training goes on; ``"raise"``: the error propagates."""

SKIP_REASONS: dict[str, str] = {
    "duplicate": "the policy (parameters and normalization statistics) is unchanged since the last slice",
    "full queue": "the landscape worker was still busy with earlier slices (`max_backlog`, `on_full='skip'`)",
    "overhead": "landscapes would take more than `max_overhead` of the training time",
    "error": "the slice raised an error",
    "timeout": "the landscape worker had not finished it when `finish_timeout` ran out",
    "waited": "training waited for the landscape worker (a full queue with `on_full='wait'`)",
    "path": "the optimizer's path cannot be drawn on that plane (too few snapshots, or a path that does not move "
            "in two directions)",
}
"""Why a slice is skipped (or, ``"waited"``, late), with the sentence its warning gives."""


class LandscapeWarning(UserWarning):
    """A landscape slice was skipped, late or failed (training went on)."""


class SliceError(RuntimeError):
    """A slice failed in the landscape worker; the message holds the worker's traceback."""


class SliceFaults:
    """Counts of skipped, late and failed slices, one warning per reason, and their TensorBoard entries.

    Args:
        owner: the name the messages start with (``"LandscapeCallback"``).
        on_error: one of :data:`ON_ERROR`.
        verbose: 1 prints every skipped, late or failed slice (the warnings come once per reason).
        writer: a zero-argument callable giving the
            :class:`~landscape_gym.callbacks.tensorboard.LandscapeTensorBoardWriter` to write to (or None), called
            only when there is something to write.

    Example:
        >>> import warnings
        >>> faults = SliceFaults("demo")
        >>> with warnings.catch_warnings(record=True) as caught:
        ...     warnings.simplefilter("always")
        ...     faults.skip(100, "duplicate")
        ...     faults.skip(200, "duplicate")
        ...     faults.error(300, ValueError("boom"))
        >>> faults.skipped, faults.errors, faults.by_reason, len(caught)
        (3, 1, {'duplicate': 2, 'error': 1}, 2)
    """

    def __init__(self, owner: str, *, on_error: str = "warn", verbose: int = 0,
                 writer: Callable[[], Any] | None = None) -> None:
        self.owner = str(owner)
        self.on_error = check_choice(on_error, "on_error", ON_ERROR)
        self.verbose = int(verbose)
        self._writer = writer
        self.skipped = 0
        """Slices that were due and got no landscape (every reason, errors included)."""
        self.errors = 0
        """Slices that raised."""
        self.by_reason: dict[str, int] = {}
        """Skipped (and ``"waited"``: late) slices by reason."""
        self.messages: list[tuple[int, str]] = []
        """(step, message) of every failed slice."""
        self._warned: set[str] = set()
        self._raised: BaseException | None = None  # what on_error="raise" raised: passed on, not counted twice

    def _say(self, reason: str, text: str) -> None:
        if reason not in self._warned:
            self._warned.add(reason)
            warnings.warn(f"{self.owner}: {text} (warned once per reason; verbose=1 prints each)",
                          LandscapeWarning, stacklevel=4)
        elif self.verbose:
            print(f"{self.owner}: {text}")

    def _write(self, step: int, scalars: dict[str, float], text: str | None = None) -> None:
        writer = self._writer() if self._writer is not None else None
        if writer is None:
            return
        for name, value in scalars.items():
            writer.scalar(name, value, step)
        if text is not None:
            writer.text("error", text, step)
        writer.flush()

    def skip(self, step: int, reason: str, detail: str = "") -> None:
        """Count the slice due at ``step`` as skipped for ``reason`` (a key of :data:`SKIP_REASONS`)."""
        reason = check_choice(reason, "reason", tuple(SKIP_REASONS))
        self.skipped += 1
        self.by_reason[reason] = self.by_reason.get(reason, 0) + 1
        self._say(reason, f"slice at step {step} skipped: {SKIP_REASONS[reason]}{'; ' + detail if detail else ''}")
        self._write(step, {"skipped": float(self.skipped)})

    def late(self, step: int, seconds: float) -> None:
        """Training waited ``seconds`` for the worker before it could queue the slice at ``step``."""
        self.by_reason["waited"] = self.by_reason.get("waited", 0) + 1
        self._say("waited", f"slice at step {step} is late: {SKIP_REASONS['waited']} for {seconds:.2f} s")

    def error(self, step: int, error: BaseException | str) -> None:
        """Count and log a slice that raised ``error`` (an exception, or the text of one from the worker).

        With ``on_error="raise"`` the error propagates: the exception itself, or a :class:`SliceError` with the
        worker's text. The exception this raised, handed in again by an outer handler, is raised on uncounted.
        """
        if error is self._raised:
            raise error
        text = error if isinstance(error, str) else "".join(
            traceback.format_exception(type(error), error, error.__traceback__))
        headline = text.strip().splitlines()[-1] if text.strip() else type(error).__name__
        self.errors += 1
        self.skipped += 1
        self.by_reason["error"] = self.by_reason.get("error", 0) + 1
        self.messages.append((int(step), text))
        if self.on_error == "raise":
            self._raised = error if isinstance(error, BaseException) else SliceError(
                f"{self.owner}: the slice at step {step} failed:\n{text}")
            raise self._raised
        self._say("error", f"the slice at step {step} failed and was skipped, training goes on: {headline}")
        self._write(step, {"skipped": float(self.skipped), "errors": float(self.errors)},
                    text=f"slice at step {step} failed:\n\n```\n{text}\n```")


def write_run_animation(owner: str, folder: str | os.PathLike) -> Path | None:
    """The animation of the slices in ``folder`` (``<folder>/landscapes.gif``); its path, or None.

    Called once at the end of a run by the SB3 callback and the CMA-ES hook. Whatever goes wrong (an unreadable
    slice, a missing encoder) is a :class:`LandscapeWarning` and None: the run's results are all there already.
    """
    try:
        from landscape_gym.runs.animation import animate_run

        return animate_run(folder)
    except Exception as err:
        warnings.warn(f"{owner}: the animation of the slices in {folder} was not written: {type(err).__name__}: "
                      f"{err}", LandscapeWarning, stacklevel=3)
        return None
