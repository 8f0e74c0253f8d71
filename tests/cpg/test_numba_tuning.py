"""Importing cpg leaves numba's process-wide code generation alone unless asked (CPG_NUMBA_WIDE_VECTORS)."""

import os
import subprocess
import sys

import pytest

pytest.importorskip("numba")

PROBE = "import numba.core.config as c; import cpg._kernels; print(c.CPU_FEATURES)"


def _run(**env: str) -> subprocess.CompletedProcess[str]:
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_FEATURES", "CPG_NUMBA_WIDE_VECTORS")}
    r = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env={**base, **env}, timeout=120)
    assert r.returncode == 0, r.stderr
    return r


def _features(**env: str) -> str:
    r = _run(**env)
    assert r.stderr == "", r.stderr
    return r.stdout.strip()


def test_import_changes_no_numba_setting_by_default():
    assert _features() == "None"
    assert _features(CPG_NUMBA_WIDE_VECTORS="0") == "None"


def test_the_switch_lifts_the_256_bit_preference_on_avx512():
    import llvmlite.binding as ll

    wide = _features(CPG_NUMBA_WIDE_VECTORS="1")
    if "+avx512f" in ll.get_host_cpu_features().flatten().split(","):
        assert wide.endswith(",-prefer-256-bit") and "+avx512f" in wide
    else:
        assert wide == "None"  # nothing to lift


def test_a_value_that_is_no_boolean_is_read_as_0_with_one_warning_naming_it():
    r = _run(CPG_NUMBA_WIDE_VECTORS="ture")
    assert r.stdout.strip() == "None"
    lines = [line for line in r.stderr.splitlines() if "CPG_NUMBA_WIDE_VECTORS" in line]
    assert len(lines) == 1 and "'ture'" in lines[0] and "read as 0" in lines[0], r.stderr
