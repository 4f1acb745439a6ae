"""One numba cache stamp for the whole compiled plant.

Numba keys the on-disk cache of a compiled function (``cache=True``) on the
source file that defines it. But a compiled function also freezes what it
calls in other modules (the subsystem functions) and the globals it reads
(the ``P``/``S``/``Y``/``X`` indices of :mod:`pplc.plant.layout`), and numba
does not notice when those other files change (numba/numba#8396 is still
open): after an edit to, say, ``transport.py`` the cached ``plant_step`` would
silently go on running the old transport code.

So every module of the compiled plant ends with ``stamp_module(__name__)``:
its cached functions get one stamp, a hash of the sources of all the
:data:`PLANT_MODULES`, and an edit to any of them makes all of them
recompile (once, about 10 s), whatever is imported first.
"""

from __future__ import annotations

import hashlib
import sys
import warnings
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path

from numba.core.dispatcher import Dispatcher

#: The modules of the compiled plant (files in this directory).
PLANT_MODULES = (
    "layout",
    "lags",
    "soil",
    "winches",
    "cutting",
    "transport",
    "hydraulics",
    "pumps",
    "drives",
    "physics",
    "sensors",
)

HERE = Path(__file__).resolve().parent


@lru_cache(maxsize=8)
def source_stamp(names: tuple[str, ...] = PLANT_MODULES, directory: Path = HERE) -> str:
    """Hash of the source files ``directory/<name>.py`` (read from disk, no import needed)."""
    h = hashlib.sha256()
    for name in names:
        h.update(name.encode() + b"\0")
        h.update((Path(directory) / f"{name}.py").read_bytes())
    return "sha256:" + h.hexdigest()


def compiled_functions(module_names: Iterable[str]) -> list[Dispatcher]:
    """The numba functions defined (not merely imported) in these (imported) modules."""
    return [
        obj
        for name in module_names
        for obj in vars(sys.modules[name]).values()
        if isinstance(obj, Dispatcher) and obj.py_func.__module__ == name
    ]


def stamp_module(module_name: str, names: tuple[str, ...] = PLANT_MODULES, directory: Path = HERE) -> int:
    """Stamp the cached functions of one module with :func:`source_stamp` of ``names``; returns how many.

    Uses numba's cache index (``_cache._cache_file._source_stamp``, which the
    index on disk is checked against when loading); should a numba version
    lack it, warns and leaves numba's per-file stamps (the tests check that
    every plant function is stamped).
    """
    stamp = source_stamp(tuple(names), Path(directory))
    n = 0
    for disp in compiled_functions([module_name]):
        cache = disp._cache
        if type(cache).__name__ == "NullCache":  # not cached
            continue
        cache_file = getattr(cache, "_cache_file", None)
        if cache_file is None or not hasattr(cache_file, "_source_stamp"):
            warnings.warn(
                "pplc.plant.jitcache: this numba version's cache has no source stamp; after an edit "
                "to one plant module, cached code of another may be stale (delete "
                "pplc/plant/__pycache__ after edits)",
                RuntimeWarning,
                stacklevel=2,
            )
            return n
        cache_file._source_stamp = stamp
        n += 1
    return n
