"""backend="auto": the first answer at once on a fresh machine, the native kernel once it is compiled."""

import os
import subprocess
import sys
import textwrap

import pytest

import graspopt as go
from graspopt.backends import _auto, native

PROBE = textwrap.dedent(
    """
    import sys
    import graspopt as go
    from graspopt.backends import native
    c = [go.Contact([0.025, 0, 0], [-1, 0, 0], mu=0.5), go.Contact([-0.025, 0, 0], [1, 0, 0], mu=0.5)]
    p = go.GraspProblem(c, f_ext=[0, 0, -1.0])
    print(native.kernel_ready(1), go.solve(p, backend=sys.argv[1]).backend)
    """
)


def probe(env, backend="auto"):
    r = subprocess.run([sys.executable, "-c", PROBE, backend], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout.split(), r.stderr


def test_first_solve_on_an_empty_cache_does_not_wait_for_numba(tmp_path):
    pytest.importorskip("numba")
    pytest.importorskip("clarabel")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out, err = probe(env)
    assert out == ["False", "clarabel"] and "compiling" not in err  # no compile before the first answer
    out, err = probe(env, "native")  # asked for explicitly: compiles once, says so in one line
    assert out == ["False", "native"]
    assert err.count("compiling the native solver once for this machine") == 1
    out, err = probe(env)  # now cached: auto uses it
    assert out == ["True", "native"] and "compiling" not in err
    # numba's codegen is fixed by the first decorated function; cpg then changes numba's config
    # (CPU features): the cached kernel is still this codegen's, and found as such
    late = "import numba; numba.njit(lambda v: v); import cpg._kernels; from graspopt.backends import native; "
    r = subprocess.run(
        [sys.executable, "-c", late + "print(native.kernel_ready(1))"], capture_output=True, text=True, env=env
    )
    assert r.stdout.split() == ["True"], r.stderr


def test_auto_routing_rules(monkeypatch):
    pytest.importorskip("clarabel")
    monkeypatch.setattr(native, "kernel_ready", lambda lanes: False)
    if native.numba_available():
        assert _auto(1, {}).name == "clarabel"
        assert _auto(native.SMALL_BATCH, {}).name == "native"  # a batch is worth compiling for
        assert _auto(1, {"max_iter": 50}).name == "native"  # options belong to the first backend
        monkeypatch.setattr(native, "kernel_ready", lambda lanes: True)
        assert _auto(1, {}).name == "native"
    monkeypatch.setattr(native, "numba_available", lambda: False)
    assert _auto(100, {}).name == "clarabel"  # the numpy engine is slower than Clarabel
    sols = go.solve_many([go.GraspProblem([go.Contact([0.02, 0, 0], [-1, 0, 0])], f_ext=[0.1, 0, 0])] * 3)
    assert {s.backend for s in sols} == {"clarabel"}
