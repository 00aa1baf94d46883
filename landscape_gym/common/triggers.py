"""When a slice is due: one cadence rule, counted in steps, shared by every training loop.

Holds:

- :class:`EveryN`: due each time the step count reaches or crosses a multiple of ``n`` (Stable-Baselines3's
  ``EveryNTimesteps`` rule: it counts steps, not calls, so a vectorized env that advances 4 steps a call or a
  CMA-ES generation of many episodes still fires once per multiple crossed); ``first=True`` also fires at the
  first call, whatever its step. Plain data: two ints and a flag, no callbacks inside.

The SB3 callback counts timesteps, the CMA-ES hook counts generations (``EveryN(k, first=True)``: generation 1,
then every multiple of ``k``), and the app's CMA-ES run counts simulated steps the same way.

Example:
    >>> t = EveryN(100)
    >>> [s for s in (40, 80, 120, 160, 200, 240, 480) if t.due(s)]  # 120 crosses 100, 200 reaches 200
    [120, 200, 480]
    >>> t = EveryN(5, first=True)
    >>> [g for g in range(1, 12) if t.due(g)]
    [1, 5, 10]
"""

from __future__ import annotations

from dataclasses import dataclass

from landscape_gym.common.validation import check_int

__all__ = ["EveryN"]


@dataclass
class EveryN:
    """Due at the first step that reaches or passes each multiple of ``n`` (several crossed at once: once).

    ``first=True`` makes the first call due too (a slice at the start of a run). ``next_at`` is the step from
    which the trigger is due again; it moves to the multiple after the step of every firing.
    """

    n: int
    """Cadence, in steps (> 0)."""
    first: bool = False
    """Also due at the first call, whatever its step."""
    next_at: int | None = None
    """The step from which :meth:`due` is true again (default: 0 with ``first``, else ``n``)."""

    def __post_init__(self) -> None:
        # A cadence of 0 steps would fire at every call and never move `next_at`.
        self.n = check_int(self.n, "n", low=1)
        self.first = bool(self.first)
        if self.next_at is None:
            self.next_at = 0 if self.first else self.n
        else:
            self.next_at = check_int(self.next_at, "next_at", low=0)

    def due(self, step: int) -> bool:
        """Whether ``step`` reaches ``next_at``; if so, ``next_at`` moves to the multiple of ``n`` after ``step``."""
        step = int(step)
        if self.next_at is None:  # __post_init__ sets it
            raise ValueError("`next_at` should be an int >= 0. Received None")
        if step < self.next_at:
            return False
        self.next_at = self._after(step)
        return True

    def resume(self, step: int) -> None:
        """Count from ``step`` on (training resumed there): due again at the next multiple of ``n`` after it.

        Example:
            >>> t = EveryN(64)
            >>> t.resume(100)
            >>> t.next_at, t.due(127), t.due(128)
            (128, False, True)
        """
        self.next_at = self._after(int(step))

    def _after(self, step: int) -> int:
        return (step // self.n + 1) * self.n
