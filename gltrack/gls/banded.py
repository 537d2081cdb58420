"""Structure-exploiting solver: the GLS system as a banded matrix, factored in O(n).

The system solved is exactly the one :func:`gltrack.gls.sparse.assemble` builds: the collocation
rows ``G`` (with the boundary conditions in place of the rows they replace) and the
constraints ``E``.  ``[G; E]`` is square and nonsingular for a well-posed problem, so the
constrained least-squares problem has zero residual and its solution is the solution of
the square system; the generic path finds it through the augmented optimality system, this
one solves the square system directly.

Structure.  Unknowns are time-major (``w = 2p + q`` values per sample), and the row of the
equation for signal ``s`` at sample ``k`` is put at position ``k w + s``: every row differentiates
its *own* signal over the stencil window, and couples to the other signals only at its own
sample, so with the centred stencil (``half = support // 2`` samples either side) the matrix
has lower and upper bandwidth ``bw = half * w``.  Only the first and last ``half`` samples
(one-sided stencils, and the boundary conditions placed at the samples of the rows they
replace) reach ``2 bw`` away.  The interior rows are the same for every sample (LTI model,
uniform grid), so the band is built by tiling one ``w``-row template.  A linear time-varying
model (``model.time_varying``) has one ``w``-row band per sample instead (``rows``), copied
into each chunk's band; the LTI path never builds it.

Factorisation.  LAPACK's banded LU with partial pivoting (``dgbtrf``), applied to the band
in chunks of samples: a chunk holds the ``bw`` rows left over by the previous chunk and the
new rows of its samples; ``dgbtrf`` of that ``m x (m + bw)`` band eliminates the chunk's
columns exactly as a factorisation of the whole matrix would (every row that has an entry
in them is present), then continues into ``bw`` columns it cannot finish; that last part
is undone (``P^-1 L22 U22``) to recover the left-over rows, which an orthogonal
transformation (a QL factorisation of their right half) makes fit the band of the next
chunk without widening it.  Only the chunk's upper factor (``kl + ku + 1`` values per row)
and its transformed right-hand side are kept for the back substitution.  The first and
last chunks are factored with the wider band their corner rows need.

Two-sided elimination (:class:`TwoSided`, from ``TWO_SIDED_FROM`` unknowns).  The same
chunked elimination runs from the start of the system and, on the system reversed (rows and
unknowns in the opposite order, :meth:`BandedSystem.reversed`: banded alike, with ``kl`` and
``ku`` exchanged), from its end.  Each half stops ``bw`` rows short of a middle block of
``2 bw + 2 w`` unknowns; the ``bw`` rows each half leaves over and the middle's own rows form
a small square system, solved densely (LU with partial pivoting), and each half's back
substitution starts from its values.  The halves share no data: they run in two threads
where :func:`~gltrack.gls.threads.set_threads` allows (the LAPACK calls release the GIL,
:mod:`~gltrack.gls.lapack_nogil`), each with half the budgets below (less
:data:`TWO_SIDED_RESERVE`).  Whether a system is eliminated one- or two-sided depends on its
size alone, never on the threads, so the result is the same bits with one thread or two.
(The middle's pivots take part in the smallest pivot: they are those of a twisted
factorisation, ``1 / |(K^-1)_ii|``, so a smaller one than the one-sided elimination shows is
still a lower bound of the condition number.)

Memory.  The upper factor costs up to ``(2 bw + 1)`` doubles per unknown (stored without its
superdiagonals that pivoting left zero, about ``4 bw / 3 + 1``); where the factors exceed
``STORE_BUDGET`` bytes, only the last chunks keep them and the others are factored again from
a checkpoint (their ``bw`` left-over rows) during the back substitution, so memory stays
bounded while time is at most about twice the factorisation.  Time and memory are linear
in ``n``.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from ..constants import BANDED_STORE_ENV
from ..core.model import model_matrices
from ..errors import IllPosedError, SolveError
from . import threads as _threads
from .discretise import input_equation_coeffs, kink_corrections, rest_conditions, stencil_tables
from .lapack_nogil import gbtrf, gbtrs
from .problem import TrackingProblem
from .threads import set_threads

__all__ = ["solve_banded", "solve_banded_system", "BandedSystem", "banded_system", "STORE_BUDGET",
           "CHUNK_SAMPLES", "Factors", "defect_correction", "FACTOR_BUDGET", "TwoSided",
           "TWO_SIDED_FROM", "set_threads"]

#: bytes of upper factors kept for the back substitution before chunks are recomputed (896 MiB:
#: a compile of n = 1e6 samples stays under 1.5 GB in all)
STORE_BUDGET = int(float(os.environ.get(BANDED_STORE_ENV, "896")) * 2**20)
#: the factors of solves up to this size stay allocated per thread for the next solve
POOL_BYTES = int(float(os.environ.get("GLTRACK_BANDED_POOL_MB", "256")) * 2**20)
#: rows per block of the residual product (bounds its temporary to about 4 MB)
MATVEC_ROWS = 8192
#: bytes a whole factorisation may take to be kept for further solves (:class:`Factors`);
#: beyond it the factor-and-solve sweep stores only upper factors (``STORE_BUDGET``)
FACTOR_BUDGET = int(float(os.environ.get("GLTRACK_BANDED_FACTOR_MB", "192")) * 2**20)
#: unknowns per chunk (about: ``CHUNK_UNKNOWNS // w`` samples; the last chunk takes the
#: remainder): fewer, larger chunks spend less on per-chunk work (measured best at 5-10 k)
CHUNK_UNKNOWNS = 10240
#: samples per chunk where set (tests); None: from ``CHUNK_UNKNOWNS``
CHUNK_SAMPLES: int | None = None
#: iterative refinement where the componentwise backward error exceeds this
REFINE_ABOVE = 1e-14
#: smallest lower bandwidth handed to dgbtrf (its blocked code needs kl > 32) where the band
#: is at least ``KL_PAD_FROM`` wide: padding a band of 30 to 33 is faster (0.82 s against 0.94 s
#: at n = 40 426, w = 10), padding 15 to 33 slower (0.26 s against 0.23 s, w = 5)
KL_MIN = 33
KL_PAD_FROM = 24
#: unknowns from which the system is eliminated from both ends towards the middle
#: (:class:`TwoSided`), the halves concurrently where two threads are allowed (:func:`set_threads`)
TWO_SIDED_FROM = 40960
#: bytes of the factor budget left to what two halves at once hold besides their factors (the
#: second thread's work arrays and malloc arena): measured 40-80 MB more peak at n = 1e6
TWO_SIDED_RESERVE = 64 * 2**20
#: a pivot below this (rows have unit norm, columns unit RMS) means the system is singular
PIVOT_TOL = 1e-13


@dataclass
class BandedSystem:
    """The scaled square system ``K y = f`` (``z = col_scale * y``) in band form.

    Rows are described per sample: ``interior`` (``w, 2 bw + 1``) holds the scaled
    row-band template of an interior sample (entry ``[r, bw + o]`` multiplies unknown
    ``P + o`` of the row at position ``P = k w + r``) and ``window`` the same rows acting on
    the stencil window ``y[(k - half) w : (k + half + 1) w]``; ``special`` maps each sample
    whose rows differ (one-sided stencils, boundary conditions) to its own
    ``(w, 4 bw + 1)`` row band (offsets ``-2 bw .. 2 bw``).
    """

    n: int
    w: int
    bw: int
    support: int
    interior: np.ndarray
    window: np.ndarray
    special: dict[int, np.ndarray]
    f: np.ndarray  # (n w,) scaled right-hand side, row positions
    col_scale: np.ndarray  # (w,) per signal
    #: time-varying model: the scaled row band of every sample, ``(n w, 2 bw + 1)``, and its
    #: window form ``(n, w, support w)`` (rows of special samples are overridden by ``special``)
    rows: np.ndarray | None = None
    windows: np.ndarray | None = None
    #: ``(n, w)`` weights of the rows (``K = diag(row_scale) G diag(col_scale)``, ``G`` unscaled)
    row_scale: np.ndarray | None = None

    def has_special(self, lo: int, hi: int) -> bool:
        """Whether any row at positions ``lo .. hi-1`` belongs to a special sample."""
        k_lo, k_hi = lo // self.w, (hi - 1) // self.w
        return any(k_lo <= k <= k_hi for k in self.special)

    def band(self, a: int, npend: int, m: int, ncol: int, kl: int, ku: int,
             out: np.ndarray | None = None) -> np.ndarray:
        """LAPACK band storage (``2 kl + ku + 1, ncol``, Fortran order) of the rows at
        positions ``a + npend .. a + m - 1`` (local rows ``npend .. m-1``) on the unknowns
        ``a .. a + ncol - 1``; local rows ``0 .. npend-1`` are left empty."""
        w, bw = self.w, self.bw
        L = 2 * kl + ku + 1
        offs = np.arange(-bw, bw + 1)
        if self.rows is None:
            # tile of w columns: ab[kl + ku - o, j] = interior[(j - o) % w, bw + o] (built once per band shape)
            tiles = self.__dict__.setdefault("_tiles", {})
            tile = tiles.get((kl, ku))
            if tile is None:
                tile = np.zeros((w, L))
                jj = np.arange(w)
                for o in offs:
                    tile[jj, kl + ku - o] = self.interior[(jj - o) % w, bw + o]
                tiles[(kl, ku)] = tile
        if out is None:
            out = np.empty((L, ncol), order="F")
        ab = out
        abT = ab.T  # (ncol, L), C order
        if self.rows is None:
            abT.reshape(ncol // w, w, L)[:] = tile[None]
        else:  # per-sample rows: ab[kl + ku - o, j] = rows[a + j - o, bw + o]
            N = self.n * w
            jj = np.arange(ncol)
            abT[:] = 0.0
            for o in offs:
                gi = a + jj - o
                ok = (gi >= 0) & (gi < N)
                abT[ok, kl + ku - o] = self.rows[gi[ok], bw + o]
        # rows outside local [npend, m): clear their interior entries
        for o in offs:
            r = kl + ku - o
            lo, hi = o, npend + o  # columns j = i + o for i < npend
            if hi > 0:
                abT[max(lo, 0):min(hi, ncol), r] = 0.0
            lo = m + o
            if lo < ncol:
                abT[max(lo, 0):, r] = 0.0
        # special samples whose rows fall in the chunk
        k_lo, k_hi = (a + npend) // w, (a + m - 1) // w
        for k, blk in self.special.items():
            if k < k_lo or k > k_hi:
                continue
            r0, r1 = max(k * w, a + npend), min((k + 1) * w, a + m)
            _put_rows(ab, kl, ku, r0 - a, blk[r0 - k * w:r1 - k * w], -2 * bw, ncol, clear=True)
        return ab

    def reversed(self) -> BandedSystem:
        """The same system with the order of its rows and of its unknowns reversed (row and
        unknown ``P`` become ``N - 1 - P``): banded alike, its lower and upper bands
        exchanged, so that an elimination from its start is one from this system's end
        (kept: the two-sided elimination uses it for every right-hand side)."""
        rev = self.__dict__.get("_reversed")
        if rev is None:
            n = self.n
            rev = BandedSystem(
                n, self.w, self.bw, self.support, self.interior[::-1, ::-1].copy(),
                self.window[::-1, ::-1].copy(), {n - 1 - k: b[::-1, ::-1].copy() for k, b in self.special.items()},
                self.f[::-1], self.col_scale[::-1].copy(),
                None if self.rows is None else self.rows[::-1, ::-1],
                None if self.windows is None else self.windows[::-1, ::-1, ::-1],
                None if self.row_scale is None else self.row_scale[::-1, ::-1])
            self.__dict__["_reversed"] = rev
        return rev

    def norm_inf(self) -> float:
        """``max_i sum_j |K_ij|``."""
        rows = [np.abs(self.interior).sum(axis=1).max()]
        if self.rows is not None:
            rows.append(np.abs(self.rows).sum(axis=1).max())
        rows += [np.abs(b).sum(axis=1).max() for b in self.special.values()]
        return float(max(rows))

    def matvec(self, y: np.ndarray, absolute: bool = False) -> np.ndarray:
        """``K y``, or with ``absolute`` ``|K| |y|`` (for componentwise backward errors)."""
        n, w, S = self.n, self.w, self.support
        half = S // 2
        N = n * w
        out = np.empty((n, w))
        if absolute:
            y = np.abs(y)
        win = np.lib.stride_tricks.sliding_window_view(y, S * w)[::w]
        if self.windows is None:
            wm = np.abs(self.window) if absolute else self.window
            # in blocks of rows: the product copies its strided operand (S w values per row)
            for lo in range(0, len(win), MATVEC_ROWS):
                out[half + lo:half + min(lo + MATVEC_ROWS, len(win))] = win[lo:lo + MATVEC_ROWS] @ wm.T
        else:
            wv = self.windows[half:n - half]
            out[half:n - half] = np.einsum("kc,krc->kr", win, np.abs(wv) if absolute else wv)
        for k, blk in self.special.items():
            P = np.arange(k * w, (k + 1) * w)
            cols = P[:, None] + np.arange(-2 * self.bw, 2 * self.bw + 1)[None, :]
            valid = (cols >= 0) & (cols < N)
            b = np.abs(blk) if absolute else blk
            out[k] = np.sum(np.where(valid, b * y[np.clip(cols, 0, N - 1)], 0.0), axis=1)
        return out.ravel()


def _put_rows(ab, kl, ku, i0, rows, o_lo, ncol, clear=False):
    """Write row-band ``rows`` (entry ``[t, u]`` at offset ``o_lo + u``) as local rows
    ``i0, i0+1, ...`` into the LAPACK band ``ab``; with ``clear``, first zero those rows'
    entries in the whole ``-kl .. ku`` range."""
    nr = rows.shape[0]
    i = i0 + np.arange(nr)[:, None]
    if clear:
        o = np.arange(-kl, ku + 1)[None, :]
        j = i + o
        ok = (j >= 0) & (j < ncol)
        ab[np.broadcast_to(kl + ku - o, j.shape)[ok], j[ok]] = 0.0
    o = o_lo + np.arange(rows.shape[1])[None, :]
    j = i + o
    nz = rows != 0.0
    ok = nz & (j >= 0) & (j < ncol) & (o >= -kl) & (o <= ku)
    if np.count_nonzero(ok) != np.count_nonzero(nz):  # pragma: no cover
        raise AssertionError("an entry falls outside the chunk band")
    ab[np.broadcast_to(kl + ku - o, j.shape)[ok], j[ok]] = rows[ok]


def _row_blocks(problem: TrackingProblem):
    """Unscaled row blocks of the system, per distinct sample.

    Returns ``(blocks, rhs_fix)`` where ``blocks[k]`` (``w x support*w``) holds the rows of
    sample ``k`` acting on the window ``z[st_k : st_k + support]`` (flattened time-major),
    for ``k`` in the special samples and ``k = None`` for the interior template, and
    ``rhs_fix`` maps ``(k, r)`` to the right-hand side of a boundary-condition row.
    ``is_bc[k]`` marks the rows of sample ``k`` that are boundary conditions (not ``G``).
    """
    model, ref = problem.model, problem.reference
    A, B, C = model.A, model.B, model.C
    p, q = model.p, model.q
    n, dt, S = ref.n, ref.dt, problem.support
    m = problem.m
    half = S // 2
    w = 2 * p + q
    coeffs = input_equation_coeffs(problem.mus)
    sgn = (-1) ** m
    tables = stencil_tables(S, dt, m)
    CtC = C.T @ C
    At, Bt = model_matrices(model, ref.t) if model.time_varying else (None, None)

    def block(k: int | None, A=A, B=B) -> np.ndarray:
        st = half if k is None else min(max(k - half, 0), n - S)
        kk = half if k is None else k
        pos = kk - st if k is not None else half
        blk = np.zeros((w, S, w))
        d1 = tables[1][pos]
        for i in range(p):
            blk[i, :, i] += d1
            blk[i, pos, :p] -= A[i]
            blk[i, pos, 2 * p:] -= B[i]
            blk[p + i, :, p + i] += d1
            blk[p + i, pos, :p] += CtC[i]
            blk[p + i, pos, p:2 * p] += A[:, i]
        du = np.zeros(S)
        for order in range(2 * m + 1):
            if coeffs[order] == 0.0:
                continue
            if order == 0:
                e0 = np.zeros(S)
                e0[pos] = 1.0
                du = du + coeffs[0] * e0
            else:
                du = du + coeffs[order] * tables[order][pos]
        for i in range(q):
            blk[2 * p + i, :, 2 * p + i] += du
            blk[2 * p + i, pos, p:2 * p] += sgn * B[:, i]
        return blk

    rc = rest_conditions(problem)
    x0, u0, xf, uf = rc.x0, rc.u0, rc.xf, rc.uf
    specials = sorted(set(range(0, half + 1)) | set(range(n - 1 - half, n)))
    blocks: dict = {None: block(None)}
    if At is not None:  # every sample's interior rows: the template without A, B, plus A(t_k), B(t_k)
        base = block(None, np.zeros_like(A), np.zeros_like(B))
        bv = np.broadcast_to(base, (n,) + base.shape).copy()
        bv[:, :p, half, :p] -= At
        bv[:, :p, half, 2 * p:] -= Bt
        bv[:, p:2 * p, half, p:2 * p] += np.transpose(At, (0, 2, 1))
        bv[:, 2 * p:, half, p:2 * p] += sgn * np.transpose(Bt, (0, 2, 1))
        blocks["varying"] = bv
    is_bc: dict[int, np.ndarray] = {}
    rhs_fix: dict[tuple[int, int], float] = {}
    for k in specials:
        blk = block(k) if At is None else block(k, At[k], Bt[k])
        bc = np.zeros(w, dtype=bool)
        st = min(max(k - half, 0), n - S)
        pos = k - st
        if k in (0, n - 1):  # x at rest
            xv = x0 if k == 0 else xf
            for i in range(p):
                blk[i] = 0.0
                blk[i, pos, i] = 1.0
                bc[i] = True
                rhs_fix[(k, i)] = xv[i]
        for side, kb, uv, row_of in ((0, 0, u0, 0), (1, n - 1, uf, S - 1)):
            order = k - kb if side == 0 else kb - k
            if not (order == 0 or order in rc.orders):
                continue
            for i in range(q):
                r = 2 * p + i
                blk[r] = 0.0
                if order == 0:
                    blk[r, pos, r] = 1.0
                    rhs_fix[(k, r)] = uv[i]
                else:  # D_order u at the end sample = 0 (window of that sample == this one)
                    blk[r, :, r] = tables[order][row_of]
                    rhs_fix[(k, r)] = 0.0
                bc[r] = True
        blocks[k] = blk
        is_bc[k] = bc
    return blocks, is_bc, rhs_fix, (x0, u0, xf, uf)


def banded_system(problem: TrackingProblem, kinks: np.ndarray | None = None) -> BandedSystem:
    """The scaled square system in band form (same rows, weights and scaling as
    :func:`gltrack.gls.sparse.assemble` and :func:`gltrack.gls.sparse.solve_sparse`);
    ``kinks``: :func:`~gltrack.gls.discretise.kink_corrections` of ``problem`` if known."""
    model, ref = problem.model, problem.reference
    p, q = model.p, model.q
    n, S = ref.n, problem.support
    half = S // 2
    w = 2 * p + q
    bw = half * w
    if n < problem.support:
        raise IllPosedError(f"the path has {n} samples, fewer than the stencil support {S}")
    if 2 * problem.m >= S:
        raise IllPosedError(f"support {S} is too short for derivative order {2 * problem.m} "
                            f"(needs support >= {2 * problem.m + 1})")
    blocks, is_bc, rhs_fix, _ = _row_blocks(problem)
    varying = blocks.pop("varying", None)
    specials = [k for k in blocks if k is not None]
    n_int = n - len(specials)

    # column scales: RMS over samples of the column norms of the unweighted G (E excluded)
    if varying is None:
        ssq = n_int * np.einsum("rjs,rjs->s", blocks[None], blocks[None])
    else:
        inner = varying[half:n - half]
        ssq = np.einsum("krjs,krjs->s", inner, inner)
    for k in specials:
        g = blocks[k][~is_bc[k]]
        ssq += np.einsum("rjs,rjs->s", g, g)
    per_signal = np.sqrt(ssq / n)
    per_signal[per_signal == 0] = 1.0
    col_scale = 1.0 / per_signal

    def to_band(k, blk, width):
        """(w, S, w) block of sample k -> (w, 2 width + 1) row band, scaled."""
        st = 0 if k is None else min(max(k - half, 0), n - S)
        kk = half if k is None else k
        sb = blk * col_scale[None, None, :]
        norm = np.sqrt(np.einsum("rjs,rjs->r", sb, sb))
        if not np.all(norm > 0):
            raise IllPosedError("an equation of the discretised problem is empty")
        sb = sb / norm[:, None, None]
        out = np.zeros((w, 2 * width + 1))
        # offset of each window entry from its row's own position k w + r
        off = (st - kk) * w + np.arange(S * w)[None, :] - np.arange(w)[:, None]
        inside = np.abs(off) <= width
        vals = sb.reshape(w, S * w)
        if np.any(vals[~inside]):  # pragma: no cover
            raise AssertionError("row outside the band")
        rr = np.broadcast_to(np.arange(w)[:, None], off.shape)
        out[rr[inside], width + off[inside]] = vals[inside]
        return out, 1.0 / norm, sb

    interior, rw_int, window = to_band(None, blocks[None], bw)
    rows = windows = None
    rw = np.broadcast_to(rw_int, (n, w))
    if varying is not None:
        rows, rw, windows = _varying_bands(varying, col_scale, half, bw)
    special = {}
    f = np.zeros((n, w))
    f[:, p:2 * p] = ref.xi @ model.C
    f += kink_corrections(problem, None, input_equation_coeffs(problem.mus)) if kinks is None else kinks
    for (k, r), v in rhs_fix.items():
        f[k, r] = v
    f *= rw
    row_scale = np.array(rw)
    for k in specials:
        band, rwk, _ = to_band(k, blocks[k], 2 * bw)
        special[k] = band
        f[k] = f[k] / rw[k] * rwk
        row_scale[k] = rwk
    return BandedSystem(n, w, bw, S, interior, window.reshape(w, S * w), special, f.ravel(),
                        col_scale, rows, windows, row_scale)


def _varying_bands(varying: np.ndarray, col_scale: np.ndarray, half: int, bw: int):
    """The interior rows of every sample (``(n, w, S, w)`` blocks on the centred window) ->
    scaled row bands ``(n w, 2 bw + 1)``, row weights ``(n, w)`` and windows ``(n, w, S w)``."""
    n, w, S, _ = varying.shape
    sb = varying * col_scale[None, None, None, :]
    norm = np.sqrt(np.einsum("krjs,krjs->kr", sb, sb))
    if not np.all(norm > 0):
        raise IllPosedError("an equation of the discretised problem is empty")
    sb = sb / norm[:, :, None, None]
    vals = sb.reshape(n, w, S * w)
    off = -half * w + np.arange(S * w)[None, :] - np.arange(w)[:, None]  # (w, S w)
    rows = np.zeros((n, w, 2 * bw + 1))
    inside = np.abs(off) <= bw
    rr = np.broadcast_to(np.arange(w)[:, None], off.shape)[inside]
    rows[:, rr, bw + off[inside]] = vals[:, inside]
    return rows.reshape(n * w, 2 * bw + 1), 1.0 / norm, vals


_local = threading.local()


def _workspace(name: str, rows: int, cols: int) -> np.ndarray:
    """A Fortran-order ``rows x cols`` work array, kept per thread between calls (fresh
    memory costs a page fault per 4 KiB on first touch, which at n ~ 700 is as much as
    the factorisation)."""
    cache = _local.__dict__.setdefault("ws", {})
    buf = cache.get(name)
    if buf is None or buf.shape[0] != rows or buf.shape[1] < cols:
        buf = np.zeros((rows, max(cols, 1)), order="F")
        cache[name] = buf
    return buf[:, :cols]


def _chunk_lu(sysm: BandedSystem, a: int, b: int, kl: int, ku: int, pend, last: bool, slot: str):
    """``dgbtrf`` of the chunk eliminating the unknowns ``a .. b-1`` (all to the end when
    ``last``), with the rows ``pend`` left by the previous chunk on top; returns
    ``(lu, ipiv, m, ncol, c, min_pivot)`` (``lu`` lives in the work array ``slot``)."""
    N, bw = sysm.n * sysm.w, sysm.bw
    npend = 0 if pend is None else pend.shape[0]
    row_hi = N if last else b + bw
    col_hi = N if last else b + 2 * bw
    m, ncol = row_hi - a, col_hi - a
    c = ncol if last else b - a
    kd = kl + ku
    ab = sysm.band(a, npend, m, ncol, kl, ku, _workspace(slot, 2 * kl + ku + 1, ncol))
    if npend:
        ip, jp = np.nonzero(pend)  # row i, unknown a + j
        ab[kd + ip - jp, jp] = pend[ip, jp]
    ipiv, info = gbtrf(ab, kl, ku, m, ncol)
    lu = ab
    if info < 0:  # pragma: no cover
        raise SolveError(f"dgbtrf: illegal argument {-info}")
    if 0 < info <= c:
        raise IllPosedError(
            "the discretised tracking problem is singular (zero pivot): the tracked outputs "
            "cannot be moved by the inputs, or the weights leave the input undetermined")
    return lu, ipiv, m, ncol, c, float(np.abs(lu[kd, :c]).min())


def _forward(lower: np.ndarray, kl: int, ipiv: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``L^-1 P rhs`` with a chunk's lower factor: its multipliers ``lower`` (``kl x m``, the rows
    below the diagonal of dgbtrf's band) and pivots (``dgbtrs`` with ``U = I``)."""
    m = lower.shape[1]
    L = _workspace("L%d" % kl, 2 * kl + 1, m)
    if L[kl, 0] != 1.0 or L[kl, m - 1] != 1.0:  # (a fresh work array: U = I)
        L[:kl] = 0.0
        L[kl] = 1.0
    L[kl + 1:] = lower
    return gbtrs(L, kl, 0, rhs, ipiv[:m])


