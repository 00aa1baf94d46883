"""Names of version 0.1 that moved or were renamed, kept working for one minor version with a warning.

- :data:`MOVED_MODULES`: the 0.1 module paths (``landscape_gym.landscape``, ``landscape_gym.app``, ...) and where
  each module lives now. :class:`MovedModuleFinder` (installed by ``import landscape_gym``) makes an old path
  import the new module itself, so ``from landscape_gym.landscape import evaluate``, pickles and Hydra
  ``_target_`` strings that name an old path keep working, with one ``DeprecationWarning`` per path naming the new
  one.
- :func:`renamed_keywords`: a decorator that accepts a function's 0.1 keyword names, warning once per name;
  :func:`renamed_attributes`: a module ``__getattr__`` that keeps a renamed class or function's old name.

Both go in 0.3 (CHANGELOG.md lists every move and rename). :func:`warn_deprecated` is the one warning of every
deprecated name of the package, each kept for one minor version after the one that deprecated it (:func:`removed_in`:
the 0.1 names go in 0.3, those of 0.3 in 0.4). The warning points
at the caller's line, so Python's default filters show it in scripts and pytest shows it in tests.
"""

from __future__ import annotations

import functools
import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from types import FrameType, ModuleType
from typing import Any, TypeVar

__all__ = ["MOVED_MODULES", "MovedModuleFinder", "install", "removed_in", "renamed_attributes", "renamed_keywords",
           "warn_deprecated"]


_MOVES: dict[str, str] = {
    "validation": "common.validation",
    "threads": "common.threads",
    "atomic_files": "common.atomic_files",
    "third_party": "common.third_party",
    "triggers": "common.triggers",
    "env_factory": "envs.factory",
    "env_specs": "envs.specs",
    "splines": "objectives.splines",
    "diagnostics": "objectives.diagnostics",
    "directions": "grid.planes",
    "landscape": "grid.landscape",
    "chunk_store": "grid.chunk_store",
    "execution": "grid.execution",
    "slicing": "grid.slicing",
    "curvature": "analysis.curvature",
    "health": "analysis.health",
    "lines": "analysis.lines",
    "optimizer_path": "analysis.optimizer_path",
    "color_scale": "plotting.color_scale",
    "run_data": "runs.data",
    "animation": "runs.animation",
    "report": "runs.report",
    "line_files": "runs.line_files",
    "path_slice": "runs.path_slice",
    "app": "cli.run",
    "app_algos": "cli.algos",
    "app_checks": "cli.checks",
    "app_choices": "cli.choices",
    "app_console": "cli.console",
    "app_resume": "cli.resume",
    "app_summary": "cli.summary",
    "config": "cli.config",
    "run_env": "cli.run_env",
    "train_common": "cli.train_common",
    "train_sb3": "cli.train_sb3",
    "train_cmaes": "cli.train_cmaes",
    "offline": "cli.slice",
    "lines_cli": "cli.lines",
}
MOVED_MODULES: dict[str, str] = {f"landscape_gym.{old}": f"landscape_gym.{new}" for old, new in _MOVES.items()}
"""Old module path -> new module path (0.1 -> 0.2)."""

_WARNED: set[str] = set()
_F = TypeVar("_F", bound=Callable[..., Any])


def _import_system(filename: str) -> bool:
    """A frame of the import system, which ``warnings.warn`` leaves out when it counts ``stacklevel``."""
    return "importlib" in filename and "_bootstrap" in filename


def _caller_stacklevel(skip_files: Sequence[str] = ()) -> int:
    """The ``stacklevel`` of the user's line: the first frame outside this module, the import system, the package's
    ``__getattr__`` (``landscape_gym.directions``), ``importlib.import_module`` and the files of ``skip_files``."""
    package_init = os.path.join(os.path.dirname(os.path.dirname(__file__)), "__init__.py")
    passed = {__file__, package_init, importlib.__file__, *skip_files}
    frame: FrameType | None = sys._getframe(1)
    level = 1
    while frame is not None and (frame.f_code.co_filename in passed or _import_system(frame.f_code.co_filename)):
        frame = frame.f_back
        if frame is not None and not _import_system(frame.f_code.co_filename):
            level += 1
    return level


