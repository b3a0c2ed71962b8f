"""RFWR's update and prediction compiled by numba (nopython, ``cache=True``): the default
engine of an :class:`~lab.learners.rfwr.RFWR`.

One call learns one sample: it weighs every field, updates the active ones (``w > 0.001``)
field by field in scalar code, and adds or prunes a field, all inside the compiled function,
so a learning step costs one Python call. The work is done by kernels compiled without
numba's reference counting (``_nrt=False``: ``_step``, ``_update_field``, ``_metric_step``,
``_set_box``, ``_evaluate``...): they allocate nothing, their scratch comes from the entry
points (``step``, ``step_rows``, ``evaluate``), which allocate it once per call (``step_rows``
once for all its rows). With reference counting, every array argument and view of a small
field's update cost an atomic increment and decrement, together most of the update's time. The
arithmetic is that of :mod:`lab.learners.rfwr.engine` written out per field (the equations
and their derivations are there); :mod:`lab.learners.rfwr.reference` is the oracle both agree
with. The results differ from NumPy's in the last bits only (libm's ``exp`` and the order of a
few sums differ from NumPy's), which a chaotic learning run then amplifies: same engine and
versions give the same numbers, different engines do not.

The packed state ``S`` comes from :class:`~lab.learners.rfwr.layout.Layout`; the sizes, flags and
column offsets (``ints``), the float hyperparameters (``floats``) and the constant arrays
(``consts``: the metric's mask, the initial M and log α, flattened, and ``norm_in``) are packed once per model
(:func:`pack`), so a call passes few arguments: numba's dispatch costs per argument, and
returning arrays costs more than filling a caller's buffer.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from lab.learners.rfwr.constants import LOG_ALPHA_BOUNDS, MAX_LEVERAGE, P_INIT, STEP_GUARD, VIF_MAX, W_ACTIVE

if TYPE_CHECKING:
    from lab.learners.rfwr.layout import Layout
    from lab.learners.rfwr.settings import Settings

# ints: n_in, n_out, kernel (0 Gaussian, 1 bisquare), update_D, meta, then the column offsets
# of the packed row in _OFFSET_NAMES' order (see Layout).
(_N, _NOUT, _KERNEL, _UPDATE_D, _META) = range(5)
_OFFSET_NAMES = ("W", "WJ", "S", "E", "HR", "lam", "trust", "count", "c", "mean", "b0", "M", "D", "P", "loga",
                 "hm", "beta", "box")
(_W, _WJ, _SS, _E, _HR, _LAM, _TRUST, _COUNT, _C, _MEAN, _B0, _M, _D, _P, _LOGA, _HM, _BETA, _BOX) = range(5, 23)
N_INTS = 23
# floats, in this order.
(_W_GEN, _W_PRUNE, _STATS_FROM, _LEARN_FROM, _TAU, _LAM_STEP, _PENALTY, _META_RATE, _LAMBDA_INIT) = range(9)

_LOG2 = math.log(2.0)
_LOGA_LOW, _LOGA_HIGH = LOG_ALPHA_BOUNDS


def pack(settings: Settings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(ints, floats, consts)`` of a model's ``settings`` for the kernels (see the module docstring)."""
    s = settings
    ints = np.array([s.n_in, s.n_out, 0 if s.kernel == "gaussian" else 1, int(s.update_D),
                     int(s.meta), *(s.layout.slices[name].start for name in _OFFSET_NAMES)], dtype=np.int64)
    floats = np.array([s.w_gen, s.w_prune, s.stats_from, s.learn_from, s.tau_lambda,
                       s.lam_step, s.penalty, s.meta_rate, s.lambda_init], dtype=np.float64)
    consts = np.concatenate([np.ravel(s.mask), np.ravel(s.M_init), np.ravel(s.loga_init), s.norm])
    return ints, floats, consts.astype(np.float64)


# Beyond q = 14 a Gaussian field's weight is below W_ACTIVE (exp(−7) < 0.001), and a field that
# weak is neither updated, nor predicts, nor decides creation or pruning: 0 then spares the exp.
_GAUSSIAN_Q_CUT = 14.0