def _check_pivot(min_piv: float) -> None:
    """Refuse a factorisation whose smallest relative pivot says the system is singular."""
    if min_piv < PIVOT_TOL:
        raise IllPosedError(
            "the discretised tracking problem is singular (pivot %.1e): the tracked "
            "outputs cannot be moved by the inputs, or the weights leave the input "
            "undetermined" % min_piv)


def _leftover(lu: np.ndarray, kd: int, c: int, m: int, ncol: int, bw: int) -> tuple[np.ndarray, np.ndarray]:
    """The rows ``c .. m-1`` left over by a chunk, fitted into the next chunk's band:
    ``(P2, Q^T)`` (rows ``P2``; their right-hand side is ``Q^T y[c:m]``)."""
    nc = ncol - c
    # dgbtrf went on eliminating columns c..m-1 among these rows, which only replaced them by
    # an equivalent set (unit lower triangular combinations, rhs alike).  They are U22
    # (row i: unknowns b+i .. b+2bw-1) with rhs y[c:m].
    nb = m - c
    ri = np.arange(nb)[:, None]
    cj = np.arange(nc)[None, :]
    dd = kd + ri - cj
    okx = (cj >= ri) & (dd >= 0)
    X = np.zeros((nb, nc))
    X[okx] = lu[dd[okx], np.broadcast_to(c + cj, dd.shape)[okx]]
    # fit them into the next chunk's band: orthogonal Q with Q^T X[:, bw:2bw] lower
    # triangular (a QL factorisation), so row i reaches unknown b + bw + i at most
    Qf, _ = np.linalg.qr(X[::-1, bw:2 * bw][:, ::-1])
    QT = Qf[::-1, ::-1].T
    P2 = QT @ X
    iu = np.triu_indices(nb, 1, bw)
    P2[iu[0], bw + iu[1]] = 0.0
    return P2, QT


