"""Hydra configs of the ``landscape-gym`` command, installed as ``landscape_gym.conf`` (``pkg://landscape_gym.conf``)."""
