"""The kernel's packed structure (four arrays in, the same 19 arrays out) and the one-lane workspace."""

import numpy as np
import pytest

from graspopt import Contact, GraspProblem
from graspopt.ipm.layout import Packed, Structure, pack, structure_of
from graspopt.ipm.symbolic import kkt_pattern

numba = pytest.importorskip("numba")


def _structure(model: str, n: int) -> Structure:
    cs = [
        Contact([np.cos(a), np.sin(a), 0.1 * i], [-np.cos(a), -np.sin(a), 0.0], mu=0.5, model=model, mu_t=0.003)
        for i, a in enumerate(np.linspace(0, 2 * np.pi, n, endpoint=False))
    ]
    return structure_of(kkt_pattern(GraspProblem(cs, f_ext=[0, 0, -1.0]).structure))


@pytest.mark.parametrize(("model", "n"), [("point", 2), ("soft_linear", 3), ("soft_elliptic", 4)])
def test_unpack_gives_back_every_field(model, n):
    from graspopt.ipm import kernel

    @numba.njit
    def roundtrip(pk):
        return kernel.unpack(pk)

    st = _structure(model, n)
    pk = pack(st)
    assert isinstance(pk, Packed) and all(a.ndim == 1 for a in pk)
    back = roundtrip(pk)
    assert len(back) == len(Structure._fields)
    for name, a, b in zip(Structure._fields, st, back, strict=True):
        assert b.dtype == a.dtype, name
        assert np.array_equal(a, b), name
    # views into the packed arrays, not copies
    assert np.shares_memory(back.Li, pk.uints) and np.shares_memory(back.q, pk.floats)
    assert np.shares_memory(back.dims, pk.ints)


def test_pack_refuses_other_dtypes():
    st = _structure("point", 2)
    with pytest.raises(TypeError, match="int32"):
        pack(st._replace(dims=st.dims.astype(np.int32)))
    with pytest.raises(TypeError, match="2-d"):
        pack(st._replace(q=st.q.reshape(1, -1)))


def _one_problem(model: str, n: int):
    """A problem of the test structure, its solver's kernel arguments and a fresh Batch / Output."""
    import graspopt as go
    from graspopt.ipm.layout import Batch, new_output

    cs = [
        Contact([np.cos(a), np.sin(a), 0.1 * i], [-np.cos(a), -np.sin(a), 0.0], mu=0.5, model=model, mu_t=0.003)
        for i, a in enumerate(np.linspace(0, 2 * np.pi, n, endpoint=False))
    ]
    p = GraspProblem(cs, f_ext=[0, 0, -1.0], m_ext=[0.0, 0.0, 0.01])
    s = go.make_solver(p, "native")
    A, b, q = s.arrays([p])
    nv, m = int(s.pattern.dims[0]), int(s.pattern.dims[1])

    def fresh():
        return Batch(A, b, q, np.zeros(1, np.bool_), np.zeros((1, nv)), np.zeros((1, m)), np.zeros((1, m))), new_output(
            1, nv, m
        )

    return s, fresh


def test_work_sizes_cover_every_work_array():
    from graspopt.ipm.layout import N_SCALARS, new_work_one, work_sizes

    st = _structure("soft_elliptic", 4)
    pk = pack(st)
    w = new_work_one(pk)
    n, m = int(st.dims[0]), int(st.dims[1])
    rows = work_sizes(n, m, st.Ki.size, st.Li.size, st.a_rows.size, st.soc_start.size)
    assert len(rows) == 35 and rows[-1] == N_SCALARS
    assert np.array_equal(np.diff(w.cut), rows) and w.floats.shape == (sum(rows), 1)


@pytest.mark.parametrize(("model", "n"), [("point", 2), ("soft_elliptic", 4)])
def test_one_lane_workspace_keeps_nothing_between_solves(model, n):
    """A workspace full of garbage (NaN, huge numbers, an earlier solve) gives a fresh one's bits."""
    from graspopt.ipm import kernel
    from graspopt.ipm.layout import new_work_one

    s, fresh = _one_problem(model, n)
    batch, ref = fresh()
    kernel.solve_one(s._structure, batch, s._settings, ref, new_work_one(s._structure))
    assert ref.STATUS[0] in (0, 1)  # solved, or (two point contacts and a torque) infeasible: bits either way
    used = new_work_one(s._structure)
    for garbage in (np.nan, 1e300, -1.0):
        used.floats[:] = garbage
        used.flags[:] = True
        used.ints[:] = 7
        batch, out = fresh()
        kernel.solve_one(s._structure, batch, s._settings, out, used)
        for a, b in zip(ref, out, strict=True):
            assert np.array_equal(a, b)


def test_one_lane_workspace_of_another_structure_is_refused():
    from graspopt.ipm import kernel
    from graspopt.ipm.layout import new_work_one

    s, fresh = _one_problem("soft_elliptic", 4)
    other = new_work_one(pack(_structure("point", 2)))
    batch, out = fresh()
    with pytest.raises(ValueError, match="workspace of another structure"):
        kernel.solve_one(s._structure, batch, s._settings, out, other)
    good = new_work_one(s._structure)
    short = good._replace(floats=good.floats[:-1])
    with pytest.raises(ValueError, match="workspace of another structure"):
        kernel.solve_one(s._structure, batch, s._settings, out, short)
    with pytest.raises(ValueError, match="flags / ints"):
        kernel.solve_one(s._structure, batch, s._settings, out, good._replace(ints=np.zeros((2, 1), np.int64)))
    assert out.STATUS[0] == 0 and not out.X.any()  # nothing ran
