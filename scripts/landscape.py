"""A high-resolution landscape of a saved checkpoint (same arguments as ``landscape-gym-slice``):

    python scripts/landscape.py outputs/runs/<date>/<run>/model.zip --resolution 101 --episodes 10 --blur 1
"""

from landscape_gym.cli.slice import main

if __name__ == "__main__":
    main()