def removed_in(since: str) -> str:
    """The version a name deprecated in ``since`` goes in: the next minor version (one minor version of grace).

    >>> removed_in("0.2"), removed_in("0.3"), removed_in("1.4")
    ('0.3', '0.4', '1.5')
    """
    major, minor = (int(part) for part in since.split(".")[:2])
    return f"{major}.{minor + 1}"


def warn_deprecated(old: str, new: str, *, since: str = "0.2", skip_files: Sequence[str] = ()) -> None:
    """One ``DeprecationWarning`` per ``old`` per process: ``old`` is deprecated since ``since``, goes in the next
    minor version (:func:`removed_in`), use ``new``.

    ``skip_files``: the source files of the deprecated name itself (a deprecated function's module, a module's
    ``__getattr__``), whose frames the warning passes over so that it points at the user's line.
    """
    if old in _WARNED:
        return
    _WARNED.add(old)
    warnings.warn(f"{old} is deprecated since landscape-gym {since} and goes in {removed_in(since)}: use {new}",
                  DeprecationWarning, stacklevel=_caller_stacklevel(skip_files))


def renamed_attributes(module: str, renames: dict[str, tuple[Any, str]], *, since: str) -> Callable[[str], Any]:
    """A module's ``__getattr__`` that keeps the names of ``renames`` (old name -> (the object, its new spelling))
    working, warning once per old name (:func:`warn_deprecated`) with ``module`` and the new spelling.

    Example (``landscape_gym.grid``)::

        __getattr__ = renamed_attributes("landscape_gym.grid", {"SliceResult": (Slice, "landscape_gym.grid.Slice")},
                                         since="0.3")
    """
    def __getattr__(name: str) -> Any:
        if name not in renames:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        value, new = renames[name]
        warn_deprecated(f"{module}.{name}", new, since=since)
        return value

    return __getattr__


class _AliasLoader(importlib.abc.Loader):
    """Loads an old module path as the module at its new path (the same module object)."""

    def __init__(self, new: str) -> None:
        self.new = new
        self._module: ModuleType | None = None

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        self._module = importlib.import_module(self.new)
        self._spec = self._module.__spec__
        return self._module

    def exec_module(self, module: ModuleType) -> None:
        module.__spec__ = self._spec  # the import system set the alias's spec on the shared module: undo it

    # What runpy asks a loader for: `python -m landscape_gym.lines_cli` runs the new module's code as __main__.
    def get_code(self, fullname: str) -> Any:
        spec = importlib.util.find_spec(self.new)
        return None if spec is None or spec.loader is None else spec.loader.get_code(self.new)  # type: ignore[attr-defined]

    def is_package(self, fullname: str) -> bool:
        spec = importlib.util.find_spec(self.new)
        return spec is not None and spec.submodule_search_locations is not None


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """A ``sys.meta_path`` finder for the paths of :data:`MOVED_MODULES` (and nothing else)."""

    def find_spec(self, fullname: str, path: Sequence[str] | None = None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        new = MOVED_MODULES.get(fullname)
        if new is None:
            return None
        warn_deprecated(f"the module path {fullname}", new)
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new))


def install() -> None:
    """Put one :class:`MovedModuleFinder` at the end of ``sys.meta_path`` (again: no second one)."""
    if not any(isinstance(finder, MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.append(MovedModuleFinder())


def renamed_keywords(**renames: str) -> Callable[[_F], _F]:
    """Accept the old keyword names ``old=new`` of the decorated function, warning once per name.

    Giving both the old and the new name is a ``TypeError`` naming both.

    >>> @renamed_keywords(kind="reward_mode")
    ... def f(reward_mode="cost"):
    ...     return reward_mode
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     f(kind="reward")
    'reward'
    """
    def decorate(func: _F) -> _F:
        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            for old, new in renames.items():
                if old in kwargs:
                    name = func.__qualname__.removesuffix(".__init__")
                    if new in kwargs:
                        raise TypeError(f"{name}() got `{old}` (the deprecated name of `{new}`) and `{new}`: "
                                        f"give `{new}` only")
                    warn_deprecated(f"`{old}=` of {name}()", f"`{new}=`")
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)

        return wrapper  # type: ignore[return-value]

    return decorate
