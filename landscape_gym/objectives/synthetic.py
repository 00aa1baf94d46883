"""The closed-form test functions of §10, as batched differentiable objectives.

Holds:

- :class:`IllConditionedQuadratic` (eqs 10–12): ``f(x) = ||x_{:k}||² + ε ||x_{k:}||²``; Hessian
  ``diag(2, …, 2, 2ε, …, 2ε)``, κ = 1/ε for 0 < k < d (∞ when ε = 0).
- :class:`Rastrigin` (eq 19): ``10 d + Σ [x_i² − 10 cos(2π x_i)]``, global minimum 0 at the origin.
- :class:`Bimodal` (eq 20): ``exp(−½||x − 1||²) + 0.8 exp(−½||x + 1||²)``, to be maximized; dominant mode
  near ``1``, the weaker one near ``−1``.

Each is a :class:`~landscape_gym.objectives.torch_objective.TorchObjective`: evaluating ``K`` points is one
vectorized call, and :func:`landscape_gym.analysis.hessian` differentiates it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from landscape_gym.common.validation import check_choice, check_int, check_number
from landscape_gym.objectives.torch_objective import TorchObjective

__all__ = ["Bimodal", "IllConditionedQuadratic", "Rastrigin"]


def _check_dim(dim: int) -> int:
    return check_int(dim, "dim", low=1)


class IllConditionedQuadratic(TorchObjective):
    """``||x_{:k}||² + ε ||x_{k:}||²`` (§10.1–10.2), minimized at 0.

    >>> import numpy as np
    >>> f = IllConditionedQuadratic(dim=3, k=1, eps=0.01)
    >>> f(np.array([[1.0, 1.0, 1.0]]))
    array([1.02])
    """

    def __init__(self, dim: int, k: int = 1, eps: float = 0.0) -> None:
        dim = _check_dim(dim)
        k = check_int(k, "k", low=0, high=dim)
        eps = check_number(eps, "eps", low=0)
        super().__init__(dim=dim, center=np.zeros(dim), sense="min", name="ill_conditioned_quadratic")
        self.k = int(k)
        self.eps = float(eps)
        self.weights = np.concatenate([np.ones(self.k), np.full(dim - self.k, self.eps)])

    def torch_forward(self, X: Any) -> Any:
        import torch

        return (X**2 * torch.as_tensor(self.weights, dtype=X.dtype)).sum(dim=1)

    def metadata(self) -> dict[str, Any]:
        return {**super().metadata(), "k": self.k, "eps": self.eps}


class Rastrigin(TorchObjective):
    """Rastrigin's function (eq 19), minimized at 0 with value 0.

    >>> import numpy as np
    >>> Rastrigin(dim=2)(np.array([[0.0, 0.0], [1.0, 0.0]]))
    array([0., 1.])
    """

    def __init__(self, dim: int) -> None:
        dim = _check_dim(dim)
        super().__init__(dim=dim, center=np.zeros(dim), sense="min", name="rastrigin")

    def torch_forward(self, X: Any) -> Any:
        return 10.0 * X.shape[1] + (X**2 - 10.0 * (2.0 * np.pi * X).cos()).sum(dim=1)


class Bimodal(TorchObjective):
    """The bimodal function of eq 20, to be maximized; ``center`` is the dominant mode's vector of ones.

    >>> import numpy as np
    >>> f = Bimodal(dim=2)
    >>> round(float(f(np.ones((1, 2)))[0]), 4)
    1.0147
    """

    def __init__(self, dim: int, center_on: str = "mode") -> None:
        dim = _check_dim(dim)
        center_on = check_choice(center_on, "center_on", ("mode", "origin"))
        center = np.ones(dim) if center_on == "mode" else np.zeros(dim)
        super().__init__(dim=dim, center=center, sense="max", name="bimodal", label="value")
        self.center_on = center_on

    def torch_forward(self, X: Any) -> Any:
        return (-0.5 * ((X - 1.0) ** 2).sum(dim=1)).exp() + 0.8 * (-0.5 * ((X + 1.0) ** 2).sum(dim=1)).exp()

    def metadata(self) -> dict[str, Any]:
        return {**super().metadata(), "center_on": self.center_on}
