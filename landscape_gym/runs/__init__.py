"""A run's files: read back as plain data, shown as a report or an animation, its optimizer path and its lines.

- :mod:`~landscape_gym.runs.data`: :func:`load_run` / :func:`find_runs` (slices, scalars, curves, config).
- :mod:`~landscape_gym.runs.report`: :func:`write_report`, one self-contained offline HTML page of a run or sweep.
- :mod:`~landscape_gym.runs.animation`: a run's slices as one GIF on one colour scale.
- :mod:`~landscape_gym.runs.path_slice`: the slice of an optimizer's path plane, with the path on it.
- :mod:`~landscape_gym.runs.line_files`: a 1D line and its cliffs saved as ``.npz``/``.json``/``.png``.
"""

from landscape_gym.runs.animation import animate_run, write_animation
from landscape_gym.runs.data import RunData, find_runs, load_run
from landscape_gym.runs.path_slice import load_path, slice_path
from landscape_gym.runs.report import write_report

__all__ = ["RunData", "animate_run", "find_runs", "load_path", "load_run", "slice_path", "write_animation",
           "write_report"]
