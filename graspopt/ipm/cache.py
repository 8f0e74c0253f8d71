"""numba's cache of an entry point, keyed on every source file the entry point is built from.

numba keys a cached function on a hash of its own file only. An entry point's cached object
code also holds the functions it calls from other modules (compiled into it), so a change in
``cones.py`` alone would leave the cached ``kernel.solve_batch`` running the old cone code -- on
a developer's machine, and after an upgrade that changes a module but not ``kernel.py``.
:func:`key_on_sources` makes the key the hash of all of them; :func:`in_numba_cache` reads
numba's own index (both take the dispatcher; numba is imported only inside the functions below).

Where numba has no writable cache at all (``NUMBA_CACHE_DIR``, the user cache and the package's
``__pycache__`` unusable: read-only containers, some site-packages installs), a ``cache=True``
function cannot even be decorated (numba raises ``cannot cache function ...: no locator
available``). Every cached function of graspopt (and of sim2d's control tick) is therefore
decorated by :func:`cached_njit`, which asks numba's own cache locators first
(:func:`numba_can_cache`, once per source file and process) and compiles in memory
(``cache=False``) where none can write, with one warning per process naming
``NUMBA_CACHE_DIR`` (:func:`warn_no_cache`). Where the cache works nothing changes: the same
``cache=True`` dispatchers, the same keys.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

from .numba_internals import cache_index, has_cache_file, locate_cache, stamp_sources

__all__ = [
    "NO_CACHE", "NO_CACHE_FIX", "NO_CACHE_MESSAGE", "cached_njit", "has_cache", "in_numba_cache", "key_on_sources",
    "numba_can_cache", "sources_digest", "warn_no_cache",
]  # fmt: skip

#: what is wrong where numba cannot cache, and the remedy
NO_CACHE = (
    "numba has no writable cache here (NUMBA_CACHE_DIR, the user cache under XDG_CACHE_HOME or HOME, the "
    "package's __pycache__)"
)
NO_CACHE_FIX = "set NUMBA_CACHE_DIR to a writable directory to compile once per machine"
#: the warning (after "<package>: "); cpg/_numba_cache.py has the same words
NO_CACHE_MESSAGE = f"{NO_CACHE}: compiling in memory, for this process only; {NO_CACHE_FIX}"
#: attribute of numba's caching module marking that this process has given the warning: one line
#: per process for cpg, graspopt and sim2d together (cpg and graspopt do not import each other;
#: cpg/_numba_cache.py sets the same attribute)
_WARNED = "_graspopt_cpg_warned_no_cache"


@cache
def numba_can_cache(source: str) -> bool:
    """Whether numba can cache the compiled code of functions defined in the file ``source``.

    numba picks a cache directory when a ``cache=True`` function is decorated: the first of its
    locators (``NUMBA_CACHE_DIR``, the in-tree ``__pycache__``, the user-wide cache directory,
    ...) that can create the directory and write a file in it; with none it raises
    ``RuntimeError``. This asks the very same locators
    (:func:`~.numba_internals.locate_cache`), once per file and process.
    """
    return locate_cache(source)


def warn_no_cache(package: str = "graspopt") -> None:
    """Log :data:`NO_CACHE_MESSAGE` on ``package``'s logger, once per process (for every package)."""
    import numba.core.caching as shared  # (the one module cpg, graspopt and sim2d all see)

    if getattr(shared, _WARNED, False):
        return
    setattr(shared, _WARNED, True)
    logging.getLogger(package).warning("%s: %s", package, NO_CACHE_MESSAGE)


def cached_njit(package: str = "graspopt", **options: Any) -> Callable[[Callable[..., Any]], Any]:
    """Return ``numba.njit(cache=True, **options)``, with ``cache=False`` where numba cannot cache.

    The decorated function's own source file decides (:func:`numba_can_cache`: numba caches a
    function next to, or keyed on the directory of, its file); without a cache the function is
    compiled in memory and ``package`` logs the warning (:func:`warn_no_cache`).
    """

    def decorate(fn: Callable[..., Any]) -> Any:
        from numba import njit

        cache = numba_can_cache(fn.__code__.co_filename)
        if not cache:
            warn_no_cache(package)
        return njit(cache=cache, **options)(fn)

    return decorate


def has_cache(dispatcher: Any) -> bool:
    """Whether ``dispatcher`` is cached by numba (False: compiled in memory, see :func:`cached_njit`)."""
    return has_cache_file(dispatcher)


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
    stamp_sources(dispatcher, sources_digest(modules))


def in_numba_cache(disp: Any, match: Any = None) -> bool:
    """Whether numba's cache index holds an entry of the dispatcher ``disp`` for this CPU target.

    ``match(signature)`` narrows it to some signatures (all by default). The target is the
    codegen's own ``magic_tuple()`` (triple, CPU name, feature string), the key numba's cache
    itself uses: read from the dispatcher's target context, which exists as soon as a function
    is decorated (``numba.config.CPU_FEATURES`` changed afterwards, as :mod:`cpg` does with
    ``CPG_NUMBA_WIDE_VECTORS=1``, no longer moves it: reading the config made this check say "not
    cached" after ``import cpg``, and print a false "compiling" line).
    """
    try:
        target = tuple(disp.targetctx.codegen().magic_tuple())
        index = cache_index(disp)  # {(signature, target): ...}
    except Exception:  # noqa: BLE001 - an unreadable cache only means "not ready"
        return False
    return any(
        (match is None or match(k[0])) and tuple(k[1]) == target for k in index if isinstance(k, tuple) and len(k) >= 2
    )


def cache_folder(dispatcher: Any) -> Path | None:
    """Return the folder numba keeps ``dispatcher``'s cache in (created if needed), or None (no cache known)."""
    from .numba_internals import cache_path

    path = cache_path(dispatcher)
    if path is None:
        return None
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder
