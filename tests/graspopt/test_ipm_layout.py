"""The kernel's packed structure: four arrays in, the same 19 arrays out (views, no copies)."""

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
