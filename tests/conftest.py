"""Shared test set-up: every test runs torch on one thread.

torch's default thread count made PPO training 8x slower on the project's 2-core machines (the threads
contend for the cores with each other and with the other process of a test that spawns one).
"""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _one_torch_thread():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
