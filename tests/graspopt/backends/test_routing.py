"""backend="auto": the first answer at once on a fresh machine, the native kernel once it is compiled."""

import os
import subprocess
import sys
import textwrap

import pytest

import graspopt as go
from graspopt import deps
from graspopt.backends import _auto, native
from graspopt.backends.native import adapter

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


@pytest.mark.heavy(35)  # compiles the 1-lane kernel into its own cache
def test_first_solve_on_an_empty_cache_does_not_wait_for_numba(tmp_path):
    pytest.importorskip("numba")
    pytest.importorskip("clarabel")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out, err = probe(env)
    assert out == ["False", "clarabel"] and "compiling" not in err  # no compile before the first answer
    # `graspopt compile` compiles it once for the machine (saying so in one log line), then finds it cached
    cmd = [sys.executable, "-m", "graspopt", "compile", "--lanes", "1"]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("1-lane native kernel: compiled and cached for this machine")
    assert r.stderr.count("compiling the native solver once for this machine") == 1
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0 and r.stdout.startswith("1-lane native kernel: already in numba's cache"), r.stderr
    assert "compiling" not in r.stderr
    out, err = probe(env, "native")  # asked for explicitly: no compile left to do
    assert out == ["True", "native"] and "compiling" not in err
    out, err = probe(env)  # cached: auto uses it
    assert out == ["True", "native"] and "compiling" not in err
    # numba's codegen is fixed by the first decorated function; cpg (asked to) then changes numba's
    # config (CPU features): the cached kernel is still this codegen's, and found as such
    late = "import numba; numba.njit(lambda v: v); import cpg._kernels; from graspopt.backends import native; "
    wide = dict(env, CPG_NUMBA_WIDE_VECTORS="1")
    r = subprocess.run(
        [sys.executable, "-c", late + "print(native.kernel_ready(1))"], capture_output=True, text=True, env=wide
    )
    assert r.stdout.split() == ["True"], r.stderr


def test_auto_routing_rules_with_numba(monkeypatch):
    pytest.importorskip("clarabel")
    monkeypatch.setattr(deps, "numba_available", lambda: True)  # (the kernel is never run: routing only)
    monkeypatch.setattr(native, "kernel_ready", lambda lanes: False)
    assert _auto(1, {}).name == "clarabel"
    assert _auto(native.SMALL_BATCH - 1, {}).name == "clarabel"
    assert _auto(native.SMALL_BATCH, {}).name == "native"  # a batch is worth compiling for
    assert _auto(1, {"max_iter": 50}).name == "native"  # options belong to the first backend
    monkeypatch.setattr(native, "kernel_ready", lambda lanes: True)
    assert _auto(1, {}).name == "native"


def test_auto_routing_rules_without_numba(monkeypatch):
    pytest.importorskip("clarabel")
    monkeypatch.setattr(deps, "numba_available", lambda: False)
    assert _auto(100, {}).name == "clarabel"  # the numpy engine is slower than Clarabel
    sols = go.solve_many([go.GraspProblem([go.Contact([0.02, 0, 0], [-1, 0, 0])], f_ext=[0.1, 0, 0])] * 3)
    assert {s.backend for s in sols} == {"clarabel"}


def test_compile_command_refuses_bad_input_in_one_line():
    for lanes in ("0", "x", "1,300", "", "1,,64", "2.5"):
        r = subprocess.run(
            [sys.executable, "-m", "graspopt", "compile", "--lanes", lanes], capture_output=True, text=True, timeout=120
        )
        assert r.returncode == 2, (lanes, r.stdout, r.stderr)
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("error:") and "lanes" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr and r.stdout == ""


def test_compile_command_says_when_numba_could_not_cache(monkeypatch, capsys):
    pytest.importorskip("numba")
    from graspopt import cli
    from graspopt.backends.native import entry

    monkeypatch.setattr(entry, "in_cache", lambda lanes: False)
    assert cli.main(["compile", "--lanes", "1"]) == 1
    out = capsys.readouterr().out
    assert "numba could not write its cache" in out and out.startswith("1-lane native kernel")


def test_precompile_checks_every_lane_count_first(monkeypatch):
    from graspopt.backends.native import precompile as pc

    monkeypatch.setattr(adapter, "NativeSolver", None)  # nothing may be built before the check fails
    for bad in ([1, 0], [True], [1.0], [257]):
        with pytest.raises(go.ParameterError, match="lanes"):
            pc.precompile(bad)


def test_compile_command_without_numba_names_the_extra(monkeypatch, capsys):
    from graspopt import cli

    monkeypatch.setattr(deps, "numba_available", lambda: False)
    with pytest.raises(go.MissingExtraError, match="graspopt\\[fast\\]"):
        go.precompile()
    assert cli.main(["compile"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'graspopt[fast]'" in err


def test_an_option_given_twice_is_refused_not_overridden(monkeypatch, capsys):
    from graspopt import cli
    from graspopt.backends.native import precompile as pc

    monkeypatch.setattr(pc, "precompile", None)  # refused while parsing: nothing compiled
    for flag, argv in (
        ("--lanes", ["compile", "--lanes", "1", "--lanes", "64"]),
        ("--lanes", ["compile", "--lanes=1", "--lanes", "1"]),
        ("--lanes", ["compile", "--lan", "1", "--lanes", "64"]),  # (an abbreviation is the same option)
        ("--backend", ["solve", "p.json", "--backend", "native", "--backend", "clarabel"]),
        ("--object", ["synthesize", "--object", "sphere:d=0.05", "--object", "sphere:d=0.06", "--out", "g.json"]),
        ("--contacts", ["synthesize", "--object", "sphere:d=0.05", "--contacts", "3", "--contacts", "4", "--out", "g"]),
    ):
        with pytest.raises(SystemExit) as e:
            cli.main(argv)
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{flag}: given twice" in err, (argv, err)
    # flags may repeat (harmless) and append options gather, as before
    ap = cli.OneLineParser(prog="t")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--out")
    ap.add_argument("file")
    ns = ap.parse_args(["x", "--json", "--json", "--set", "a=1", "--set", "b=2", "--out", "o"])
    assert vars(ns) == {"json": True, "set": ["a=1", "b=2"], "out": "o", "file": "x"}  # nothing of the check left
    assert vars(ap.parse_args(["y", "--out", "p"]))["out"] == "p"  # a second parse starts afresh
