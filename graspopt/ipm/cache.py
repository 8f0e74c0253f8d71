"""numba's cache of an entry point, keyed on every source file the entry point is built from.

numba keys a cached function on a hash of its own file only. An entry point's cached object
code also holds the functions it calls from other modules (compiled into it), so a change in
``cones.py`` alone would leave the cached ``kernel.solve_batch`` running the old cone code -- on
a developer's machine, and after an upgrade that changes a module but not ``kernel.py``.
:func:`key_on_sources` makes the key the hash of all of them.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["key_on_sources", "sources_digest"]


def sources_digest(modules: list[ModuleType]) -> bytes:
    """Return the SHA-256 of the source files of ``modules``, in order."""
    h = hashlib.sha256()
    for mod in modules:
        path = Path(str(mod.__file__))
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.digest()


def key_on_sources(dispatcher: Any, modules: list[ModuleType]) -> None:
    """Key ``dispatcher``'s numba cache on the sources of ``modules`` (its own module first).

    Leaves a dispatcher without a cache (``cache=False``, or a numba without this layout) as
    it is: then nothing stale can be loaded either way.
    """
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if cache_file is not None and hasattr(cache_file, "_source_stamp"):
        cache_file._source_stamp = sources_digest(modules)
