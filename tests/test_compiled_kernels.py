"""The continuation kernels built ahead of time (engines/continuation/compiled.py): the same results
as Numba's, bit for bit, and a fresh process that reaches a cycle branch's first point without Numba."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from shimmylib.engines.continuation import compiled
from shimmylib.engines.continuation import kernels as jit
from shimmylib.engines.continuation.collocation import lagrange_matrices


@pytest.fixture(scope="module")
def aot():
    """The built module (built now if this checkout has none: about 20 s, once)."""
    path = compiled.module_path()
    return compiled._load(path if path.is_file() else compiled.build(path))


def _case(seed: int, N: int = 6, m: int = 3, n: int = 2, q: int = 2):
    """Collocation blocks of a random Jacobian, their scalar columns and bottom rows."""
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((N, m, n, n))
    D = lagrange_matrices(m)[3]
    Dh = np.ascontiguousarray(np.broadcast_to(D * N, (N, m, m + 1)))
    L = lagrange_matrices(m)[2]
    C = rng.standard_normal((N, m * n, q))
    r, k = n + q, (m - 1) * n
    B = (rng.standard_normal((r, k, N)), rng.standard_normal((r, N + 1, n)), rng.standard_normal((r, q)))
    b = rng.standard_normal(N * m * n + n + q)
    return J, 1.3, Dh, L, C, B, b


def _run(module, J, T, Dh, L, C, B, b) -> list[np.ndarray]:
    """Every exported kernel in the order the condensation calls them; all their outputs."""
    N, m, n = J.shape[:3]
    q, r = C.shape[2], n + C.shape[2]
    A = module.collocation_blocks(J, T, Dh, L)
    k = (m - 1) * n
    K, piv = np.zeros((m * n, k + 2 * n + q, N)), np.zeros((N, k), dtype=np.int64)
    status_a = module.condense(A, C, K, piv)
    K2, piv2 = np.zeros_like(K), np.zeros_like(piv)
    status_j = module.condense_jacobian(J, T, Dh, L, C, K2, piv2)
    K3 = module.rebordered(K, piv, 2.0 * C)
    W, ipiv, Lb = np.zeros((N, 2 * n, 3 * n + q)), np.zeros((N, n), dtype=np.int64), np.zeros((N, r, n))
    Mf, pivf = np.zeros((2 * n + q, 2 * n + q)), np.zeros(2 * n + q, dtype=np.int64)  # (step 0's window unused)
    Lint = B[0].copy()  # overwritten with the multipliers
    status_e = module.eliminate(K, Lint, B[1], B[2], W, ipiv, Lb, Mf, pivf)
    x = module.solve(K, piv, Lint, W, ipiv, Lb, Mf, pivf, b)
    y = module.solve_transposed(K, piv, Lint, W, ipiv, Lb, Mf, pivf, b)
    M = module.transfer_product(K, n)
    maps = module.interval_maps(K, n)
    return [A, K, piv, K2, piv2, K3, Lint, W, ipiv, Lb, Mf, pivf, x, y, M, maps,
            np.array([*status_a, *status_j, *status_e])]


@pytest.mark.parametrize("seed", [0, 1])
def test_the_built_kernels_are_numbas_bit_for_bit(aot, seed):
    assert sorted(compiled.SIGNATURES) == sorted(jit.__all__)  # every public kernel is built
    assert all(hasattr(aot, name) for name in compiled.SIGNATURES)
    for ours, numbas in zip(_run(aot, *_case(seed)), _run(jit, *_case(seed))):
        assert np.array_equal(ours, numbas)


def test_a_singular_block_is_a_status_in_the_built_kernels(aot):
    J, T, Dh, L, C, B, b = _case(2)
    A = aot.collocation_blocks(J, T, Dh, L)
    N, mn, width = A.shape
    n = width - mn
    A[1, :, n:mn] = 0.0  # interval 1's interior columns of zeros
    k = mn - n
    out = (np.empty((mn, k + 2 * n + C.shape[2], N)), np.empty((N, k), dtype=np.int64))
    assert aot.condense(A, C, *out) == jit.condense(A, C, *[np.empty_like(o) for o in out]) == (1, 0.0)


def test_the_kernels_are_chosen_by_the_environment(monkeypatch):
    monkeypatch.setenv(compiled.KERNELS_ENV, "jit")
    compiled.kernels.cache_clear()
    try:
        assert compiled.kernels() is jit
        monkeypatch.setenv(compiled.KERNELS_ENV, "fast")
        compiled.kernels.cache_clear()
        with pytest.raises(ValueError, match=compiled.KERNELS_ENV):
            compiled.kernels()
    finally:
        compiled.kernels.cache_clear()


def test_a_fresh_process_reaches_a_branchs_first_point_without_numba(aot, tmp_path):
    """With the module built and the wheel's generated code on disk (the first run writes it), a
    process that continues cycles from a Hopf point imports neither Numba nor SymPy."""
    code = ("import sys; from shimmylib.analyses import hopf, limit_cycles as lc; "
            "from shimmylib.models.paper import paper_params; p = paper_params(k_nl=0.0); "
            "b = lc.cycles_from_hopf(p, hopf.hopf_points(p)[0], (0.05, 40.0), 'test', max_steps=1); "
            "print(b.V.size, 'numba' in sys.modules, 'sympy' in sys.modules)")
    env = {**os.environ, "SHIMMYLIB_CACHE": str(tmp_path)}
    env.pop(compiled.KERNELS_ENV, None)
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            for _ in range(2)]
    assert [r.stdout.split()[-3:] for r in runs] == [["2", "False", "True"], ["2", "False", "False"]]


def test_numbas_cache_counts_as_warm_only_when_written_after_the_source(monkeypatch, tmp_path):
    """Where Numba's cache holds kernels compiled from the current source the first process uses
    them; an index older than the source (the kernels were edited since) is cold, and then the
    module is built instead."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not compiled._jit_cache_warm()
    index = tmp_path / "deep" / "kernels.condense_jacobian-200.py311.nbi"
    index.parent.mkdir()
    index.write_text("")
    edited = compiled._source().stat().st_mtime
    os.utime(index, (edited - 10, edited - 10))
    assert not compiled._jit_cache_warm()
    os.utime(index, (edited + 10, edited + 10))
    assert compiled._jit_cache_warm()