@njit(cache=True, inline="always")
def _weight(kernel: int, q: float) -> float:
    if kernel == 0:
        return math.exp(-0.5 * q) if q < _GAUSSIAN_Q_CUT else 0.0
    u = max(1.0 - 0.25 * q, 0.0)
    return u * u


# The activation box. _weight is exactly 0 from q = _Q_ZERO[kernel] on (the bisquare's
# (1 − q/4)² from q = 4), and q = |M (x − c)|² ≥ (x_i − c_i)² / ‖row i of M⁻¹‖² for every i
# (x − c = M⁻¹ z with |z|² = q, and Cauchy–Schwarz). So outside the box c ± h, with
# h_i = √cut ‖row i of M⁻¹‖, a field's weight is 0 and the kernels skip it without changing a
# bit of any result. The margin covers the rounding of M⁻¹ and of the corners.
_Q_ZERO = (_GAUSSIAN_Q_CUT, 4.0)
_BOX_MARGIN = 1.0 + 1e-6


@njit(cache=True, _nrt=False)
def _set_box(row, n, off, kernel, A):
    """The field's activation box from its c and M (infinite where M is singular); ``A`` is
    ``(n, 2n)`` scratch."""
    oM, oC, oBox = off[_M], off[_C], off[_BOX]
    # M⁻¹ by Gauss–Jordan with partial pivoting (M is n × n, n small).
    for r in range(n):
        for c in range(n):
            A[r, c] = row[oM + r * n + c]
            A[r, n + c] = 1.0 if r == c else 0.0
    singular = False
    for c in range(n):
        pivot = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[pivot, c]):
                pivot = r
        if not abs(A[pivot, c]) > 0.0:
            singular = True
            break
        if pivot != c:
            for j in range(2 * n):
                A[c, j], A[pivot, j] = A[pivot, j], A[c, j]
        inv = 1.0 / A[c, c]
        for j in range(2 * n):
            A[c, j] *= inv
        for r in range(n):
            if r != c and A[r, c] != 0.0:
                f = A[r, c]
                for j in range(2 * n):
                    A[r, j] -= f * A[c, j]
    radius = math.sqrt(_Q_ZERO[kernel]) * _BOX_MARGIN
    for i in range(n):
        h = np.inf
        if not singular:
            acc = 0.0
            for j in range(n):
                acc += A[i, n + j] * A[i, n + j]
            h = radius * math.sqrt(acc)
            if not math.isfinite(h):
                h = np.inf
        row[oBox + i] = row[oC + i] - h
        row[oBox + n + i] = row[oC + i] + h


@njit(cache=True)
def refresh_boxes(S, K, ints):
    """Every field's activation box (after another engine, or a load, changed the fields)."""
    n = ints[_N]
    A = np.empty((n, 2 * n))
    for k in range(K):
        _set_box(S[k], n, ints, ints[_KERNEL], A)


@njit(cache=True, inline="always")
def _outside_box(S, k, x, n, oBox):
    """Whether ``x`` lies outside field ``k``'s box (then its weight is 0)."""
    for i in range(n):  # early exit: most fields fail on the first coordinate
        if x[i] < S[k, oBox + i] or x[i] > S[k, oBox + n + i]:
            return True
    return False


@njit(cache=True, _nrt=False)
def _in_box(S, K, x, n, oBox, oTrust, candidates):
    """The trusted fields whose box holds ``x``, in order, into ``candidates``; returns how many."""
    C = 0
    for k in range(K):
        if not _outside_box(S, k, x, n, oBox) and S[k, oTrust] == 1.0:
            candidates[C] = k
            C += 1
    return C


@njit(cache=True)
def step(S, K, xn, y, ints, floats, consts, pred):
    """Learn the scaled sample ``(xn, y)`` in the first ``K`` rows of ``S`` (which must have
    room for one more field); writes the prediction before learning into ``pred`` ``(n_out,)``
    and returns the new number of fields."""
    w_all, dMd, buf, A = _step_scratch(max(K, 1), ints[_N], ints[_NOUT])
    return _step(S, K, xn, y, ints, floats, consts, pred, w_all, dMd, buf, A)


@njit(cache=True)
def _step_scratch(K, n, m):
    """The scratch :func:`_step` needs for up to ``K`` fields: ``(w_all, dMd, buf, A)``."""
    return np.empty(K), np.empty((K, 2 * n)), np.empty(_buffer_size(n, m)), np.empty((n, 2 * n))


