"""Figures without global state: no pyplot, no backend switch, nothing left open.

Every stage draws on a :class:`matplotlib.figure.Figure` made here and saves
it with :func:`pplc.io.save_figure`; the figure belongs to no GUI and is freed
with its last reference, so stages work the same on a headless machine and
inside a notebook that uses another backend.
"""

from __future__ import annotations


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, constrained_layout: bool = False, **kwargs):
    """``(figure, axes)`` like ``pyplot.subplots``, on a figure pyplot does not manage."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained" if constrained_layout else None)
    return fig, fig.subplots(nrows, ncols, **kwargs)
