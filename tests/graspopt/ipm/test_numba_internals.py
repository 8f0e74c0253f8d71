"""numba's private API as graspopt uses it (graspopt.ipm.numba_internals): there, doing what it promises, switchable."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from graspopt.backends.native.entry import check_disjoint  # noqa: E402
from graspopt.ipm import numba_internals  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]


def test_every_private_name_is_there_and_the_version_is_tested():
    # fails loudly when a numba release renames what the compiled engines rely on
    assert numba_internals.missing() == []
    assert numba_internals.check_version(), numba.__version__


def _data_pointer_noalias(fn, arg):
    """Whether the LLVM IR of ``fn`` (compiled for one signature) marks argument ``arg``'s data pointer noalias."""
    (ir,) = fn.inspect_llvm().values()
    define = next(line for line in ir.splitlines() if line.startswith("define") and f"%arg.{arg}.4" in line)
    # an array is passed as its fields (meminfo, parent, size, itemsize, data, shape, strides): field 4
    (param,) = [p for p in define.split(", ") if re.search(rf"%arg\.{arg}\.4\b", p)]
    return "noalias" in param


@pytest.mark.skipif(numba_internals.SAFE, reason="GRASPOPT_NUMBA_SAFE turns noalias off")
def test_noalias_reaches_the_llvm_ir():
    from graspopt.ipm import jit

    def _body(a, b):
        for i in range(a.shape[0]):
            a[i] += b[i]

    promised = jit.inner(_body)
    plain = numba.njit(cache=False, no_cpython_wrapper=True, _nrt=False)(_body)

    @numba.njit(cache=False)
    def call(a, b):
        promised(a, b)
        plain(a, b)

    call(np.zeros(4), np.ones(4))
    assert _data_pointer_noalias(promised, "a") and _data_pointer_noalias(promised, "b")
    assert not _data_pointer_noalias(plain, "a")  # (numba's default: the test can tell the two apart)


def test_an_overlapping_argument_is_refused_where_the_arrays_enter():
    block = np.zeros(10)
    check_disjoint((block[:5],), (block[5:], np.zeros(3)))  # disjoint views of one block: fine
    check_disjoint((np.zeros(4),), (np.zeros(4),))
    with pytest.raises(ValueError, match="overlaps"):
        check_disjoint((block[:6],), (block[5:],))
    with pytest.raises(ValueError, match="overlaps"):
        check_disjoint((block,), (block[2:4],))  # a view of a written array
    with pytest.raises(ValueError, match="overlaps"):
        check_disjoint((block[:5], block[4:]), ())  # two written arrays


@pytest.mark.heavy(150)  # compiles both kernel variants bounds-checked and without the promises, into an empty cache
def test_bounds_checked_kernels_without_the_promises_stay_inside_their_work_arrays_and_change_no_answer(tmp_path):
    # one compile checks two things (tests/graspopt/ipm/work_bounds_probe.py): with every array
    # access checked (NUMBA_BOUNDSCHECK), a work array work_sizes makes too short raises IndexError
    # instead of writing into its neighbour (the probe's --short K shows it); and the kernels
    # compiled without the promises (GRASPOPT_NUMBA_SAFE=1: numba's default options) give the
    # bits of the kernels users run (this suite's cache, the promises on)
    probe = str(Path(__file__).with_name("work_bounds_probe.py"))
    checked = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_BOUNDSCHECK="1", GRASPOPT_NUMBA_SAFE="1")
    checked["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    run = [sys.executable, probe, "--out", str(tmp_path / "safe.npy")]
    r = subprocess.run(run, capture_output=True, text=True, env=checked, cwd=ROOT, timeout=1800)
    assert r.returncode == 0 and r.stdout.split() == ["True", "True", "False", "False", "ok"], r.stderr[-2000:]
    users = {k: v for k, v in os.environ.items() if k not in ("NUMBA_BOUNDSCHECK", "GRASPOPT_NUMBA_SAFE")}
    flags = "from graspopt.ipm import jit, numba_internals as n, settings as s; "
    flags += 'print(n.SAFE, jit._NOALIAS == {}, "_nrt" in s.INNER, "_nrt" in s.BARE)'
    f = subprocess.run([sys.executable, "-c", flags], capture_output=True, text=True, env=users, cwd=ROOT)
    assert f.stdout.split() == ["False", "False", "True", "True"], f.stderr[-2000:]
    run = [sys.executable, probe, "--answers-only", str(tmp_path / "fast.npy")]
    r = subprocess.run(run, capture_output=True, text=True, env=dict(users, PYTHONPATH=str(ROOT)), cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    np.testing.assert_array_equal(np.load(tmp_path / "safe.npy"), np.load(tmp_path / "fast.npy"))
