"""The four commands, one module each, ``landscape_gym.cli.<command>:main``:

- :mod:`~landscape_gym.cli.run`: ``landscape-gym`` (Hydra): train SB3 or CMA-ES on any env and log landscapes,
  or run a study; sweeps with ``-m``. Its config schema is :mod:`~landscape_gym.cli.config` (with
  :mod:`~landscape_gym.cli.algos`, :mod:`~landscape_gym.cli.choices`, :mod:`~landscape_gym.cli.checks`), its env
  :mod:`~landscape_gym.cli.run_env`, its training drivers :mod:`~landscape_gym.cli.train_sb3` and
  :mod:`~landscape_gym.cli.train_cmaes` (sharing :mod:`~landscape_gym.cli.train_common`), its resume
  :mod:`~landscape_gym.cli.resume`, its sweep table :mod:`~landscape_gym.cli.summary`.
- :mod:`~landscape_gym.cli.slice`: ``landscape-gym-slice``, a landscape of a saved checkpoint or snapshot.
- :mod:`~landscape_gym.cli.lines`: ``landscape-gym-lines``, 1D lines through a run's parameters.
- :mod:`~landscape_gym.cli.report`: ``landscape-gym-report``, a run's offline HTML page.

:mod:`~landscape_gym.cli.console` is what all four do about output (one line per error, no traceback).
Nothing below this package imports it: the library works without Hydra.
"""