@njit(cache=True, _nrt=False)
def _step(S, K, xn, y, ints, floats, consts, pred, w_all, dMd, buf, A):  # noqa: PLR0913
    """:func:`step` with the caller's scratch (:func:`_step_scratch`, for at least ``K``
    fields): each field's weight into ``w_all``, its ``x − c`` and ``M (x − c)`` into a row of
    ``dMd``."""
    n, m = ints[_N], ints[_NOUT]
    off = ints
    flags = ints
    nn = n * n
    mask, M_init, loga_init = consts[:nn], consts[nn:2 * nn], consts[2 * nn:3 * nn]
    for o in range(m):
        pred[o] = 0.0
    if K == 0:
        _create(S, 0, xn, y, n, m, off, floats, M_init, loga_init, -1, A)
        return 1
    kernel = flags[_KERNEL]
    oC, oM, oBox = off[_C], off[_M], off[_BOX]
    for k in range(K):  # S[k, j], not a row view
        if _outside_box(S, k, xn, n, oBox):
            w_all[k] = 0.0  # what _weight gives it
            continue
        q = 0.0
        for i in range(n):
            dMd[k, i] = xn[i] - S[k, oC + i]
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += S[k, oM + i * n + j] * dMd[k, j]
            dMd[k, n + i] = acc
            q += acc * acc
        w_all[k] = _weight(kernel, q)

    y_k = buf[n : n + m]  # _update_field's prediction of the field
    num = buf[_buffer_size(n, m) - m :]
    for o in range(m):
        num[o] = 0.0
    wsum = 0.0
    for k in range(K):
        w = w_all[k]
        if not w > W_ACTIVE:
            continue
        row = S[k]
        wt = w * row[off[_TRUST]]
        _update_field(row, w, dMd[k, :n], dMd[k, n:], xn, y, n, m, off, floats, flags, mask, buf, A)
        wsum += wt
        for o in range(m):
            num[o] += wt * y_k[o]
    if wsum > 0:
        for o in range(m):
            pred[o] = num[o] / wsum
    return _create_or_prune(S, K, xn, y, w_all, n, m, off, floats, M_init, loga_init, A)


@njit(cache=True)
def step_rows(S, K, Xn, Y, order, start, ints, floats, consts, preds):  # noqa: PLR0913
    """:func:`step` on the rows ``order[start], order[start + 1], …`` of ``Xn`` and ``Y``, each
    prediction into the same row of ``preds``, until the rows run out or ``S`` is full (then
    the caller grows it and calls again from the returned index); returns ``(K, next
    index)``. The same calls of :func:`step` in the same order as one per row, in one
    dispatch."""
    pred = np.empty(ints[_NOUT])
    capacity = S.shape[0]
    w_all, dMd, buf, A = _step_scratch(capacity, ints[_N], ints[_NOUT])
    i = start
    while i < order.shape[0] and K < capacity:
        r = order[i]
        K = _step(S, K, Xn[r], Y[r], ints, floats, consts, pred, w_all, dMd, buf, A)
        preds[r, :] = pred
        i += 1
    return K, i


@njit(cache=True, inline="always")
def _buffer_size(n, m):
    """The length of :func:`_step`'s scratch ``buf``: :func:`_update_field`'s, then m."""
    return 8 * n + 4 * m + 3 + 2 * n * n


