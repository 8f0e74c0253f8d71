"""numba's cache of an entry point, keyed on every source file the entry point is built from.

numba keys a cached function on a hash of its own file only. An entry point's cached object
code also holds the functions it calls from other modules (compiled into it), so a change in
``cones.py`` alone would leave the cached ``kernel.solve_batch`` running the old cone code -- on
a developer's machine, and after an upgrade that changes a module but not ``kernel.py``.
:func:`key_on_sources` makes the key the hash of all of them; :func:`in_numba_cache` reads
numba's own index (no numba import here: both take the dispatcher).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["in_numba_cache", "key_on_sources", "sources_digest"]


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


def in_numba_cache(disp: Any, match: Any = None) -> bool:
    """Whether numba's cache index holds an entry of the dispatcher ``disp`` for this CPU target.

    ``match(signature)`` narrows it to some signatures (all by default). The target is the
    codegen's own ``magic_tuple()`` (triple, CPU name, feature string), the key numba's cache
    itself uses: read from the dispatcher's target context, which exists as soon as a function
    is decorated (``numba.config.CPU_FEATURES`` changed afterwards, as :mod:`cpg` does to lift
    the 256-bit preference, no longer moves it: reading the config made this check say "not
    cached" after ``import cpg``, and print a false "compiling" line).
    """
    try:
        target = tuple(disp.targetctx.codegen().magic_tuple())
        index = disp._cache._cache_file._load_index()  # numba's cache index: {(signature, target): ...}
    except Exception:  # noqa: BLE001 - an unreadable cache only means "not ready"
        return False
    return any(
        (match is None or match(k[0])) and tuple(k[1]) == target for k in index if isinstance(k, tuple) and len(k) >= 2
    )
