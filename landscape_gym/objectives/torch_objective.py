"""An objective written as a differentiable torch function, so that its Hessian comes from autograd.

Holds :class:`TorchObjective`; :mod:`landscape_gym.analysis` differentiates its ``torch_forward`` twice.
torch is imported only when the objective is evaluated.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from landscape_gym.common.threads import torch_threads
from landscape_gym.objectives.base import Objective

__all__ = ["TorchObjective"]


class TorchObjective(Objective):
    """An objective defined by a differentiable torch function ``torch_forward(X: (K, d)) -> (K,)``.

    ``__call__`` runs it in float64 without autograd; :func:`landscape_gym.analysis.hessian` runs it
    with autograd. torch is imported only when the objective is evaluated.
    """

    def torch_forward(self, X: Any) -> Any:  # X: torch.Tensor (K, d) float64 -> (K,)
        raise NotImplementedError

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        import torch

        # One torch thread: on small machines the default thread count made these batches ~13x slower.
        with torch.no_grad(), torch_threads(1):
            out = self.torch_forward(torch.from_numpy(X))
        return out.detach().cpu().numpy().astype(np.float64)
