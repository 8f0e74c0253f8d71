"""Without any writable numba cache, everything compiled still works: in memory, one warning, no traceback.

A read-only container or a site-packages install can leave numba no cache directory at all
(``NUMBA_CACHE_DIR``, the user cache under ``XDG_CACHE_HOME`` / ``HOME`` and the package's
``__pycache__`` unusable); numba then refuses to decorate a ``cache=True`` function. Here every
one of them is a regular file where numba needs a directory (the tests may run as root, whom a
read-only directory does not stop), on a copy of the packages, so the worktree keeps its cache.
"""

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("numba")

PROBE = Path(__file__).with_name("no_cache_probe.py")
PACKAGES = ("cpg", "graspopt", "sim2d")


def _blocked(tmp_path: Path) -> dict[str, str]:
    """Copy the packages with a file for every ``__pycache__``; return an environment with no cache anywhere."""
    import graspopt

    root, copy = Path(graspopt.__file__).resolve().parents[1], tmp_path / "pkgs"
    for name in PACKAGES:
        shutil.copytree(root / name, copy / name, ignore=shutil.ignore_patterns("__pycache__"))
    for d in [p for p in copy.rglob("*") if p.is_dir()]:
        (d / "__pycache__").write_text("not a directory")
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("x")
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    return dict(env, NUMBA_CACHE_DIR=str(blocker), XDG_CACHE_HOME=str(blocker), HOME=str(blocker), PYTHONPATH=str(copy))


def _rows(stdout: str) -> dict[str, list[str]]:
    return {line.split()[0]: line.split()[1:] for line in stdout.splitlines()}


def _run(args: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, capture_output=True, text=True, env=env, cwd=cwd, timeout=900)


BITS = {"kinematic", "cpg_batch", "pymunk", "native", "native64", "native1", "jacobian"}


@pytest.mark.heavy(200)  # compiles every kernel into the cache (on a fresh clone), then again in memory
def test_fresh_compiles_cached_loads_and_no_cache_give_the_same_bits(tmp_path):
    """Every compiled path works without a writable cache, and fresh code gives the bits of cached code.

    Three processes: the packages with their cache (this environment), which on an empty cache
    compile into it (early, so the other tests load from it), then again, now loading every
    kernel from it, then the packages with no writable cache anywhere, compiling every kernel
    afresh in memory. Each prints the digests of ``bits_probe.rows`` (an episode, a CPG batch, a
    pymunk episode, a native solve, 64- and 1-lane batches, a batched force Jacobian).
    """
    pytest.importorskip("pymunk")
    first = _run([sys.executable, str(PROBE)], dict(os.environ), tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    ref = _run([sys.executable, str(PROBE)], dict(os.environ), tmp_path)
    assert ref.returncode == 0 and "compiling" not in ref.stderr, ref.stderr[-3000:]  # (graspopt says when it compiles)
    import graspopt

    cache = Path(os.environ.get("NUMBA_CACHE_DIR") or Path(graspopt.__file__).resolve().parents[1])
    assert any(cache.rglob("*.nbi"))  # the packages' cache holds index files: the kernels were loaded from it
    env = _blocked(tmp_path)
    r = _run([sys.executable, str(PROBE)], env, tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-3000:]
    named = [line for line in r.stderr.splitlines() if "NUMBA_CACHE_DIR" in line]
    assert len(named) == 1, r.stderr  # one warning for cpg, graspopt and sim2d together
    blocked = _rows(r.stdout)
    assert blocked["from"] == [str(tmp_path / "pkgs" / "graspopt")]  # the copy ran, not the worktree
    assert blocked["auto"] == ["clarabel", "OPTIMAL", "ok"]  # no cached kernel: auto answers with Clarabel
    assert blocked["many"][:2] == ["native", "OPTIMAL"]  # a batch goes to the native kernel, compiled in memory
    assert all(p.is_file() for p in (tmp_path / "pkgs").rglob("__pycache__"))  # nothing could be cached
    cached, fresh = _rows(ref.stdout), _rows(first.stdout)
    assert {k[5:] for k in cached if k.startswith("bits.")} == BITS
    for name in ("many", "native", "cpg", "episode", *(f"bits.{k}" for k in sorted(BITS))):
        assert blocked[name] == cached[name], name  # compiled in memory = loaded from the cache
        assert fresh[name] == cached[name], name  # (on a fresh clone: compiled into the cache = loaded)
    assert cached["auto"][1:] == ["OPTIMAL", "ok"]
    assert "NUMBA_CACHE_DIR" not in ref.stderr  # a writable cache: no warning


def test_graspopt_compile_without_a_numba_cache_exits_1_with_one_line(tmp_path):
    env = _blocked(tmp_path)
    r = _run([sys.executable, "-m", "graspopt", "compile"], env, tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stdout == "" and "Traceback" not in r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "NUMBA_CACHE_DIR" in lines[0] and "nothing compiled" in lines[0], r.stderr
    # bad input is still a user error first (exit 2), cache or not
    bad = _run([sys.executable, "-m", "graspopt", "compile", "--lanes", "0"], env, tmp_path)
    assert bad.returncode == 2 and len(bad.stderr.splitlines()) == 1 and "lanes" in bad.stderr, bad.stderr


def _no_cache_anywhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """A source file numba could cache nowhere (in this process); returns its path."""
    import numba.core.config

    blocker = tmp_path / "not-a-directory"
    blocker.write_text("x")
    (tmp_path / "__pycache__").write_text("x")
    source = tmp_path / "kernels.py"
    source.write_text("def f():\n    return 1\n")
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", str(blocker))
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.setenv("HOME", str(blocker))
    return str(source)


@pytest.mark.parametrize("package", ["graspopt", "cpg"])
def test_probe_asks_numbas_own_locators(tmp_path, monkeypatch, package):
    from cpg import _numba_cache
    from graspopt.ipm import cache

    can_cache = cache.numba_can_cache if package == "graspopt" else _numba_cache.numba_can_cache
    writable = tmp_path / "ok"
    writable.mkdir()
    (writable / "kernels.py").write_text("def f():\n    return 1\n")
    assert can_cache(str(writable / "kernels.py"))
    source = _no_cache_anywhere(tmp_path, monkeypatch)
    assert not can_cache(source)
    import numba

    with pytest.raises(RuntimeError, match="no locator"):  # what numba itself says for that file
        numba.njit(cache=True)(_function_in(source))


def _function_in(source: str):
    ns: dict = {}
    exec(compile(Path(source).read_text(), source, "exec"), ns)
    return ns["f"]


def test_one_warning_per_process_for_both_packages(tmp_path, monkeypatch, caplog):
    import numba.core.caching

    from cpg import _numba_cache
    from graspopt.ipm import cache

    assert _numba_cache.NO_CACHE_MESSAGE == cache.NO_CACHE_MESSAGE
    monkeypatch.setattr(numba.core.caching, cache._WARNED, False, raising=False)  # (as in a new process)
    source = _no_cache_anywhere(tmp_path, monkeypatch)
    with caplog.at_level(logging.WARNING):
        f = cache.cached_njit(error_model="numpy")(_function_in(source))
        assert f() == 1 and not cache.has_cache(f)  # compiled in memory, and it runs
        assert _numba_cache.cache_option(source) is False
        cache.cached_njit("sim2d")(_function_in(source))
    assert [r.getMessage() for r in caplog.records] == [f"graspopt: {cache.NO_CACHE_MESSAGE}"]