def _factor_chunk(sysm: BandedSystem, a: int, b: int, kl: int, ku: int, pend, pend_rhs,
                  last: bool, slot: str, f: np.ndarray, y_known: np.ndarray | None = None):
    """Eliminate the unknowns ``a .. b-1`` (all unknowns to the end when ``last``).

    ``pend`` (``bw x 2bw``) and ``pend_rhs`` are the rows left by the previous chunk (entry
    ``[i, j]`` multiplies unknown ``a + j``; row ``i`` is zero beyond ``j = bw + i``).
    Returns ``(lu, coupling, y, next_pend, next_rhs, min_pivot)``: ``lu[:kl + ku + 1, :c]``
    is the chunk's upper factor in band storage (``lu`` lives in the work array ``slot``),
    ``coupling`` its block on the next ``2 bw`` unknowns, ``y`` the transformed
    right-hand side of its rows.  With ``y_known`` (the ``y`` of the first factorisation of
    this chunk: a refactorisation for the back substitution) the right-hand side and the
    left-over rows are not computed again (``next_pend``, ``next_rhs`` are None).
    """
    lu, ipiv, m, ncol, c, min_piv = _chunk_lu(sysm, a, b, kl, ku, pend, last, slot)
    kd = kl + ku
    if y_known is not None:
        return lu, _coupling(lu, kd, c, ncol), y_known, None, None, min_piv
    rhs = f[a:a + m].copy()
    if pend is not None and pend.shape[0]:
        rhs[:pend.shape[0]] = pend_rhs
    y = _forward(lu[kd + 1:kd + 1 + kl, :m], kl, ipiv, rhs)
    if last:
        return lu, None, y, None, None, min_piv
    P2, QT = _leftover(lu, kd, c, m, ncol, sysm.bw)
    return lu, _coupling(lu, kd, c, ncol), y[:c], P2, QT @ y[c:m], min_piv


