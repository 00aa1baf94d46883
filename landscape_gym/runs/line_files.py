"""A 1D line saved as files, with its cliffs: the one writer of ``landscape-gym-lines`` and of a run's path line.

Holds:

- :func:`with_cliffs`: the cliffs of a :class:`~landscape_gym.analysis.lines.Line`
  (:func:`~landscape_gym.analysis.lines.find_cliffs`) and the line with them, and the criteria they were found by,
  recorded in its ``metadata``.
- :func:`save_line`: ``<stem>.npz`` (the arrays), ``<stem>.json`` (:meth:`Line.to_dict
  <landscape_gym.analysis.lines.Line.to_dict>`, read back by ``Line.from_dict``) and ``<stem>.png`` (the figure with the
  cliffs marked), each written atomically.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from landscape_gym.analysis.lines import Cliff, Line, find_cliffs
from landscape_gym.common.atomic_files import atomic_write_bytes, atomic_write_npz

__all__ = ["save_line", "with_cliffs"]


def with_cliffs(line: Line, **criteria: Any) -> tuple[Line, list[Cliff]]:
    """The line with its cliffs and the ``criteria`` (:func:`~landscape_gym.analysis.lines.find_cliffs`' keyword
    arguments) in ``metadata["cliffs"]`` and ``metadata["cliff_criteria"]``, and the cliffs themselves.

    >>> import numpy as np
    >>> line = Line(t=np.arange(4.0), values=np.array([9.0, 9, 1, 1]), origin=np.zeros(1), direction=np.ones(1),
    ...             sense="max")
    >>> marked, cliffs = with_cliffs(line)
    >>> len(cliffs), marked.metadata["cliffs"][0]["drop"]
    (1, 8.0)
    """
    cliffs = find_cliffs(line, **criteria)
    record = [{"t": c.t, "t_before": c.t_before, "t_after": c.t_after, "value_before": c.value_before,
               "value_after": c.value_after, "drop": c.drop, "ratio": c.ratio, "baseline": c.baseline}
              for c in cliffs]
    return replace(line, metadata={**line.metadata, "cliffs": record, "cliff_criteria": dict(criteria)}), cliffs


def save_line(line: Line, cliffs: list[Cliff], stem: str | Path, title: str | None) -> dict[str, Path]:
    """Write ``<stem>.npz``, ``<stem>.json`` and ``<stem>.png`` (each atomically); returns their paths by suffix."""
    from landscape_gym.plotting import SAVE_DPI, save_figure
    from landscape_gym.plotting.lines import line_figure

    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    files = {kind: stem.with_name(f"{stem.name}.{kind}") for kind in ("npz", "json", "png")}
    text = json.dumps(line.to_dict(), indent=1).encode()  # encoded first: metadata that is not JSON writes nothing
    arrays = {"t": line.t, "values": line.values, "origin": line.origin, "direction": line.direction}
    atomic_write_npz(files["npz"], **arrays, **({} if line.end is None else {"end": line.end}))
    atomic_write_bytes(files["json"], text)
    fig = line_figure(line, cliffs, title=title)
    save_figure(fig, files["png"], dpi=SAVE_DPI)
    fig.clear()
    return files
