"""Compiled kernels of :mod:`pplc.mic`: minepy's ApproxMaxMI, same numbers, faster.

Everything here is compiled by numba (``cache=True``, ``nogil=True``, no fast-math) and
works on plain integer and float arrays prepared by :mod:`pplc.mic`; nothing here checks
its inputs. The numbers are minepy 1.2.6's (``libmine/mine.c``): the same partitions, the
same entropy formulas evaluated with the same floating-point operations in the same order
(per entry), the same normalisation, the same ``NaN`` behaviour on constant inputs.

Contents, bottom-up:

* exact arithmetic: :func:`_fmax` and :func:`_fma` (LLVM intrinsics) and :func:`_qdiv`
  (correctly rounded integer division without the divider; proof in its docstring);
* partitions: :func:`_tie_runs`, :func:`_equipartition_runs` (``EquipartitionYAxis``),
  :func:`_equipartitions` (all row counts of one axis at once);
* ``OptimizeXAxis`` (:func:`_optimize_x_axis`) and its inner loops;
* one orientation of the characteristic matrix (:func:`_half_matrix`: clumps,
  superclumps, cumulative histogram, ``OptimizeXAxis`` per row count), the merge of the
  two orientations (:func:`_combine`) and one channel against a prepared target
  (:func:`_pair`).

What was changed for speed
--------------------------
minepy spends nearly all of its time in ``OptimizeXAxis``: a triple loop over
``l ≤ nx``, ``t ≤ p``, ``s ≤ t`` with ``p`` up to ``c·(nx+1)`` superclumps (≈ 4,500 at
n = 43,200, alpha 0.6, c 15), reading the ``HP2Q[s][t]`` table down a column (one cache
line per element), dividing twice per element and branching on the running maximum;
then the same for the other orientation.  These kernels keep every value but

* hoist what depends on ``(s, t)`` alone out of the loop over ``l``: ``c_s/c_t`` and
  ``((c_t-c_s)/c_t)·HP2Q[s][t]`` are formed once per ``(s, t)`` (the same operations on the
  same operands, hence the same roundings) instead of once per ``(s, t, l)``;
* process the superclump boundaries ``t`` in blocks of 16 whose rows of those tables stay
  in cache while every column count ``l`` sweeps over them, with ``I[·][l-1] - H(Q)`` stored
  contiguously, so the inner loop is a unit-stride multiply, subtract and maximum, run for
  four ``t`` at once;
* take a plain maximum instead of "keep the first strictly larger ``F``": every ``F`` it
  could keep is the same number, so the result is unchanged, and the loop vectorises (the
  maximum is ``llvm.maxnum`` with no-NaN / no-signed-zero flags on that one call; no NaN
  reaches it and the sign of a zero maximum cannot reach a score);
* build ``HP2Q[·][t]`` and the two-column entropies of Algorithm 2 (line 5) for all ``s`` at
  once, row by row of the cumulative histogram (so each entry is summed in minepy's
  order), sharing one look-up of ``log(count)`` between them; logarithms of integer counts
  come from a table filled by the C library's own ``log`` (through ``math.log``, see
  ``pplc.mic._logs_upto``), as in minepy;
* replace the divisions of integer counts by one of them (``a / b``) with a reciprocal and
  an FMA correction step (:func:`_qdiv`) that returns the correctly rounded quotient, i.e.
  the very double that IEEE division gives (proved in its docstring for b < 2**48, checked
  exhaustively for all 0 ≤ a ≤ b ≤ 180,000 and in the tests); the divider was the
  bottleneck of those tables;
* work on runs of tied values instead of single points for the partitions, so that what
  depends on the target alone (sort order, tie runs, its equipartitions) can be computed
  once and reused across the channels of :func:`pplc.mic.mic_many`; the kernels release
  the GIL, so that function can spread channels over threads.

For a reviewer
--------------
Bit-for-bit agreement with minepy rests on three places above all: :func:`_qdiv` (the
proof), the ``nnan nsz`` flags of :func:`_fmax` (why they cannot change a score), and the
order of summation in :func:`_optimize_x_axis` (rows of ``Q`` outermost, as minepy). The
tests compare with minepy itself (``tests/test_mic.py``).

All kernels, the intrinsics included, live in this one file on purpose: numba's on-disk
cache (``cache=True``) is invalidated by a change to the file that defines a function,
not by a change to a function it calls from another file, so splitting the arithmetic off
would let an edit there be masked by stale cached callers.
"""

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import cgutils
from numba.extending import intrinsic