def _zero_rows(band: np.ndarray) -> int:
    """How many leading rows of ``band`` are all zero (at most all but the last)."""
    top = 0
    while top < band.shape[0] - 1 and not band[top].any():
        top += 1
    return top


def _coupling(lu: np.ndarray, kd: int, c: int, ncol: int) -> np.ndarray:
    """The block of the chunk's last U rows on the next ``ncol - c`` unknowns."""
    rows_c = np.arange(max(0, c - kd), c)
    cols_c = np.arange(c, ncol)
    d = kd + rows_c[:, None] - cols_c[None, :]
    okc = d >= 0
    coup = np.zeros((len(rows_c), ncol - c))
    coup[okc] = lu[d[okc], np.broadcast_to(cols_c, d.shape)[okc]]
    return coup


def _plan(n: int, w: int, bw: int, S: int):
    """Chunks ``[(a, b, kl, ku)]`` (unknown indices ``a .. b-1`` eliminated); the last runs
    to the end.  The interior band is ``(bw, bw)``; the first chunk holds the start corner
    (``ku = 2 bw``), the last the end corner (``kl = 2 bw``).  A ``kl`` of at least
    ``KL_PAD_FROM`` is padded to ``KL_MIN``: LAPACK's ``dgbtrf`` uses its blocked (level-3)
    code only for ``kl > 32``.
    """
    edge = 4 * S  # samples in the first and in the last chunk
    if n < 3 * edge:
        return [(0, n * w, _padded(2 * bw), 2 * bw)]
    last_start = n - edge
    assert last_start <= n - 1 - 3 * (S // 2)
    return _half_plan(last_start, w, bw, S) + [(last_start * w, n * w, _padded(2 * bw), bw)]


def _padded(kl: int) -> int:
    """``kl`` as handed to dgbtrf (:data:`KL_PAD_FROM`, :data:`KL_MIN`)."""
    return max(kl, KL_MIN) if kl >= KL_PAD_FROM else kl


def _usolve(lu, kd: int, c: int, rhs: np.ndarray) -> np.ndarray:
    """Solve with the upper band factor ``lu[:kd + 1, :c]`` (dgbtrs with ``kl = 0``)."""
    return gbtrs(lu[:, :c], 0, kd, rhs, _ONES_IPIV(c))


def _ONES_IPIV(c: int) -> np.ndarray:
    piv = _local.__dict__.get("ipiv")
    if piv is None or len(piv) < c:
        piv = np.arange(1, c + 1, dtype=np.intc)
        _local.ipiv = piv
    return piv[:c]


def _store(name: str, rows: int, cols: int, pooled: bool) -> np.ndarray:
    """Storage for the upper factor of a chunk: from the per-thread pool (reused by the
    next solve, no fresh pages) when the factors kept in all fit ``POOL_BYTES``."""
    if pooled:
        return _workspace(name, rows, cols)
    return np.empty((rows, cols), order="F")


def release_workspace() -> None:
    """Drop this thread's work arrays and pooled factor storage."""
    _local.__dict__.pop("ws", None)


class TwoSided(NamedTuple):
    """The plan of a two-sided elimination: the chunks of the first half (``front``, on the
    system as it is) and of the second (``back``, on the system reversed,
    :meth:`BandedSystem.reversed`), none of them a last chunk, and the unknowns
    ``c1 .. c2 - 1`` between them, solved as one small dense system."""

    front: list
    back: list
    c1: int
    c2: int


def _half_plan(k: int, w: int, bw: int, S: int) -> list:
    """The chunks eliminating the first ``k`` samples' unknowns, all of them leaving rows
    over: the start corner (``ku = 2 bw``), then interior chunks."""
    edge = 4 * S
    klm = _padded(bw)
    per_chunk = CHUNK_SAMPLES or max(64, CHUNK_UNKNOWNS // w)
    nmid = max(1, int(round((k - edge) / per_chunk)))
    cuts = [0] + [edge + ((k - edge) * i) // nmid for i in range(nmid + 1)]
    return [(cuts[i] * w, cuts[i + 1] * w, klm, 2 * bw if i == 0 else bw) for i in range(len(cuts) - 1)]


def _plan_for(sysm: BandedSystem):
    """The elimination of ``sysm``: one-sided (:func:`_plan`) up to ``TWO_SIDED_FROM``
    unknowns, two-sided (:class:`TwoSided`) beyond.  The choice depends on the size alone,
    never on the threads at hand, so that a compile gives the same bits on any machine."""
    n, w, bw, S = sysm.n, sysm.w, sysm.bw, sysm.support
    edge = 4 * S
    n_mid = 2 * (S // 2) + 2  # its rows reach neither half's unknowns: 2 bw + 2 w unknowns
    k1 = (n - n_mid) // 2
    if n * w < TWO_SIDED_FROM or k1 < 3 * edge:
        return _plan(n, w, bw, S)
    k2 = n - n_mid - k1
    return TwoSided(_half_plan(k1, w, bw, S), _half_plan(k2, w, bw, S), k1 * w, (k1 + n_mid) * w)


def _half_sweep(sysm: BandedSystem, plan, f: np.ndarray, budget: int, tag: str):
    """The factor-and-solve sweep over ``plan``, chunks that all leave rows over, as a
    generator: it first yields ``(pend, pend_rhs, min_pivot)``, the rows left over at its
    end (on the ``2 bw`` unknowns after it) and their right-hand side; it is then sent the
    solution vector (a view whose first ``end + 2 bw`` values are this half's unknowns and,
    already filled, those ``2 bw``), fills in the unknowns it eliminated and yields the number
    of chunks it factored again.  ``tag`` names its work arrays (two halves can run in one thread).

    The upper factors are kept for the back substitution up to ``budget`` bytes: each is
    stored without its leading all-zero superdiagonals (partial pivoting fills about 40 of
    the ``kl + ku`` the band allows), and when the budget is full the earliest kept factor
    is dropped, so the factors kept are the last ones that fit; a dropped chunk is factored
    again from its checkpoint (the rows the previous chunk left over) during the back
    substitution."""
    bw = sysm.bw
    nchunks = len(plan)
    est = sum((min(kl, bw) + ku + 1) * (b - a) * 8 for (a, b, kl, ku) in plan[:-1])
    pooled = est <= min(POOL_BYTES, budget)
    if not pooled:  # do not hold on to a large pool
        cache = _local.__dict__.get("ws", {})
        for k in [k for k in cache if k.startswith(tag + "U")]:
            del cache[k]
    stored: dict[int, tuple] = {}
    kept_bytes = 0
    first_kept = 0  # chunks before this one were dropped (or never kept)
    keep_from = None  # chunks before this one are not kept (set at the first interior chunk)
    checkpoints: dict[int, tuple] = {}
    known_y: dict[int, np.ndarray] = {}  # y of the chunks whose factors are not kept
    pend = pend_rhs = None
    min_piv = np.inf
    for i, (a, b, kl, ku) in enumerate(plan):
        if i < nchunks - 1:
            checkpoints[i] = (pend, pend_rhs)
        lu, coup, yv, pend, pend_rhs, mp = _factor_chunk(sysm, a, b, kl, ku, pend, pend_rhs,
                                                         False, "%sab%d" % (tag, i % 2), f)
        min_piv = min(min_piv, mp)
        _check_pivot(min_piv)
        c = b - a
        if i == nchunks - 1:
            stored[i] = (lu, coup, yv, kl + ku)  # still in its work array for the backward pass
            continue
        # U's rows reach at most bw + ku past the diagonal (kl may be padded); the
        # farthest superdiagonals are zero in practice: keep from the first nonzero one
        kt = min(kl, bw) + ku
        band = lu[kl + ku - kt:kl + ku + 1, :c]
        top = _zero_rows(band)
        kt -= top
        size = (kt + 1) * c * 8
        if keep_from is None and i >= 1:
            # the factors to come are as wide as this interior one: keep the last that fit
            keep_from = _keep_from(plan, kt + 1, budget, 1)
            for j in [j for j in stored if j < keep_from]:  # chunk 0: refactored instead
                old = stored.pop(j)
                kept_bytes -= old[0].nbytes
                known_y[j] = old[2]
        if size > budget or (keep_from is not None and i < keep_from):
            known_y[i] = yv  # refactored for the back substitution: its y is known
            continue
        Us = _store("%sU%d" % (tag, i), kt + 1, c, pooled)
        Us[:] = band[top:]
        stored[i] = (Us, coup, yv, kt)
        kept_bytes += size
        while kept_bytes > budget:  # drop the earliest kept factors
            while first_kept not in stored:
                first_kept += 1
            old = stored.pop(first_kept)
            kept_bytes -= old[0].nbytes
            known_y[first_kept] = old[2]
    y = yield pend, pend_rhs, min_piv  # the solution's first end + 2 bw values, the last 2 bw known
    recomputed = 0
    for i in range(nchunks - 1, -1, -1):
        a, b, kl, ku = plan[i]
        if i in stored:
            lu, coup, yv, kt = stored.pop(i)
        else:
            pin, pin_rhs = checkpoints.pop(i)
            lu, coup, yv, *_ = _factor_chunk(sysm, a, b, kl, ku, pin, pin_rhs, False, tag + "ab0", f,
                                             y_known=known_y.pop(i, None))
            kt = kl + ku
            recomputed += 1
        c = b - a
        rhs = yv.copy()
        rhs[c - coup.shape[0]:] -= coup @ y[b:b + coup.shape[1]]
        y[a:b] = _usolve(lu, kt, c, rhs)
    yield recomputed


def _pass(sysm: BandedSystem, plan, f: np.ndarray, budget: int) -> tuple[np.ndarray, float, int]:
    """One factor-and-solve sweep for the right-hand side ``f``: returns ``(y, min_pivot,
    recomputed)``.  With a :class:`TwoSided` plan the two halves are eliminated concurrently
    (:func:`~gltrack.gls.threads.both`), each with half the budget less :data:`TWO_SIDED_RESERVE`."""
    N, bw = sysm.n * sysm.w, sysm.bw
    if isinstance(plan, TwoSided):
        half = max(budget - TWO_SIDED_RESERVE, 0) // 2
        front = _half_sweep(sysm, plan.front, f, half, "f")
        back = _half_sweep(sysm.reversed(), plan.back, f[::-1], half, "r")
        (p1, r1, mp1), (p2, r2, mp2) = _threads.both(lambda: next(front), lambda: next(back))
        mid = _Middle(sysm, plan.c1, plan.c2, p1, p2)
        min_piv = min(mp1, mp2, mid.min_pivot)
        _check_pivot(min_piv)
        y = np.empty(N)
        y[plan.c1:plan.c2] = mid.solve(r1, f[plan.c1 + bw:plan.c2 - bw], r2)
        n1, n2 = _threads.both(lambda: front.send(y), lambda: back.send(y[::-1]))
        recomputed = n1 + n2
    else:
        sweep = _half_sweep(sysm, plan[:-1], f, budget, "")
        pend, pend_rhs, min_piv = next(sweep)
        a, b, kl, ku = plan[-1]
        lu, _, yv, _, _, mp = _factor_chunk(sysm, a, b, kl, ku, pend, pend_rhs, True, "last", f)
        min_piv = min(min_piv, mp)
        _check_pivot(min_piv)
        y = np.empty(N)
        y[a:] = _usolve(lu, kl + ku, N - a, yv)
        recomputed = sweep.send(y)
    if not np.all(np.isfinite(y)):
        raise SolveError("the banded solve produced non-finite values")
    return y, min_piv, recomputed


class _Middle:
    """The unknowns between the two halves of a two-sided elimination, ``c1 .. c2 - 1``:
    their rows are the ``bw`` left over by each half and the system's own rows
    ``c1 + bw .. c2 - bw - 1``, a small dense square system (LU with partial pivoting)."""

    def __init__(self, sysm: BandedSystem, c1: int, c2: int, pend1: np.ndarray, pend2: np.ndarray):
        bw, M = sysm.bw, c2 - c1
        K = np.zeros((M, M))
        K[:bw, :2 * bw] = pend1
        K[M - bw:, M - 2 * bw:] = pend2[:, ::-1]  # the reversed half's unknowns c2 - 1, c2 - 2, ...
        kl = ku = bw
        ab = sysm.band(c1, bw, M - bw, M, kl, ku)
        i = np.arange(bw, M - bw)[:, None]
        j = i + np.arange(-bw, bw + 1)[None, :]
        K[i, j] = ab[kl + ku + i - j, j]
        self.lu = lu_factor(K, check_finite=False)
        self.min_pivot = float(np.abs(np.diag(self.lu[0])).min())

    def solve(self, r1: np.ndarray, rows: np.ndarray, r2: np.ndarray) -> np.ndarray:
        return lu_solve(self.lu, np.concatenate([r1, rows, r2]), check_finite=False)


class _Chunk(NamedTuple):
    """One chunk of a kept factorisation (:class:`Factors`)."""

    a: int  # its first unknown
    m: int  # rows (the left-over rows of the previous chunk first)
    c: int  # unknowns it eliminates
    kl: int
    npend: int  # left-over rows of the previous chunk
    lower: np.ndarray  # (kl, m) multipliers of the lower factor
    ipiv: np.ndarray
    upper: np.ndarray  # (kt + 1, c) upper factor, band storage without its all-zero superdiagonals
    kt: int
    coupling: np.ndarray | None  # the upper factor's block on the next chunk's unknowns (None: last)
    QT: np.ndarray | None  # the transformation of the rows left over (None: last)


def _factor_chunks(sysm: BandedSystem, plan, last: bool, slot: str):
    """The chunks of ``plan`` factored and kept (:class:`_Chunk`); with ``last`` its final chunk
    runs to the end, else it leaves rows over.  Returns ``(chunks, pend, min_pivot)``."""
    chunks: list[_Chunk] = []
    min_piv = np.inf
    pend = None
    for i, (a, b, kl, ku) in enumerate(plan):
        end = last and i == len(plan) - 1
        lu, ipiv, m, ncol, c, mp = _chunk_lu(sysm, a, b, kl, ku, pend, end, "last" if end else slot)
        min_piv = min(min_piv, mp)
        _check_pivot(min_piv)
        kd = kl + ku
        band = lu[:kd + 1, :c]
        top = _zero_rows(band)  # leading all-zero superdiagonals are not kept
        npend = 0 if pend is None else pend.shape[0]
        coup = QT = None
        if not end:
            coup = _coupling(lu, kd, c, ncol)
            pend, QT = _leftover(lu, kd, c, m, ncol, sysm.bw)
        chunks.append(_Chunk(a, m, c, kl, npend, np.array(lu[kd + 1:kd + 1 + kl, :m], order="F"),
                             ipiv[:m].copy(), np.array(band[top:], order="F"), kd - top, coup, QT))
    return chunks, pend, min_piv


def _forward_chunks(chunks: list[_Chunk], f: np.ndarray):
    """The forward sweep over kept chunks: ``(ys, pend_rhs)``, each chunk's transformed
    right-hand side and that of the rows left over at the end."""
    ys = []
    pend_rhs = None
    for ch in chunks:
        rhs = f[ch.a:ch.a + ch.m].copy()
        if ch.npend:
            rhs[:ch.npend] = pend_rhs
        y = _forward(ch.lower, ch.kl, ch.ipiv, rhs)
        if ch.QT is None:
            ys.append(y)
        else:
            ys.append(y[:ch.c])
            pend_rhs = ch.QT @ y[ch.c:ch.m]
    return ys, pend_rhs


def _back_chunks(chunks: list[_Chunk], ys, tail: np.ndarray | None) -> np.ndarray:
    """The back substitution over kept chunks, given the values ``tail`` of the unknowns
    after them (None where the last chunk runs to the end)."""
    end = chunks[-1].a + chunks[-1].c if chunks else 0
    out = np.empty(end + (0 if tail is None else len(tail)))
    if tail is not None:
        out[end:] = tail
    for ch, yv in zip(chunks[::-1], ys[::-1]):
        if ch.coupling is not None:
            b = ch.a + ch.c
            yv = yv.copy()
            yv[ch.c - ch.coupling.shape[0]:] -= ch.coupling @ out[b:b + ch.coupling.shape[1]]
        out[ch.a:ch.a + ch.c] = _usolve(ch.upper, ch.kt, ch.c, yv)
    return out[:end]


class Factors:
    """The whole factorisation of a :class:`BandedSystem`, kept for further right-hand sides:
    per chunk the lower factor and pivots (the forward sweep), the orthogonal transformation
    of its left-over rows and the upper factor with its coupling (the back substitution);
    for a :class:`TwoSided` plan the chunks of both halves and the middle's dense LU.
    Built where it fits :data:`FACTOR_BUDGET`; a solve then costs two triangular sweeps
    instead of a factorisation, which makes iterative refinement and the defect correction of
    the error estimate (:func:`defect_correction`) cheap."""

    def __init__(self, sysm: BandedSystem, plan):
        self.sysm, self.plan = sysm, plan
        self.middle = None
        if isinstance(plan, TwoSided):
            rsys = sysm.reversed()
            (self.chunks, p1, m1), (self.rchunks, p2, m2) = _threads.both(
                lambda: _factor_chunks(sysm, plan.front, False, "fab0"),
                lambda: _factor_chunks(rsys, plan.back, False, "rab0"))
            self.middle = _Middle(sysm, plan.c1, plan.c2, p1, p2)
            self.min_pivot = min(m1, m2, self.middle.min_pivot)
            _check_pivot(self.min_pivot)
        else:
            self.chunks, _, self.min_pivot = _factor_chunks(sysm, plan, True, "ab0")
            self.rchunks = []

    def solve(self, f: np.ndarray) -> np.ndarray:
        """``K^-1 f`` (scaled unknowns ``y``)."""
        if self.middle is None:
            out = _back_chunks(self.chunks, _forward_chunks(self.chunks, f)[0], None)
        else:
            plan, bw = self.plan, self.sysm.bw
            (ys1, r1), (ys2, r2) = _threads.both(lambda: _forward_chunks(self.chunks, f),
                                         lambda: _forward_chunks(self.rchunks, f[::-1]))
            ym = self.middle.solve(r1, f[plan.c1 + bw:plan.c2 - bw], r2)
            y1, y2 = _threads.both(lambda: _back_chunks(self.chunks, ys1, ym[:2 * bw]),
                           lambda: _back_chunks(self.rchunks, ys2, ym[::-1][:2 * bw]))
            out = np.concatenate([y1, ym, y2[::-1]])
        if not np.all(np.isfinite(out)):
            raise SolveError("the banded solve produced non-finite values")
        return out


def factor_bytes(sysm: BandedSystem, plan) -> int:
    """About the bytes :class:`Factors` keeps for ``sysm`` (upper factors at their full band)."""
    if isinstance(plan, TwoSided):
        return sum((kl + min(kl, sysm.bw) + ku + 1) * (b - a) * 8 for (a, b, kl, ku) in plan.front + plan.back)
    return sum((kl + (2 * sysm.bw if i == len(plan) - 1 else min(kl, sysm.bw)) + ku + 1) * (b - a) * 8
               for i, (a, b, kl, ku) in enumerate(plan))


def _keep_from(plan, rows: int, budget: int, held: int = 2) -> int:
    """The first chunk whose factor is kept: the last chunks (not the final ``held``, which
    keep theirs in their work arrays) whose ``rows x columns`` factors fit ``budget`` bytes."""
    keep, total = len(plan) - held, 0
    for j in range(len(plan) - held - 1, -1, -1):
        total += rows * (plan[j][1] - plan[j][0]) * 8
        if total > budget:
            break
        keep = j
    return keep


def solve_banded(problem: TrackingProblem, kinks: np.ndarray | None = None,
                 estimate_support: int | None = None) -> tuple[np.ndarray, dict[str, float]]:
    """Solve the GLS system with the chunked banded LU (see the module docstring).

    Returns ``z`` (time-major ``[x, lambda, u]`` per sample) and solver figures: the relative
    residual of the scaled square system, the smallest pivot, the chunk counts and the
    number of refinement steps.  Where the residual exceeds ``REFINE_ABOVE`` (an
    ill-conditioned system: high derivative orders, long stencils) iterative refinement is
    applied (a second sweep, or, with the factors kept, two triangular solves).

    ``estimate_support``: also run :func:`defect_correction` towards the solution with that
    stencil support, where the factors are kept; its figures join the returned ones
    (``defect_u_change``: the largest change of the inputs, ``defect_u_second``: that of a
    second step, ``defect_support``).
    """
    sysm = banded_system(problem, kinks)
    z, info, factors = _solve_system(sysm)
    if estimate_support is not None and factors is not None:
        other = banded_system(replace(problem, support=estimate_support))
        first, second = defect_correction(factors, sysm, other, z, slice(2 * problem.model.p, None))
        info.update(defect_u_change=first, defect_u_second=second, defect_support=float(estimate_support))
    return z, info


def defect_correction(factors: Factors, sysm: BandedSystem, other: BandedSystem, z: np.ndarray,
                      watch: slice) -> tuple[float, float]:
    """How much the solution changes from ``sysm``'s (``z``) to ``other``'s (the same
    equations with another stencil support), by defect correction with ``sysm``'s kept
    factors: one step ::

        dz = C K^-1 R (h' - G' z)

    (``G' z = h'`` the other system unscaled, ``K = R G C`` this one scaled) is the change to
    first order: the two discretisations differ by their truncation errors, so the step
    misses the change only by ``K^-1 (G' - G) dz``, second order in them.  Returns the
    largest ``|dz|`` of the signals ``watch`` (columns of a sample's ``w``) and that of a
    second step (what the first one missed, where the iteration contracts: a check, not a
    refinement; on stencils that differ by O(1) on the fastest modes the iteration does not
    converge to ``other``'s solution, and its later steps grow from roundoff).  A step costs a
    residual product and two triangular sweeps instead of a factorisation."""
    n, w = sysm.n, sysm.w
    cs, cs2 = np.tile(sysm.col_scale, n), np.tile(other.col_scale, n)
    rw, rw2 = sysm.row_scale.ravel(), other.row_scale.ravel()
    sizes = []
    for _ in range(2):
        rho = (other.f - other.matvec(z / cs2)) / rw2  # the other system's unscaled residual
        dz = cs * factors.solve(rw * rho)
        z = z + dz
        sizes.append(float(np.abs(dz.reshape(n, w)[:, watch]).max()) if n else 0.0)
    return sizes[0], sizes[1]


def solve_banded_system(sysm: BandedSystem) -> tuple[np.ndarray, dict[str, float]]:
    """Factor and solve an assembled :class:`BandedSystem` (see :func:`solve_banded`)."""
    z, info, _ = _solve_system(sysm)
    return z, info


def _solve_system(sysm: BandedSystem) -> tuple[np.ndarray, dict[str, float], Factors | None]:
    n, w = sysm.n, sysm.w
    plan = _plan_for(sysm)
    nchunks = len(plan.front) + len(plan.back) + 1 if isinstance(plan, TwoSided) else len(plan)
    fnorm = max(np.linalg.norm(sysm.f), 1e-300)
    knorm = sysm.norm_inf()
    af = np.abs(sysm.f)
    afmax = float(af.max()) if len(af) else 0.0

    def figures(y):
        r = sysm.matvec(y)
        np.subtract(sysm.f, r, out=r)
        rmax = max(r.max(), -r.min()) if len(r) else 0.0
        back = rmax / (knorm * max(y.max(), -y.min()) + afmax)
        # componentwise (Oettli-Prager): the small signals (co-states) are accurate only if it
        # is small; in place, a long system holds one temporary beside r
        size = sysm.matvec(y, absolute=True)
        size += af
        np.maximum(size, 1e-300, out=size)
        np.divide(np.abs(r), size, out=size)
        return r, float(np.linalg.norm(r) / fnorm), float(back), float(size.max())

    factors = None
    recomputed = 0
    if factor_bytes(sysm, plan) <= FACTOR_BUDGET:
        factors = Factors(sysm, plan)
        min_piv = factors.min_pivot
        y = factors.solve(sysm.f)

        def again(r):
            return factors.solve(r)
    else:
        y, min_piv, recomputed = _pass(sysm, plan, sysm.f, STORE_BUDGET)

        def again(r):
            return _pass(sysm, plan, r, STORE_BUDGET)[0]
    res, res_rel, back, comp = figures(y)
    steps = 0
    # LU with partial pivoting is normwise backward stable; a componentwise backward error
    # above REFINE_ABOVE (signals of very different sizes in one row) is cured by iterative
    # refinement in working precision (Skeel 1980): at most two more solves
    while comp > REFINE_ABOVE and steps < 2:
        dy = again(res)
        r2, rr2, b2, c2 = figures(y + dy)
        if not c2 < comp:
            break
        y, res, res_rel, back, comp, steps = y + dy, r2, rr2, b2, c2, steps + 1
    info = {
        "lsq_residual_rel": res_rel,  # same key as the sparse path: the acceptance checks read it
        # conditioning indicator: reciprocal of the smallest relative pivot (rows have unit
        # norm), a lower bound of the condition number (the sparse path gives a 1-norm estimate)
        "condition_estimate": float(1.0 / max(min_piv, 1e-300)),
        "backward_error": back,
        "backward_error_componentwise": comp,
        "min_pivot": float(min_piv),
        "chunks": float(nchunks),
        "recomputed_chunks": float(recomputed),
        "refinement_steps": float(steps),
    }
    z = (y.reshape(n, w) * sysm.col_scale[None, :]).ravel()
    return z, info, factors
