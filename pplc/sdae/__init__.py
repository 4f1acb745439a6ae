"""Feature extraction, source §3.1.2: a stacked denoising autoencoder to codes of ``code_dim`` elements.

One code is one row's feature vector: ``sdae.code_dim`` elements, 14 by default (the source: 7).

- :mod:`pplc.sdae.estimator` — :class:`SDAE`, the scikit-learn-style estimator
  (torch; eq. 5-8);
- :mod:`pplc.sdae.scoring` — Table 1: eq. 25-28 of the reconstruction beside
  its PCA floor, the focus channels' limits;
- :mod:`pplc.sdae.stage` — the workflow stage (``Params``, ``run``, the files,
  the reconstruction figure).

``from pplc.sdae import SDAE`` imports torch only when ``SDAE`` is used, so the
stage's declaration stays cheap to import.
"""

from __future__ import annotations


def __getattr__(name: str):
    if name in ("SDAE", "encode", "decode"):
        from pplc.sdae import estimator

        return getattr(estimator, name)
    raise AttributeError(f"module 'pplc.sdae' has no attribute {name!r}")


__all__ = ["SDAE", "decode", "encode"]
