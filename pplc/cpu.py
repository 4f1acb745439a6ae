"""One x86 instruction set for the numerical libraries, so that a seed trains the same agents on any CPU.

PyTorch's ATen kernels, MKL's matrix products, oneDNN's convolutions and
numpy's SIMD loops each pick their code by the processor they run on (AVX2,
AVX-512, a vendor's own path), and each path rounds in its own way. A training
run turns a difference of one unit in the last place into another policy, so
one commit, config and seed gave other agents on two x86 machines while every
file upstream of the agents agreed.

``PPLC_CPU=avx2`` pins them all to AVX2 before numpy or torch load
(:func:`pin`, called by ``python -m pplc`` and so by every workflow job):

- ``ATEN_CPU_CAPABILITY=avx2``: PyTorch's vectorised kernels;
- ``MKL_CBWR=AVX2,STRICT``: MKL's conditional numerical reproducibility, its
  AVX2 path whatever the processor and the memory alignment;
- ``ONEDNN_MAX_CPU_ISA=AVX2``: oneDNN's kernels (the CNN's convolutions);
- ``NPY_DISABLE_CPU_FEATURES``: numpy's AVX-512 loops.

The pin wins over a value set otherwise (a cluster module's ``MKL_CBWR=AUTO``
would undo it unseen), so ``PPLC_CPU=avx2`` means the same code paths
whatever the environment; for other settings, leave ``PPLC_CPU`` at
``native`` and set the variables yourself. The default (``PPLC_CPU`` unset or
``native``) leaves the libraries free. Measured on this project's AMD EPYC
(AVX2, no AVX-512): pinning costs no time, but MKL's own path there is not its
AVX2 path, so a pinned run trains other agents than an unpinned one on the
same machine (docs/performance.md, "Determinism").
"""

from __future__ import annotations

import os
import sys

#: The variables that pin each library to AVX2.
AVX2 = {
    "ATEN_CPU_CAPABILITY": "avx2",
    "MKL_CBWR": "AVX2,STRICT",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
    "NPY_DISABLE_CPU_FEATURES": "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX "
    "AVX512_CNL AVX512_ICL AVX512_SPR",
}
CHOICES = {"native": {}, "avx2": AVX2}


def pin(choice: str | None = None, environ=os.environ) -> dict[str, str]:
    """Set the variables of ``choice`` (default: ``$PPLC_CPU``, else ``native``), over any other value.

    Returns what it changed. Raises ``ValueError`` for an unknown choice, and
    ``RuntimeError`` when it would change ``os.environ`` after numpy or torch
    loaded (the libraries read the variables once, when they load)."""
    choice = (environ.get("PPLC_CPU") or "native") if choice is None else choice
    if choice not in CHOICES:
        raise ValueError(f"PPLC_CPU={choice!r} is not one of {', '.join(CHOICES)}")
    todo = {k: v for k, v in CHOICES[choice].items() if environ.get(k) != v}
    if todo and environ is os.environ:  # another mapping (a child's environment) can be pinned at any time
        loaded = [m for m in ("numpy", "torch") if m in sys.modules]
        if loaded:
            raise RuntimeError(f"pin the CPU before {' and '.join(loaded)} load: they read it once")
    environ.update(todo)
    return todo
