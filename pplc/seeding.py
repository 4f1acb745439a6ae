"""Deterministic torch: one context for every stage that trains a network."""

from __future__ import annotations

import contextlib

import torch


@contextlib.contextmanager
def torch_session(seed: int, threads: int):
    """Seeded, deterministic, ``threads``-thread torch; the caller's settings restored after."""
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        torch.use_deterministic_algorithms(True)
        torch.set_num_threads(max(1, int(threads)))
        try:
            yield
        finally:
            torch.set_num_threads(old_threads)
            torch.use_deterministic_algorithms(old_det)