# The per-field functions are compiled without numba's reference counting (_nrt=False): they
# allocate nothing (their scratch comes from the caller), and with it every array argument and
# view costs an atomic increment and decrement per call, which for a small field was most of
# the cost of its update.
@njit(cache=True, _nrt=False)
def _update_field(row, w, d, Md, xn, y, n, m, off, floats, flags, mask, buf, A):  # noqa: PLR0913
    """One active field's update in place; ``buf`` (:func:`_buffer_size`) and ``A``
    ``(n, 2n)`` are scratch, and ``buf[n : n + m]`` returns its prediction before the update."""
    d0, y_k, e_cv = buf[:n], buf[n : n + m], buf[n + m : n + 2 * m]
    o = n + 2 * m
    xt, Px, gain, scale = buf[o : o + n], buf[o + n : o + 2 * n], buf[o + 2 * n : o + 3 * n], buf[o + 3 * n : o + 4 * n]
    o += 4 * n
    z, Pz, rhs = buf[o : o + n + 1], buf[o + n + 1 : o + 2 * n + 2], buf[o + 2 * n + 2 : o + 3 * n + 3 + m]
    metric_buf = buf[o + 3 * n + 3 + m :]
    oW, oWJ, oS, oE, oHR = off[_W], off[_WJ], off[_SS], off[_E], off[_HR]
    oMean, oB0, oP, oBeta = off[_MEAN], off[_B0], off[_P], off[_BETA]
    W_old = row[oW]
    lam = row[off[_LAM]]
    for i in range(n):
        d0[i] = xn[i] - row[oMean + i]
    for o in range(m):
        acc = 0.0
        for i in range(n):
            acc += d0[i] * row[oBeta + i * m + o]
        y_k[o] = row[oB0 + o] + acc
        e_cv[o] = y[o] - y_k[o]

    # Forget: W, WJ, S, E, H and R decay by λ (contiguous).
    for j in range(oW, oHR + (n + 1) * (m + n + 1)):
        row[j] *= lam
    W_new = row[oW] + w
    r = w / W_new
    s = 1.0 - r
    for i in range(n):
        row[oMean + i] += r * d0[i]
    for o in range(m):
        row[oB0 + o] += r * (y[o] - (row[oB0 + o]))
    ws = w * s
    for i in range(n):
        row[oS + i] += ws * (d0[i] * d0[i])

    # Weighted RLS on x̃ = √s (x − mean_old) (see engine.py).
    rs = math.sqrt(s)
    for i in range(n):
        xt[i] = rs * d0[i]
    xPx = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += row[oP + i * n + j] * xt[j]
        Px[i] = acc
    for i in range(n):
        xPx += xt[i] * Px[i]
    inv_den = 1.0 / (lam / w + xPx)
    wound = False
    for i in range(n):
        for j in range(n):
            p = row[oP + i * n + j] - (Px[i] * Px[j]) * inv_den
            row[oP + i * n + j] = p / lam
        if row[oP + i * n + i] > P_INIT:
            wound = True
    if wound:  # the wind-up guard (engine.py)
        for i in range(n):
            scale[i] = math.sqrt(min(1.0, P_INIT / row[oP + i * n + i]))
        for i in range(n):
            for j in range(n):
                row[oP + i * n + j] *= scale[i] * scale[j]
    for i in range(n):
        gain[i] = Px[i] * inv_den
        for o in range(m):
            row[oBeta + i * m + o] += gain[i] * (rs * e_cv[o])

    # Leverage, 1 − h without cancellation (engine.py).
    one_minus_h = s * lam * inv_den / w
    use = W_old >= floats[_STATS_FROM] and one_minus_h >= 1.0 - MAX_LEVERAGE
    uw = w if use else 0.0
    for i in range(n):
        z[i] = s * d0[i]
    z[n] = 1.0
    e2 = 0.0
    for o in range(m):
        e_sq = e_cv[o] * e_cv[o]
        e2 += e_sq
        row[oE + o] += uw * e_sq
    WJ_new = row[oWJ] + uw
    width = m + n + 1

    if flags[_UPDATE_D] and use and WJ_new >= floats[_LEARN_FROM]:
        for i in range(n):
            Pz[i] = (rs / w) * gain[i]
        Pz[n] = 1.0 / W_new
        _metric_step(row, w, d, Md, e_cv, e2, one_minus_h, Pz, WJ_new, n, m, off, floats, flags, mask, metric_buf, A)

    c1 = uw / one_minus_h
    for o in range(m):
        rhs[o] = c1 * e_cv[o]
    c2 = c1 * w * e2
    for i in range(n + 1):
        rhs[m + i] = c2 * z[i]
    for i in range(n + 1):
        for j in range(width):
            row[oHR + i * width + j] += z[i] * rhs[j]
    row[oW] = W_new
    row[oWJ] = WJ_new
    row[off[_LAM]] = floats[_TAU] * lam + floats[_LAM_STEP]
    vif = -np.inf
    for i in range(n):
        vif = max(vif, row[oP + i * n + i] * row[oS + i])
    row[off[_TRUST]] = 1.0 if (WJ_new > 0 and vif <= VIF_MAX) else 0.0
    row[off[_COUNT]] += 1.0


