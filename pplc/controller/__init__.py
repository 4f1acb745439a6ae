"""The deployable controllers: what acts on a dredger's raw monitoring rows, one per second.

- :class:`Controller` (``policy.py``): a trained policy (``agents/{algo}/seed{s}/policy.pt``)
  with everything it needs to act on raw rows; ``Controller.load(results, algo, seed)``.
- :class:`PIController` (``pi.py``): the classic baseline, a SIMC-tuned PI loop on the
  concentration with overriding limits; ``fit`` / ``save`` / ``load``.
- :class:`RowGuard` (``guard.py``): ingest's online repairs and the checks on raw rows,
  shared by both, through :class:`GuardedController` (``base.py``) and the
  :class:`Actuator` (``actuator.py``: the training's ActionMap, hold and slow-down).
- ``advise.py``: ``python -m pplc advise LOGS --results DIR``.

Only evaluation-side code (the evaluation, the report, the CLI) uses this
package; the names below load lazily, so importing it loads neither torch nor pandas.
"""

from pplc.lazy import exports

__getattr__ = exports(
    __name__,
    {
        "Controller": "policy",
        "PIController": "pi",
        "RowGuard": "guard",
        "CleaningParams": "guard",
        "Verdict": "guard",
        "GuardedController": "base",
        "Actuator": "actuator",
        "FOPDT": "fopdt",
        "identify_fopdt": "fopdt",
    },
)

__all__ = [
    "Actuator",
    "CleaningParams",
    "Controller",
    "FOPDT",
    "GuardedController",
    "PIController",
    "RowGuard",
    "Verdict",
    "identify_fopdt",
]
