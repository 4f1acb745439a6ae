"""Deterministic torch: one context for every stage that trains a network."""

from __future__ import annotations

import contextlib

import torch


@contextlib.contextmanager
def torch_session(seed: int, threads: int):
    """Seeded, deterministic, ``threads``-thread torch; the caller's settings restored after."""
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    old_fill = torch.utils.deterministic.fill_uninitialized_memory
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        torch.use_deterministic_algorithms(True)
        # Deterministic mode also fills every new tensor with NaN, in case an op reads memory it
        # never wrote: our code writes before it reads, and at the agents' sizes (one update: ~90
        # allocations of a few hundred floats) the fills cost a tenth of the time.
        torch.utils.deterministic.fill_uninitialized_memory = False
        torch.set_num_threads(max(1, int(threads)))
        try:
            yield
        finally:
            torch.set_num_threads(old_threads)
            torch.use_deterministic_algorithms(old_det)
            torch.utils.deterministic.fill_uninitialized_memory = old_fill
