"""The control tick's cached kernels are keyed on every source file compiled into them."""

import pytest

from sim2d import _jit

pytestmark = pytest.mark.skipif(not _jit.have_numba(), reason="numba's cache")


def test_tick_kernels_are_keyed_on_the_modules_they_compile_in():
    import sim2d.tick as tick
    from cpg import scalar
    from graspopt.hand import finger
    from graspopt.ipm.cache import sources_digest
    from sim2d.plants import kinematic

    # every function the tick wraps with kernel() comes from one of these modules
    wrapped = {tick._fk, tick._ik, tick._plane, tick._cpg_step, tick._kinematic_step}
    assert {f.py_func.__module__ for f in wrapped} == {"graspopt.hand.finger", "cpg.scalar", "sim2d.plants.kinematic"}
    digest = sources_digest([tick, scalar, finger, kinematic])
    own = [f for f in vars(tick).values() if getattr(getattr(f, "py_func", None), "__module__", None) == tick.__name__]
    assert len(own) >= 10
    for f in own:
        assert f._cache._cache_file._source_stamp == digest, f.py_func.__name__