_DBL_MAX = np.finfo(np.float64).max
_T_BLOCK = 16  # superclump boundaries t processed together in OptimizeXAxis

_jit = nb.njit(cache=True, nogil=True, error_model="numpy", fastmath=False)


# ---------------------------------------------------------------------------
# exact arithmetic
# ---------------------------------------------------------------------------
@intrinsic
def _fmax(typingctx, a, b):
    """max(a, b) of two non-NaN doubles as ``llvm.maxnum`` (lets the max-reduction vectorise).

    The flags ``nnan nsz`` sit on this one call only: the operands are never NaN here, and
    the sign of a zero maximum never reaches a result (``H(Q) + ±0`` is ``H(Q)`` unless
    ``H(Q) = 0``, where minepy's score is 0/0 = NaN either way). The arithmetic around it
    keeps strict IEEE semantics.
    """
    sig = nb.types.float64(nb.types.float64, nb.types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType(), ir.DoubleType()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.maxnum.f64")
        return builder.call(fn, args, fastmath=("nnan", "nsz"))

    return sig, codegen


@intrinsic
def _fma(typingctx, a, b, c):
    """a·b + c with a single rounding (``llvm.fma``; hardware FMA where available)."""
    sig = nb.types.float64(nb.types.float64, nb.types.float64, nb.types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@_jit
def _qdiv(a, b, rb):
    """a / b, bit for bit, for integer-valued a, b (0 ≤ a ≤ b < 2**48), given rb = 1.0 / b.

    One correction step (Markstein): q0 = a·rb is within 2 ulp of a/b, the residual
    r = a − q0·b is an integer multiple of ulp(q0) below 2**53 of them, so the FMA gives it
    exactly, and q0 + r·rb lies within 2**-51 ulp of a/b.  An integer quotient a/b is either
    representable or at least ulp/(4b) away from every rounding midpoint, so the final FMA
    rounds to the correctly rounded quotient: the same double as the IEEE division that
    minepy performs.  (Also checked exhaustively for all 0 ≤ a ≤ b ≤ 180,000 and on random
    pairs up to 2**40; see tests.)  Three multiply-adds instead of a division: the divider
    is the bottleneck of the entropy tables otherwise.
    """
    q0 = a * rb
    r = _fma(-q0, b, a)
    return _fma(r, rb, q0)


# ---------------------------------------------------------------------------
# partitions: tie runs and EquipartitionYAxis
# ---------------------------------------------------------------------------
@_jit
def _tie_runs(sorted_vals):
    """Lengths of the runs of equal values in a sorted array, and each position's run."""
    n = sorted_vals.shape[0]
    lens = np.empty(n, dtype=np.int64)
    run_of = np.empty(n, dtype=np.int64)
    r = 0
    i = 0
    while i < n:
        s = 1
        v = sorted_vals[i]
        while i + s < n and sorted_vals[i + s] == v:
            s += 1
        lens[r] = s
        for j in range(s):
            run_of[i + j] = r
        r += 1
        i += s
    return lens[:r].copy(), run_of


@_jit
def _equipartition_runs(lens, nruns, n, y, group):
    """EquipartitionYAxis on runs of tied values: group[r] for each run, returns q."""
    rowsize = float(n) / float(y)
    i = 0
    h = 0
    curr = 0
    for r in range(nruns):
        s = lens[r]
        temp1 = abs((float(h) + float(s)) - rowsize)
        temp2 = abs(float(h) - rowsize)
        if h != 0 and temp1 >= temp2:
            curr += 1
            h = 0
            rowsize = (float(n) - float(i)) / (float(y) - float(curr))
        group[r] = curr
        i += s
        h += s
    return curr + 1


@_jit
def _equipartitions(lens, n, nrows):
    """Equipartitions of one axis into 2..nrows+1 rows, stored compactly.

    Row g of partition i covers the tie runs starts[offs[i] + g] .. starts[offs[i] + g + 1] - 1.
    """
    nruns = lens.shape[0]
    qs = np.empty(nrows, dtype=np.int64)
    offs = np.empty(nrows + 1, dtype=np.int64)
    g = np.empty(nruns, dtype=np.int64)
    starts = np.empty(nrows * (nrows + 3) // 2 + nrows + 1, dtype=np.int64)
    o = 0
    for i in range(nrows):
        q = _equipartition_runs(lens, nruns, n, i + 2, g)
        qs[i] = q
        offs[i] = o
        starts[o] = 0
        o += 1
        for r in range(1, nruns):
            if g[r] != g[r - 1]:
                starts[o] = r
                o += 1
        starts[o] = nruns
        o += 1
    offs[nrows] = o
    return starts[:o].copy(), offs, qs


# ---------------------------------------------------------------------------
# OptimizeXAxis (Algorithm 2 of Reshef et al.; mine.c) and its inner loops
# ---------------------------------------------------------------------------
@_jit
def _row_max(a, j, g):
    """max_s a[s]·j[s] − g[s]: the inner loop of Algorithm 2, lines 10-17, for one t."""
    m = -_DBL_MAX
    for s in range(a.shape[0]):
        m = _fmax(m, a[s] * j[s] - g[s])
    return m


@_jit
def _row_max4(a0, g0, a1, g1, a2, g2, a3, g3, j):
    """_row_max for four t at once over their common range of s (j is loaded once)."""
    m0 = -_DBL_MAX
    m1 = -_DBL_MAX
    m2 = -_DBL_MAX
    m3 = -_DBL_MAX
    for s in range(j.shape[0]):
        js = j[s]
        m0 = _fmax(m0, a0[s] * js - g0[s])
        m1 = _fmax(m1, a1[s] * js - g1[s])
        m2 = _fmax(m2, a2[s] * js - g2[s])
        m3 = _fmax(m3, a3[s] * js - g3[s])
    return m0, m1, m2, m3


@_jit
def _store(Jl, Ip, lv, t, p, HQ, fmax):
    """I[t][l] = H(Q) + F_max (l = lv); keep I - H(Q) for the next l, as minepy recomputes it."""
    v = HQ + fmax
    Jl[t] = v - HQ
    if t == p:
        Ip[lv] = v


@_jit
def _gather_logs(out, row, cti, logt):
    """out[s] = log(cti − row[s]) (log 0 = 0), looked up once and shared by hp3q and hp2q."""
    for s in range(out.shape[0]):
        out[s] = logt[np.uint64(cti - row[s])]


@_jit
def _hp3_all(h, cf, lc, lcsm, ctf, rct, tl):
    """hp3(s, t) for s < t: cf = c_s, lc = log c_s, lcsm = log(c_t − c_s), tl = log c_t."""
    for s in range(h.shape[0]):
        cs = cf[s]
        H = 0.0 - _qdiv(cs, ctf, rct) * (lc[s] - tl)
        h[s] = H - _qdiv(ctf - cs, ctf, rct) * (lcsm[s] - tl)


@_jit
def _hp3q_terms(h, rowf, lrow, lsm, ctif, ctf, rct, tl):
    """The two terms that row i of Q adds to hp3q(s, t), for all s at once."""
    for s in range(h.shape[0]):
        af = rowf[s]
        H = h[s] - _qdiv(af, ctf, rct) * (lrow[s] - tl)
        h[s] = H - _qdiv(ctif - af, ctf, rct) * (lsm[s] - tl)


@_jit
def _hp3q_hp2q_terms(h, hp, rowf, lrow, lsm, ctif, ctf, rct, tl, totv, rtotv, tlv):
    """_hp3q_terms and the term row i adds to hp2q(s, t) (HP2Q[s][t]), sharing the loads."""
    for s in range(h.shape[0]):
        af = rowf[s]
        smf = ctif - af
        lsm_s = lsm[s]
        H = h[s] - _qdiv(af, ctf, rct) * (lrow[s] - tl)
        h[s] = H - _qdiv(smf, ctf, rct) * (lsm_s - tl)
        hp[s] = hp[s] - _qdiv(smf, totv[s], rtotv[s]) * (lsm_s - tlv[s])


@_jit
def _hp2q_init(totv, rtotv, hp, cf, ctf):
    for s in range(totv.shape[0]):
        tt = ctf - cf[s]
        totv[s] = tt
        rtotv[s] = 1.0 / tt
        hp[s] = 0.0


@_jit
def _ratios(Ak, Gk, cf, hp, ctf, rct):
    """c_s/c_t and ((c_t − c_s)/c_t)·HP2Q[s][t], exactly as in minepy's inner loop."""
    for s in range(Ak.shape[0]):
        cs = cf[s]
        Ak[s] = _qdiv(cs, ctf, rct)
        Gk[s] = _qdiv(ctf - cs, ctf, rct) * hp[s]


@_jit
def _optimize_x_axis(cz, cumz, q, p, x, n, logt, score):
    """OptimizeXAxis of mine.c; score[l-2] for l = 2..x.

    cz[s] = c_s (cz[0] = 0), cumz[i, s] = points of row i in superclumps < s.
    """
    if p == 1:
        for i in range(x - 1):
            score[i] = 0.0
        return

    # H(Q)
    total = float(n)
    log_n = logt[n]
    HQ = 0.0
    for i in range(q):
        v = cumz[i, p]
        prob = float(v) / total
        if prob != 0:
            HQ -= prob * (logt[v] - log_n)

    # J[l, t] = I[t][l] - H(Q) (what the next l reads);  Ip[l] = I[p][l]
    J = np.empty((x + 1, p + 1))
    Ip = np.zeros(x + 1)

    czf = np.empty(p + 1)
    lcz = np.empty(p + 1)
    for s in range(p + 1):
        czf[s] = float(cz[s])
        lcz[s] = logt[cz[s]]
    cumzf = np.empty((q, p + 1))
    lcum = np.empty((q, p + 1))
    for i in range(q):
        for s in range(p + 1):
            cumzf[i, s] = float(cumz[i, s])
            lcum[i, s] = logt[cumz[i, s]]
    h3 = np.empty(p + 1)
    h3q = np.empty(p + 1)
    lsm = np.empty(p + 1)
    lcsm = np.empty(p + 1)
    hp = np.empty(p + 1)
    totv = np.empty(p + 1)
    rtotv = np.empty(p + 1)
    TB = _T_BLOCK
    A = np.empty((TB, p + 2))
    G = np.empty((TB, p + 2))
    levels = x >= 3 and p >= 3

    # Superclump boundaries t in blocks of TB. For each t: Algorithm 2 lines 3-8 (best
    # 2-column partition, I[t][2]) and, when more columns follow, the row t of
    # A = c_s/c_t and G = ((c_t-c_s)/c_t)·HP2Q[s][t]; then lines 10-17 for every l over
    # the block's rows, which stay in cache.  With x = 2 only t = p is needed.
    t_start = 2 if levels else p
    for t0 in range(t_start, p + 1, TB):
        t1 = min(t0 + TB, p + 1)
        for t in range(t0, t1):
            k = t - t0
            ct = cz[t]
            ctf = czf[t]
            rct = 1.0 / ctf
            tl = logt[ct]
            _gather_logs(lcsm[1:t], cz[1:t], ct, logt)
            _hp3_all(h3[1:t], czf[1:t], lcz[1:t], lcsm[1:t], ctf, rct, tl)
            h3[t] = 0.0
            h3q[1 : t + 1] = 0.0
            if levels:
                _hp2q_init(totv[2:t], rtotv[2:t], hp[2:t], czf[2:t], ctf)
            for i in range(q):  # rows of Q, summed in minepy's order
                cti = cumz[i, t]
                ctif = cumzf[i, t]
                _gather_logs(lsm[1 : t + 1], cumz[i, 1 : t + 1], cti, logt)
                if levels:
                    _hp3q_terms(h3q[1:2], cumzf[i, 1:2], lcum[i, 1:2], lsm[1:2], ctif, ctf, rct, tl)
                    _hp3q_hp2q_terms(
                        h3q[2:t],
                        hp[2:t],
                        cumzf[i, 2:t],
                        lcum[i, 2:t],
                        lsm[2:t],
                        ctif,
                        ctf,
                        rct,
                        tl,
                        totv[2:t],
                        rtotv[2:t],
                        lcsm[2:t],
                    )
                    _hp3q_terms(
                        h3q[t : t + 1],
                        cumzf[i, t : t + 1],
                        lcum[i, t : t + 1],
                        lsm[t : t + 1],
                        ctif,
                        ctf,
                        rct,
                        tl,
                    )
                else:
                    _hp3q_terms(
                        h3q[1 : t + 1],
                        cumzf[i, 1 : t + 1],
                        lcum[i, 1 : t + 1],
                        lsm[1 : t + 1],
                        ctif,
                        ctf,
                        rct,
                        tl,
                    )
            fmax = -_DBL_MAX
            for s in range(1, t + 1):
                fmax = _fmax(fmax, h3[s] - h3q[s])
            _store(J[2], Ip, 2, t, p, HQ, fmax)
            if levels:
                _ratios(A[k, 2:t], G[k, 2:t], czf[2:t], hp[2:t], ctf, rct)
                A[k, t] = 1.0  # c_t / c_t
                G[k, t] = 0.0  # (0 / c_t) * HP2Q[t][t], HP2Q[t][t] = 0
        if not levels:
            continue
        nrow = t1 - t0
        for lv in range(3, min(x, t1 - 1) + 1):
            Jp = J[lv - 1]
            Jl = J[lv]
            lo = lv - 1
            k = max(t0, lv) - t0
            while k + 4 <= nrow:
                t = t0 + k
                m0, m1, m2, m3 = _row_max4(
                    A[k, lo : t + 1],
                    G[k, lo : t + 1],
                    A[k + 1, lo : t + 1],
                    G[k + 1, lo : t + 1],
                    A[k + 2, lo : t + 1],
                    G[k + 2, lo : t + 1],
                    A[k + 3, lo : t + 1],
                    G[k + 3, lo : t + 1],
                    Jp[lo : t + 1],
                )
                m1 = _fmax(m1, _row_max(A[k + 1, t + 1 : t + 2], Jp[t + 1 : t + 2], G[k + 1, t + 1 : t + 2]))
                m2 = _fmax(m2, _row_max(A[k + 2, t + 1 : t + 3], Jp[t + 1 : t + 3], G[k + 2, t + 1 : t + 3]))
                m3 = _fmax(m3, _row_max(A[k + 3, t + 1 : t + 4], Jp[t + 1 : t + 4], G[k + 3, t + 1 : t + 4]))
                _store(Jl, Ip, lv, t, p, HQ, m0)
                _store(Jl, Ip, lv, t + 1, p, HQ, m1)
                _store(Jl, Ip, lv, t + 2, p, HQ, m2)
                _store(Jl, Ip, lv, t + 3, p, HQ, m3)
                k += 4
            while k < nrow:
                t = t0 + k
                m0 = _row_max(A[k, lo : t + 1], Jp[lo : t + 1], G[k, lo : t + 1])
                _store(Jl, Ip, lv, t, p, HQ, m0)
                k += 1

    # Algorithm 2, line 19 and the normalisation
    for i in range(p + 1, x + 1):
        Ip[i] = Ip[p]
    lq = logt[q]
    for i in range(2, x + 1):
        li = logt[i]
        score[i - 2] = Ip[i] / (li if li < lq else lq)


# ---------------------------------------------------------------------------
# the characteristic matrix of one pair
# ---------------------------------------------------------------------------
@_jit
def _half_matrix(starts_a, offs_a, qs_a, run_a_of_b, b_lens, n, m, kk, logt):
    """One orientation: rows of axis a equipartitioned, axis b optimised.

    starts_a, offs_a, qs_a: a's equipartitions (see _equipartitions);
    run_a_of_b[j]: a's tie run of the point at position j of b's sort order;
    b_lens: b's tie runs.  Returns S with S[i, j] = score for i+2 rows, j+2 columns.
    """
    nrows = m.shape[0]
    S = np.full((nrows, m[0]), np.nan)
    nb_runs = b_lens.shape[0]
    Qb = np.empty(n, dtype=np.int64)
    clump_len = np.empty(n, dtype=np.int64)
    sc_of_clump = np.empty(n, dtype=np.int64)
    score = np.empty(m[0] + 1)
    g = np.empty(starts_a[offs_a[0] + qs_a[0]], dtype=np.int64)
    for i in range(nrows):
        q = qs_a[i]
        o = offs_a[i]
        for r in range(q):
            for u in range(starts_a[o + r], starts_a[o + r + 1]):
                g[u] = r
        # GetClumpsPartition: runs of equal Q along b; a tie run of b whose points lie
        # in different rows is a clump of its own
        nclumps = 0
        pos = 0
        prev_label = 0
        prev_mixed = False
        for r in range(nb_runs):
            s = b_lens[r]
            q0 = g[run_a_of_b[pos]]
            Qb[pos] = q0
            mixed = False
            for j in range(pos + 1, pos + s):
                qj = g[run_a_of_b[j]]
                Qb[j] = qj
                if qj != q0:
                    mixed = True
            if r == 0:
                nclumps = 1
                clump_len[0] = s
            elif mixed or prev_mixed or q0 != prev_label:
                clump_len[nclumps] = s
                nclumps += 1
            else:
                clump_len[nclumps - 1] += s
            prev_mixed = mixed
            prev_label = q0
            pos += s
        # GetSuperclumpsPartition
        if nclumps > kk[i]:
            p = _equipartition_runs(clump_len, nclumps, n, kk[i], sc_of_clump)
        else:
            p = nclumps
            for r in range(nclumps):
                sc_of_clump[r] = r
        # c and the cumulative histogram, shifted by one (index 0 = nothing yet)
        cz = np.zeros(p + 1, dtype=np.int64)
        cumz = np.zeros((q, p + 1), dtype=np.int64)
        pos = 0
        for r in range(nclumps):
            v = sc_of_clump[r] + 1
            ln = clump_len[r]
            cz[v] += ln
            for j in range(pos, pos + ln):
                cumz[Qb[j], v] += 1
            pos += ln
        for s in range(1, p + 1):
            cz[s] += cz[s - 1]
        for r in range(q):
            for s in range(1, p + 1):
                cumz[r, s] += cumz[r, s - 1]
        x = m[i] + 1
        _optimize_x_axis(cz, cumz, q, p, x, n, logt, score)
        for j in range(m[i]):
            S[i, j] = score[j]
    return S


@_jit
def _combine(S1, S2, m):
    """Merge the two orientations as mine_compute_score does; returns M and mine_mic(M)."""
    M = S1.copy()
    nrows = m.shape[0]
    for i in range(nrows):
        for j in range(m[i]):
            a = S2[i, j]
            b = M[j, i]
            M[j, i] = a if a > b else b  # MAX(M_temp[j], M[j][i])
    best = 0.0
    for i in range(nrows):
        for j in range(m[i]):
            if M[i, j] > best:
                best = M[i, j]
    return M, best


@_jit
def _pair(x, y_order, y_rank, y_lens, y_run_of, y_starts, y_offs, y_qs, m, kk, logt):
    """Characteristic matrix and MIC of channel x against a prepared target."""
    n = x.shape[0]
    ix = np.argsort(x, kind="mergesort")
    xs = x[ix]
    x_lens, x_run_of = _tie_runs(xs)
    x_starts, x_offs, x_qs = _equipartitions(x_lens, n, m.shape[0])
    # orientation 1: y equipartitioned, x optimised (points in x order)
    run_y_of_x = np.empty(n, dtype=np.int64)
    for j in range(n):
        run_y_of_x[j] = y_run_of[y_rank[ix[j]]]
    S1 = _half_matrix(y_starts, y_offs, y_qs, run_y_of_x, x_lens, n, m, kk, logt)
    # orientation 2: x equipartitioned, y optimised (points in y order)
    x_rank = np.empty(n, dtype=np.int64)
    for j in range(n):
        x_rank[ix[j]] = j
    run_x_of_y = np.empty(n, dtype=np.int64)
    for j in range(n):
        run_x_of_y[j] = x_run_of[x_rank[y_order[j]]]
    S2 = _half_matrix(x_starts, x_offs, x_qs, run_x_of_y, y_lens, n, m, kk, logt)
    return _combine(S1, S2, m)
