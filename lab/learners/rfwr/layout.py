"""Where an RFWR's receptive fields live: one packed float64 row per field in
:class:`Fields` (``fields.rows``; the first ``fields.count`` rows are in use), the map from each
per-field quantity to its columns (:class:`Layout`), and the changes to the set of fields both
NumPy update engines make (a new field where none is active enough, pruning where two overlap
too much), given the model's :class:`~lab.learners.rfwr.settings.Settings`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from lab.learners.rfwr.constants import P_INIT, W_ACTIVE

if TYPE_CHECKING:
    from lab.learners.rfwr.settings import Settings


class Layout:
    """Where each per-field quantity lives in a row of the packed state array."""

    def __init__(self, n: int, m: int) -> None:
        # Normalised-input units throughout. W: forgotten Σ w; WJ: forgotten Σ w of the samples
        # in E, H, R; S: diagonal of the centred weighted scatter (var_x · W); E: forgotten
        # Σ w e_cv² per output; HR = [H | R] (side by side: both grow by z ⊗ (...) with the
        # same z). These five are decayed by λ together, so they are contiguous ("decayed").
        # lam: the field's λ; trust: 1.0 or 0.0; count: updates seen; mean and b0 are
        # contiguous too (one update). loga: log learning rate per element of M; hm: the
        # meta-learning trace.
        spec: list[tuple[str, tuple[int, ...]]] = [
            ("W", ()), ("WJ", ()), ("S", (n,)), ("E", (m,)), ("HR", (n + 1, m + n + 1)),
            ("lam", ()), ("trust", ()), ("count", ()), ("c", (n,)), ("mean", (n,)), ("b0", (m,)),
            ("M", (n, n)), ("D", (n, n)), ("P", (n, n)), ("loga", (n, n)), ("hm", (n, n)),
            ("beta", (n, m)),
            ("box", (2, n)),
        ]  # fmt: skip
        self.slices: dict[str, slice] = {}
        self.shapes: dict[str, tuple[int, ...]] = {}
        offset = 0
        for name, shape in spec:
            size = math.prod(shape)
            self.slices[name] = slice(offset, offset + size)
            self.shapes[name] = shape
            offset += size
        self.width = offset
        # box: the lower and upper corner of a box around the field's activation region, derived
        # from c and M by the compiled engine (lab.learners.rfwr.compiled) to skip fields that
        # cannot be active; not part of what is saved (stored_width).
        self.stored_width = self.slices["box"].start
        self.decayed = slice(self.slices["W"].start, self.slices["HR"].stop)
        self.mean_b0 = slice(self.slices["mean"].start, self.slices["b0"].stop)
        self.col = {name: self.slices[name].start for name in ("W", "WJ", "lam", "trust", "count")}

    def views(self, block: np.ndarray) -> SimpleNamespace:
        """Views of a (k, width) block, one per quantity, shaped (k, *shape)."""
        k = block.shape[0]
        return SimpleNamespace(**{n: block[:, sl].reshape((k, *self.shapes[n])) for n, sl in self.slices.items()})

    def row(self, row: np.ndarray) -> SimpleNamespace:
        """Writable views of one field's row."""
        return SimpleNamespace(**{name: row[sl].reshape(self.shapes[name]) for name, sl in self.slices.items()})


@dataclass(eq=False)
class Fields:
    """An RFWR's receptive fields: ``rows``, one packed float64 row per field laid out by
    :class:`Layout` (capacity ``rows.shape[0]`` ≥ ``count``; the first ``count`` rows are the
    fields in use), the number of samples learned (``n_updates``) and whether the rows'
    activation boxes (columns ``box``, kept by the compiled engine) may be out of date
    (``boxes_stale``: the NumPy engines and a load do not keep them)."""

    rows: np.ndarray
    count: int = 0
    n_updates: int = 0
    boxes_stale: bool = False

    @classmethod
    def empty(cls, width: int, capacity: int = 16) -> Fields:
        """No fields yet, room for ``capacity`` rows of ``width`` columns."""
        return cls(np.zeros((capacity, width)))

    def grow(self, room: int = 1) -> None:
        """Make room for ``room`` more fields (the capacity doubles until they fit)."""
        capacity = self.rows.shape[0]
        while self.count + room > capacity:
            capacity *= 2
        if capacity > self.rows.shape[0]:
            bigger = np.zeros((capacity, self.rows.shape[1]))
            bigger[: self.count] = self.rows[: self.count]
            self.rows = bigger


def create_or_prune(settings: Settings, fields: Fields, xn: np.ndarray, y: np.ndarray, w_all: np.ndarray) -> None:
    """After a sample at ``xn`` with activations ``w_all``: add a field there if none has
    ``w > w_gen``, else remove the narrower of the two most active fields if both exceed
    ``w_prune``."""
    if w_all.max() <= settings.w_gen:
        create_field(settings, fields, xn, y, w_all)
        return
    over = np.flatnonzero(w_all > settings.w_prune)
    if over.size < 2:
        return
    a, b = over[np.argsort(-w_all[over], kind="stable")[:2]]
    n = settings.n_in
    sl = settings.layout.slices["M"]
    S = fields.rows
    # det D = Π diag(M)²; drop the narrower field, the later one on a tie.
    det = [np.prod(np.diagonal(S[i, sl].reshape(n, n))) ** 2 for i in (a, b)]
    drop = a if det[0] > det[1] or (det[0] == det[1] and a > b) else b
    S[drop : fields.count - 1] = S[drop + 1 : fields.count].copy()
    fields.count -= 1


def create_field(settings: Settings, fields: Fields, xn: np.ndarray, y: np.ndarray, w_all: np.ndarray | None) -> None:
    """A new field centred at x, holding the sample (x, y) with weight 1."""
    fields.grow()
    n = settings.n_in
    lay = settings.layout
    S = fields.rows
    M = settings.M_init
    if w_all is not None and fields.count:
        # Copy the metric of the most active field when it is trustworthy and its field
        # reaches x (w > 0.001): its learned D says more about the local curvature than
        # init_D does. "Close" is not defined in the references; this is our reading.
        j = int(np.argmax(w_all))
        if w_all[j] > W_ACTIVE and S[j, lay.col["trust"]] == 1.0:
            M = S[j, lay.slices["M"]].reshape(n, n)
    row = np.zeros(lay.width)
    f = lay.row(row)
    f.c[...] = xn
    f.M[...] = M
    f.D[...] = M.T @ M
    f.W[...] = 1.0
    f.mean[...] = xn
    f.b0[...] = y
    f.P[...] = np.eye(n) * P_INIT
    f.lam[...] = settings.lambda_init
    f.loga[...] = settings.loga_init
    f.count[...] = 1.0
    S[fields.count] = row
    fields.count += 1
