"""Small modules the whole package shares; none imports another part of the package.

- :mod:`~landscape_gym.common.validation`: argument checks with one message form (the argument, what is allowed).
- :mod:`~landscape_gym.common.threads`: one thread per process for torch and BLAS, isolated random streams.
- :mod:`~landscape_gym.common.atomic_files`: files written whole or not at all.
- :mod:`~landscape_gym.common.triggers`: :class:`~landscape_gym.common.triggers.EveryN`, the one cadence rule of every
  training loop.
- :mod:`~landscape_gym.common.third_party`: MuJoCo's C warnings, filtered at the entry points.
- :mod:`~landscape_gym.common.deprecation`: the module paths and keywords of version 0.1, kept as deprecated
  aliases until 0.3.

Import from the modules themselves; this package re-exports nothing, so that importing one of them loads no other.
"""