@njit(cache=True, _nrt=False)
def _metric_step(row, w, d, Md, e_cv, e2, one_minus_h, Pz, WJ, n, m, off, floats, flags, mask, buf, A):  # noqa: PLR0913
    """One guarded gradient step on M of one field (engine.py's ``_metric_step``); ``buf``
    (2 n² long) and ``A`` are scratch."""
    oHR, oM, oD, oLoga, oHm = off[_HR], off[_M], off[_D], off[_LOGA], off[_HM]
    width = m + n + 1
    tH = 0.0
    tR = 0.0
    for j in range(width):
        u = 0.0
        for i in range(n + 1):
            u += Pz[i] * row[oHR + i * width + j]
        if j < m:
            tH += u * e_cv[j]
        else:
            tR += u * Pz[j - m]
    tH *= one_minus_h
    E_sum = 0.0
    for o in range(m):
        E_sum += row[off[_E] + o]
    dJdw = (e2 - 2.0 * tH - 2.0 * tR - E_sum / WJ) / WJ
    if flags[_KERNEL] == 0:
        dwdq, d2wdq2 = -0.5 * w, 0.25 * w
    else:
        dwdq, d2wdq2 = -0.5 * math.sqrt(w), 0.125
    pen = (4.0 * floats[_PENALTY] / n) * w / WJ
    meta = flags[_META] != 0
    nn = n * n
    grad = buf[:nn]
    for r in range(n):
        for c in range(n):
            md = 0.0
            for j in range(n):
                md += row[oM + r * n + j] * row[oD + j * n + c]
            grad[r * n + c] = ((dJdw * dwdq) * (2.0 * Md[r] * d[c]) + pen * md) * mask[r * n + c]
    if meta:
        for i in range(nn):
            la = row[oLoga + i] - floats[_META_RATE] * grad[i] * row[oHm + i]
            row[oLoga + i] = min(max(la, _LOGA_LOW), _LOGA_HIGH)
    step = buf[nn : 2 * nn]
    step_max = 0.0
    M_max = 0.0
    for i in range(nn):
        step[i] = math.exp(row[oLoga + i]) * grad[i]
        step_max = max(step_max, abs(step[i]))
        M_max = max(M_max, abs(row[oM + i]))
    if step_max > STEP_GUARD * M_max:
        for i in range(nn):
            row[oLoga + i] -= _LOG2
            step[i] = 0.0
    for i in range(nn):
        row[oM + i] -= step[i]
    for r in range(n):
        for c in range(n):
            acc = 0.0
            for j in range(n):
                acc += row[oM + j * n + r] * row[oM + j * n + c]
            row[oD + r * n + c] = acc
    _set_box(row, n, off, flags[_KERNEL], A)
    if meta:
        # IDBD trace (engine.py).
        d2Jdw2 = 2.0 * E_sum / WJ**3 - 2.0 * e2 / WJ**2
        for r in range(n):
            row_sq = 0.0
            for j in range(n):
                row_sq += row[oM + r * n + j] * row[oM + r * n + j]
            for c in range(n):
                i = r * n + c
                dq = 2.0 * Md[r] * d[c]
                dwdM = dwdq * dq
                d2wdM2 = d2wdq2 * (dq * dq) + dwdq * 2.0 * (d[c] * d[c])
                Mrc = row[oM + i]
                pen2 = row[oD + c * n + c] + row_sq + Mrc * Mrc
                curv = (d2Jdw2 * (dwdM * dwdM) + dJdw * d2wdM2 + pen * pen2) * mask[i]
                row[oHm + i] = row[oHm + i] * max(1.0 - math.exp(row[oLoga + i]) * curv, 0.0) - step[i]


