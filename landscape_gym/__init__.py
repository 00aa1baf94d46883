"""landscape-gym: see why movement-control optimization is hard.

Random 2D slices of optimization objectives (Li et al. 2018) as applied to movement control by
Hämäläinen, Toikka, Babadi and Liu, "Visualizing Movement Control Optimization Landscapes".
Importing the package registers its Gymnasium envs; SB3, torch, mujoco, cma and tensorboard are
imported only where they are used.
"""

from landscape_gym import envs  # noqa: F401  (registers landscape_gym/InvertedPendulum-v0)

__version__ = "0.1.0"
