import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXP = ROOT / "experiments"
sys.path.insert(0, str(EXP))

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

GRID = ["--grid", "diameter_mm=50,75", "--grid", "k_s=5,20", "--set", "duration=12", "--set", "warmup=4"]


def run(args, **kw):
    return subprocess.run(
        [sys.executable, str(EXP / "sweep.py"), *args, "--no-progress"], capture_output=True, text=True, **kw
    )


@pytest.mark.heavy(20)  # three sweeps, one on dask
def test_tiny_sweep_local_and_dask(tmp_path):
    # 2 vs 1 workers and processes vs dask, all bit-identical (fresh-compiled vs cached kernels:
    # tests/reliability/test_no_numba_cache.py)
    env = dict(os.environ)
    a = run([*GRID, "--out", str(tmp_path / "a"), "--workers", "2", "--chunk", "1"], env=env)
    assert a.returncode == 0, a.stderr
    from sim2d import sweep

    ta = sweep.load_table(tmp_path / "a")
    assert len(ta) == 4 and ta["point"].tolist() == [0, 1, 2, 3]
    assert set(ta["diameter_mm"]) == {50.0, 75.0}
    b = run([*GRID, "--out", str(tmp_path / "b"), "--cluster", "local", "--workers", "2", "--chunk", "2"], env=env)
    assert b.returncode == 0, b.stderr
    tb = sweep.load_table(tmp_path / "b")
    pd.testing.assert_frame_equal(ta, tb)  # same grid, same seed -> identical tables
    c = run([*GRID, "--out", str(tmp_path / "c"), "--workers", "1", "--chunk", "4"], env=env)
    assert c.returncode == 0, c.stderr
    pd.testing.assert_frame_equal(ta, sweep.load_table(tmp_path / "c"))
    again = run([*GRID, "--out", str(tmp_path / "a")])
    assert again.returncode == 2 and "--resume" in again.stderr


def test_bad_grid_rejected_before_work(tmp_path):
    r = run(["--grid", "diameter_mm=50,-3", "--out", str(tmp_path / "x")])
    assert r.returncode == 2 and "diameter" in r.stderr
    assert not (tmp_path / "x").exists()
    r = run(["--grid", "speed=1,2", "--out", str(tmp_path / "y")])
    assert r.returncode == 2 and "speed" in r.stderr
    r = run(["--grid", "k_s=1:x:3", "--out", str(tmp_path / "z")])
    assert r.returncode == 2 and "k_s" in r.stderr


@pytest.mark.heavy(15)  # three sweeps of long episodes
def test_kill_and_resume_equals_uninterrupted(tmp_path):
    # long episodes (about 0.1 s each with the compiled loop) so the kill lands mid-sweep
    grid = ["--grid", "diameter_mm=50,60,75", "--grid", "k_s=0,10,20,30", "--set", "duration=600", "--set", "warmup=4"]
    full = run([*grid, "--out", str(tmp_path / "full"), "--workers", "1", "--chunk", "2"])
    assert full.returncode == 0, full.stderr
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [
            sys.executable,
            str(EXP / "sweep.py"),
            *grid,
            "--out",
            str(out),
            "--workers",
            "1",
            "--chunk",
            "2",
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    t0 = time.time()
    while not list(out.glob("part-*.parquet")) and time.time() - t0 < 120:
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    parts = list(out.glob("part-*.parquet"))
    assert 1 <= len(parts) < 6  # killed after its first chunk, before the end
    res = run([*grid, "--out", str(out), "--resume", "--workers", "2", "--chunk", "2"])
    assert res.returncode == 0, res.stderr
    from sim2d import sweep

    a, b = sweep.load_table(tmp_path / "full"), sweep.load_table(out)
    assert len(b) == 12 and not b["point"].duplicated().any()
    pd.testing.assert_frame_equal(a, b)


def test_reproduce_paper_quick(tmp_path):
    pytest.importorskip("matplotlib")
    r = subprocess.run(
        [sys.executable, str(EXP / "reproduce_paper.py"), "--quick", "--plants", "kinematic", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    table = (tmp_path / "reproduction.md").read_text()
    rows = [ln for ln in table.splitlines() if ln.startswith("| ") and not ln.startswith("| quantity")]
    assert len(rows) == 4  # 4 quantities x 2 diameters = the eight figures
    assert all(ln.count("%") == 2 for ln in rows)
    assert (tmp_path / "fig9_analog.png").stat().st_size > 20000
    assert (tmp_path / "fig5b_analog.png").stat().st_size > 10000


@pytest.mark.heavy(60)  # two calibrations
def test_calibration_multistart_is_reproducible(tmp_path):
    """Same seeds and budget -> the same scenario file, bit for bit, on 1 or 2 worker processes."""
    import tomllib

    script = EXP / "calibrate.py"
    # the smallest budget calibrate.py accepts (population 5 per parameter, 1 generation, 5 Nelder-Mead
    # evaluations; --quick is 6, 4 and 20: 2.5 times the episodes): what is reproduced over 1 or 2
    # workers is the seeds' deterministic starts and the pool's order, whatever the budget
    budget = ["--popsize", "5", "--generations", "1", "--polish-evals", "5"]
    texts = []
    for workers, name in ((2, "a.toml"), (1, "b.toml")):
        out = tmp_path / name
        r = subprocess.run(
            [sys.executable, str(script), *budget, "--starts", "2", "--polish", "1", "--workers", str(workers),
             "--out", str(out)],
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr[-2000:]
        assert "spread over 2 starts" in r.stdout
        texts.append(out.read_bytes())
    assert texts[0] == texts[1]
    cal = tomllib.loads(texts[0].decode())["calibration"]
    assert cal["seeds"] == [7, 8] and len(cal["start_objectives"]) == 2
    assert cal["budget"] == {"popsize": 5, "maxiter": 1, "polished_starts": 1, "nelder_mead_maxfev": 5}
    assert len(cal["robust_minus"]) == len(cal["parameters"]) == len(cal["perturbation"])