@njit(cache=True, _nrt=False)
def _create_or_prune(S, K, xn, y, w_all, n, m, off, floats, M_init, loga_init, A):  # noqa: PLR0913
    """layout.create_or_prune in the kernel; returns the new K."""
    best, second = -1, -1
    for k in range(K):  # the two most active fields, the earlier one first on a tie
        if best < 0 or w_all[k] > w_all[best]:
            best, second = k, best
        elif second < 0 or w_all[k] > w_all[second]:
            second = k
    if w_all[best] <= floats[_W_GEN]:
        source = best if (w_all[best] > W_ACTIVE and S[best, off[_TRUST]] == 1.0) else -1
        _create(S, K, xn, y, n, m, off, floats, M_init, loga_init, source, A)
        return K + 1
    w_prune = floats[_W_PRUNE]
    if second < 0 or not (w_all[best] > w_prune and w_all[second] > w_prune):
        return K
    det_a = 1.0
    det_b = 1.0
    for i in range(n):
        det_a *= S[best, off[_M] + i * n + i]
        det_b *= S[second, off[_M] + i * n + i]
    det_a, det_b = det_a**2, det_b**2
    drop = best if (det_a > det_b or (det_a == det_b and best > second)) else second
    for k in range(drop, K - 1):  # element by element: a row assignment needs numba's allocator
        for j in range(S.shape[1]):
            S[k, j] = S[k + 1, j]
    return K - 1


@njit(cache=True, _nrt=False)
def _create(S, K, xn, y, n, m, off, floats, M_init, loga_init, source, A):  # noqa: PLR0913
    """A new field in row K, centred at xn, holding (xn, y) with weight 1; its metric is
    row ``source``'s (when ≥ 0) or ``M_init`` (layout.create_field)."""
    row = S[K]
    for j in range(row.shape[0]):
        row[j] = 0.0
    nn = n * n
    for i in range(nn):
        row[off[_M] + i] = S[source, off[_M] + i] if source >= 0 else M_init[i]
        row[off[_LOGA] + i] = loga_init[i]
    for r in range(n):
        for c in range(n):
            acc = 0.0
            for j in range(n):
                acc += row[off[_M] + j * n + r] * row[off[_M] + j * n + c]
            row[off[_D] + r * n + c] = acc
        row[off[_P] + r * n + r] = P_INIT
        row[off[_C] + r] = xn[r]
        row[off[_MEAN] + r] = xn[r]
    for o in range(m):
        row[off[_B0] + o] = y[o]
    row[off[_W]] = 1.0
    row[off[_LAM]] = floats[_LAMBDA_INIT]
    row[off[_COUNT]] = 1.0
    _set_box(row, n, off, off[_KERNEL], A)


@njit(cache=True)
def step_then_point(S, K, xn, y, ints, floats, consts, pred, x_query, out, jacobian):  # noqa: PLR0913
    """:func:`step`, then :func:`evaluate_point` at ``x_query`` in the updated model, in one
    call (a learner that updates and then asks at the next state); returns the new K."""
    K = step(S, K, xn, y, ints, floats, consts, pred)
    evaluate_point(S, K, x_query, ints, floats, consts, out, jacobian)
    return K


@njit(cache=True)
def evaluate_point(S, K, x, ints, floats, consts, out, jacobian):
    """The single-point prediction of an agent's step: at the unscaled input ``x`` ``(n,)``,
    writes ``[ŷ (m) | ∂ŷ/∂x (m × n, row-major, when jacobian) | active (1.0 or 0.0)]`` into
    ``out``, with :func:`evaluate`'s equations (``floats`` is unused: the signature is
    :func:`pack`'s)."""
    n, m = ints[_N], ints[_NOUT]
    norm = consts[3 * n * n:]
    Xn = np.empty((1, n))
    for i in range(n):
        Xn[0, i] = x[i] / norm[i]
    Y = np.zeros((1, m))
    J = np.zeros((1, m, n))
    active = np.zeros(1, dtype=np.bool_)
    out[:] = 0.0
    if K > 0:
        evaluate(S, K, Xn, ints, norm, Y, Y, J, active, False, jacobian)
    for o in range(m):
        out[o] = Y[0, o]
        for i in range(n):
            out[m + o * n + i] = J[0, o, i]
    out[m + m * n] = 1.0 if active[0] else 0.0


