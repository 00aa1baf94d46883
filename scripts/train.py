"""The ``landscape-gym`` Hydra app as a script (same arguments): ``python scripts/train.py algo=sac env=hopper``."""

from landscape_gym.cli.run import main

if __name__ == "__main__":
    main()