@njit(cache=True)
def evaluate(S, K, Xn, ints, norm, Y, std, J, active, confidence, jacobian):  # noqa: PLR0913
    """Prediction at the scaled rows of ``Xn`` over the trustworthy fields with
    ``w > 0.001`` (RFWR.predict's equations), into the caller's ``Y`` ``(N, m)``, ``std``
    ``(N, m)`` and ``J`` ``(N, m, n)`` (filled only when ``confidence`` / ``jacobian``; they
    must hold ``inf`` and 0 on entry, what a point without active fields gets) and
    ``active`` ``(N,)``. Sums run over a point's active fields in field order."""
    n, m = ints[_N], ints[_NOUT]
    fields = np.empty((2, K), dtype=np.int64)  # a point's candidates and its active fields
    per_field = np.empty((K, 1 + m + 2 * n))  # their w, y_k, x − mean and ∂w/∂x
    _evaluate(S, K, Xn, ints, norm, Y, std, J, active, confidence, jacobian, fields, per_field, np.empty(2 * n))


@njit(cache=True, _nrt=False)
def _evaluate(S, K, Xn, ints, norm, Y, std, J, active, confidence, jacobian, fields2, per_field, dMd):  # noqa: PLR0913
    """:func:`evaluate` with the caller's scratch."""
    N = Xn.shape[0]
    n, m, kernel = ints[_N], ints[_NOUT], ints[_KERNEL]
    off = ints
    oC, oM, oMean, oB0, oBeta, oP, oBox, oTrust = (off[_C], off[_M], off[_MEAN], off[_B0], off[_BETA], off[_P],
                                                   off[_BOX], off[_TRUST])
    candidates, fields = fields2[0], fields2[1]
    w, y_k, dx, dwdx = per_field[:, 0], per_field[:, 1 : 1 + m], per_field[:, 1 + m : 1 + m + n], per_field[:, 1 + m + n :]
    d, Md = dMd[:n], dMd[n:]
    for p in range(N):
        x = Xn[p]
        sw = 0.0
        A = 0
        C = _in_box(S, K, x, n, oBox, oTrust, candidates)
        for ci in range(C):
            k = candidates[ci]
            q = 0.0
            for i in range(n):
                d[i] = x[i] - S[k, oC + i]
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += S[k, oM + i * n + j] * d[j]
                Md[i] = acc
                q += acc * acc
            wk = _weight(kernel, q)
            if not wk > W_ACTIVE:
                continue
            fields[A] = k
            w[A] = wk
            row = S[k]
            sw += wk
            for i in range(n):
                dx[A, i] = x[i] - row[oMean + i]
            for o in range(m):
                acc = 0.0
                for i in range(n):
                    acc += dx[A, i] * row[oBeta + i * m + o]
                y_k[A, o] = row[oB0 + o] + acc
            if jacobian:
                # ∂w/∂x = dw/dq · 2 Mᵀ M (x − c)
                dwdq = -0.5 * wk if kernel == 0 else -0.5 * math.sqrt(wk)
                for i in range(n):
                    acc = 0.0
                    for j in range(n):
                        acc += row[oM + j * n + i] * Md[j]
                    dwdx[A, i] = 2.0 * dwdq * acc
            A += 1
        if not sw > 0:
            continue
        active[p] = True
        for o in range(m):
            acc = 0.0
            for a in range(A):
                acc += w[a] * y_k[a, o]
            Y[p, o] = acc / sw
        if confidence:
            for o in range(m):
                var = 0.0
                for a in range(A):
                    row = S[fields[a]]
                    WJ = row[off[_WJ]]
                    s2 = row[off[_E] + o] / (WJ if WJ > 0 else 1.0)
                    lev = 1.0 / row[off[_W]]
                    for i in range(n):
                        acc = 0.0
                        for j in range(n):
                            acc += row[oP + i * n + j] * dx[a, j]
                        lev += dx[a, i] * acc
                    dev = y_k[a, o] - Y[p, o]
                    var += w[a] * (s2 * (1.0 + lev) + dev * dev)
                std[p, o] = math.sqrt(max(var / sw, 0.0))
        if jacobian:
            for o in range(m):
                for i in range(n):
                    slope = 0.0
                    spread = 0.0
                    for a in range(A):
                        slope += w[a] * S[fields[a], oBeta + i * m + o]
                        spread += (y_k[a, o] - Y[p, o]) * dwdx[a, i]
                    J[p, o, i] = (slope + spread) / sw / norm[i]
