"""Fast sequential sparse Bayesian learning (Tipping & Faul 2003), private engine of the RVR.

Model: ``t = Phi w + e``, ``e ~ N(0, 1/beta)``, ``w_i ~ N(0, 1/alpha_i)``, with the basis a column
of ones (the bias, never pruned), optional monomial columns ``prod_j X_j ** e_pj`` (an
Abkowitz-like polynomial part) and kernel columns ``k(X, c_p)`` centred on candidate samples.
Candidate ids: ``-1`` the bias, ``0 .. n_mono-1`` the monomials, ``n_mono + p`` the kernel centred
on ``X[pool[p]]`` (so sorted ids give the basis order ``[bias, monomials, kernels]``).
The log marginal likelihood ``L(alpha, beta) = -1/2 [N log 2 pi + log|C| + t^T C^-1 t]``,
``C = I/beta + Phi A^-1 Phi^T``, is increased one basis function at a time: for every candidate the
sparsity and quality factors ``S_i = phi_i^T C^-1 phi_i`` and ``Q_i = phi_i^T C^-1 t`` give the
exact gain of adding it, re-estimating its ``alpha_i`` or deleting it; the best action is applied
and ``Sigma``, ``mu``, ``S`` and ``Q`` are updated by the rank-one formulas of Tipping & Faul's
appendix.

Memory is O(N M + L^2), never N x N: the sequential updates run on a *working set* of at most
``L`` candidates whose Gram matrix ``Phi_W^T Phi_W`` is kept; every other candidate is visited by
a *sweep* that computes its kernel column in blocks and its exact ``S``, ``Q`` against the current
model (one pass over the ``N x P`` kernel, never stored; single precision, the exponent of an
RBF block one matrix product). The working set is refilled from a sweep with the candidates of
largest gain; a sweep visits the candidates in a random order and stops as soon as it has found
enough worth adding to fill the working set (early in a large fit a fraction of a pass does), and
the fit ends only when a complete sweep finds no candidate outside the working set worth adding:
the result is a fixed point of the full algorithm over all candidates. Each applied action has a
positive exact gain, and a noise update is kept only if it raises ``L``, so the log marginal
likelihood never decreases.
"""
from __future__ import annotations

import contextlib
import logging
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg
from scipy.linalg import blas
from threadpoolctl import threadpool_info, threadpool_limits

from shipid.regression._rvr_kernel import FastRBF, rbf

logger = logging.getLogger("shipid.regression.rvr")

BIAS = -1
#: Cap on alpha (standardised units): a bias the evidence would prune is held here instead.
ALPHA_MAX = 1e12
#: Bounds on beta (standardised targets of unit RMS): noise std between 1e-6 and 1e3.
BETA_MIN, BETA_MAX = 1e-6, 1e12
LOG_2PI = math.log(2.0 * math.pi)


@dataclass
class SolverResult:
    """What the engine returns (standardised target units)."""

    basis: np.ndarray          # candidate ids (monomials < n_mono <= kernels), order of Sigma[1:]
    alpha: np.ndarray          # (M+1,), bias first
    mu: np.ndarray             # (M+1,)
    sigma: np.ndarray          # (M+1, M+1)
    beta: float
    log_ml: float
    scores: list = field(default_factory=list)
    n_iter: int = 0
    converged: bool = False
    n_sweeps: int = 0


def monomial_columns(X: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """``prod_j X[:, j] ** exponents[p, j]`` for every monomial ``p``, shape ``(len(X), P)``, with
    the arithmetic of :meth:`shipid.regression.expansion.KernelExpansion.design`."""
    return np.prod(X[:, None, :] ** exponents[None, :, :], axis=2)


def monomial_exponents(n_features: int, degree: int) -> np.ndarray:
    """Exponents of every monomial of total degree 1..``degree`` in ``n_features`` variables,
    by degree then in the order of :class:`sklearn.preprocessing.PolynomialFeatures`."""
    from itertools import combinations_with_replacement

    rows = []
    for k in range(1, degree + 1):
        for combo in combinations_with_replacement(range(n_features), k):
            e = np.zeros(n_features, dtype=np.intp)
            for j in combo:
                e[j] += 1
            rows.append(e)
    return np.array(rows, dtype=np.intp).reshape(-1, n_features)


def inverse_spd(H: np.ndarray):
    """``(H^-1, log|H|)`` of a symmetric positive definite matrix, robustly.

    The matrix is first scaled to unit diagonal (alphas and kernel Gram entries differ by many
    orders of magnitude); Cholesky is tried, then Cholesky with a growing jitter, then a clipped
    eigendecomposition.
    """
    d = np.sqrt(np.diag(H))
    Hs = H / d[:, None] / d[None, :]
    logd = 2.0 * np.sum(np.log(d))
    eye = np.eye(len(H))
    for jitter in (0.0, 1e-12, 1e-10, 1e-8, 1e-6):
        try:
            c, lower = linalg.cho_factor(Hs + jitter * eye if jitter else Hs, lower=True,
                                         check_finite=False)
        except linalg.LinAlgError:
            continue
        if not np.all(np.diag(c) > 0):
            continue
        inv = linalg.cho_solve((c, lower), eye, check_finite=False)
        logdet = 2.0 * np.sum(np.log(np.diag(c)))
        if jitter:
            logger.debug("Cholesky needed a jitter of %g", jitter)
        break
    else:
        w, V = np.linalg.eigh(Hs)
        w = np.maximum(w, 1e-12 * max(w.max(), 1.0))
        inv = (V / w) @ V.T
        logdet = float(np.sum(np.log(w)))
        logger.debug("Cholesky failed; eigendecomposition used")
    inv = inv / d[:, None] / d[None, :]
    inv = 0.5 * (inv + inv.T)
    return inv, logdet + logd


def _add_gain(Q: np.ndarray, S: np.ndarray):
    """Gain in log evidence of adding each candidate at its optimal alpha, and ``x = Q^2 / S``
    (Tipping & Faul: the gain is ``(x - 1 - log x) / 2`` where ``x > 1``, else 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        x = Q**2 / np.maximum(S, 1e-300)
        g = np.where(x > 1.0, 0.5 * (x - 1.0 - np.log(np.maximum(x, 1e-300))), 0.0)
    return g, x


class FastSBL:
    """One fit of the fast sequential algorithm (see the module docstring).

    Parameters
    ----------
    kernel : callable
        ``kernel(A, B) -> (len(A), len(B))``.
    X : ndarray (N, d)
    pool : ndarray (P,) of int
        Rows of X that are candidate centres.
    t : ndarray (N,)
        Standardised targets.
    beta : float
        Initial (or fixed) noise precision.
    fix_beta : bool
    tol : float
        Stop when no action gains more than ``tol`` (nats).
    max_iter : int
    update_beta_every : int
    working_set_size : int
    block_size : int
        Kernel columns per block in a sweep, rows per block (times 8) in Gram computations.
    init : (basis positions, alphas with bias first) or None
    monomials : ndarray (n_mono, d) of int or None
        Exponents of the monomial candidates (each of total degree >= 1).
    """

    def __init__(self, kernel, X, pool, t, beta, fix_beta, tol, max_iter, update_beta_every,
                 working_set_size, block_size, init=None, rng=None, explore=0.5,
                 subsample_init=True, monomials=None):
        self.kernel = kernel
        self.X = X
        self.pool = np.asarray(pool, dtype=np.intp)
        self.centres = X[self.pool]
        self.monomials = (np.zeros((0, X.shape[1]), dtype=np.intp) if monomials is None
                          else np.asarray(monomials, dtype=np.intp).reshape(-1, X.shape[1]))
        self.n_mono = len(self.monomials)
        self.t = t
        self.N = len(t)
        self.P = self.n_mono + len(self.pool)
        self.beta = float(beta)
        self.fix_beta = fix_beta
        self.tol = tol
        self.max_iter = max_iter
        self.update_beta_every = update_beta_every
        self.L = max(1, int(working_set_size))
        self.block = max(1, int(block_size))
        self.init = init
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.explore = explore
        self.subsample_init = subsample_init
        self.tt = float(t @ t)
        self.n_sweeps = 0
        self.swept = 0.0         # full passes' worth of candidates visited by sweeps
        # a sweep's single-precision gain nominates from half the tolerance: a candidate just
        # above tol is not lost to round-off (its exact gain decides in the working set)
        self.nominate = 0.5 * tol
        self.counts = {}

    # ------------------------------------------------------------------ basis columns
    def columns(self, ids: np.ndarray, rows=slice(None)) -> np.ndarray:
        """Basis columns for candidate ``ids`` over the sample ``rows``: the bias (``-1``) a column
        of ones, ids below ``n_mono`` monomials, the others kernel columns."""
        Xr = self.X[rows]
        out = np.empty((Xr.shape[0], len(ids)))
        kern = ids >= self.n_mono
        # sorted ids put the kernels last: an RBF block is then written in place, not copied
        k0 = len(ids) - int(np.sum(kern))
        if k0 < len(ids) and self.kernel.name == "rbf" and kern[k0:].all():
            rbf(Xr, self.centres[ids[k0:] - self.n_mono], self.kernel.gamma, out=out[:, k0:])
        elif kern.any():
            out[:, kern] = self.kernel(Xr, self.centres[ids[kern] - self.n_mono])
        out[:, ids == BIAS] = 1.0
        mono = (ids >= 0) & (ids < self.n_mono)
        if mono.any():
            out[:, mono] = monomial_columns(Xr, self.monomials[ids[mono]])
        return out

    def _row_chunks(self, width: int):
        step = max(1, (self.block * 8192) // max(width, 1))
        for start in range(0, self.N, step):
            yield slice(start, min(start + step, self.N))

    def gram(self, ids: np.ndarray):
        """``Phi_W^T Phi_W`` and ``Phi_W^T t`` of the working set, rows computed in blocks."""
        G = np.zeros((len(ids), len(ids)))
        b = np.zeros(len(ids))
        with self._wide():
            for rows in self._row_chunks(len(ids)):
                Kr = self.columns(ids, rows)
                # G += Kr^T Kr (upper triangle only, half the flops of a product)
                G = blas.dsyrk(1.0, Kr, beta=1.0, c=G, trans=1, lower=0, overwrite_c=1)
                b += Kr.T @ self.t[rows]
        G = np.triu(G) + np.triu(G, 1).T
        return G, b

    # ------------------------------------------------------------------ working set
    def set_working_set(self, ids: np.ndarray):
        """Make ``ids`` (bias first, containing the active set) the working set."""
        old = getattr(self, "W", None)
        # sorted: bias first, then monomials, then kernels (contiguous blocks for `columns`)
        self.W = np.sort(np.asarray(ids, dtype=np.intp))
        self.G, self.b = self.gram(self.W)
        self.diagG = np.diag(self.G).copy()
        pos = {int(p): i for i, p in enumerate(self.W)}
        if old is not None:
            # carry the active set over (Sigma order unchanged)
            alpha_act = self.alpha[self.act]
            self.act = np.array([pos[int(old[i])] for i in self.act], dtype=np.intp)
            alpha = np.full(len(self.W), np.inf)
            alpha[self.act] = alpha_act
            self.alpha = alpha
        self.pos = pos
        if old is not None:
            self._build_GA()

    @property
    def alpha_act(self) -> np.ndarray:
        return self.alpha[self.act]

    def _build_GA(self):
        """Rows ``G[act, :]`` (= ``(Phi_W^T Phi_A)^T``), kept contiguous for the updates."""
        M = len(self.act)
        self.GA = np.empty((max(16, 2 * M), len(self.W)))
        self.GA[:M] = self.G[self.act]

    # ------------------------------------------------------------------ full (re)computation
    def recompute(self):
        """Sigma, mu, S, Q and the log evidence from scratch for the current active set and beta."""
        a = self.act
        beta = self.beta
        GA = self.GA[: len(a)]
        H = beta * GA[:, a] + np.diag(self.alpha[a])
        self.Sigma, self.logdetH = inverse_spd(H)
        self.mu = beta * (self.Sigma @ self.b[a])
        Z = self.Sigma @ GA
        Z *= GA
        self.S = beta * self.diagG - beta**2 * Z.sum(axis=0)
        self.Q = beta * self.b - beta * (self.mu @ GA)
        self.logml = self.closed_form()

    def residual_sq(self) -> float:
        """``||t - Phi mu||^2``: from the Gram matrix (O(M^2)) unless that cancels badly, then
        from the stored active columns (O(N M))."""
        a = self.act
        ee = self.tt - 2.0 * float(self.mu @ self.b[a]) + float(self.mu @ (self.GA[: len(a)][:, a] @ self.mu))
        if ee > 1e-6 * self.tt:
            return ee
        e = self.t - self.PhiA[:, : len(a)] @ self.mu
        return float(e @ e)

    def closed_form(self, ee=None) -> float:
        """Log marginal likelihood at the current alphas and beta (needs a fresh ``recompute``)."""
        a = self.act
        if ee is None:
            ee = self.residual_sq()
        alpha = self.alpha[a]
        return -0.5 * (
            self.N * LOG_2PI - self.N * math.log(self.beta) - float(np.sum(np.log(alpha)))
            + self.logdetH + self.beta * ee + float(self.mu @ (alpha * self.mu))
        )

    # ------------------------------------------------------------------ actions
    def gains(self):
        """For every working-set member: the best new 1/alpha and its exact gain in L."""
        S, Q = self.S, self.Q
        active = np.zeros(len(self.W), dtype=bool)
        active[self.act] = True
        s = S.copy()
        q = Q.copy()
        inv_old = np.zeros(len(self.W))
        al = self.alpha[active]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            den = np.maximum(al - S[active], 1e-300)
            s[active] = al * S[active] / den
            q[active] = al * Q[active] / den
            inv_old[active] = 1.0 / al
            theta = q * q - s
            good = (theta > 0) & (s > 0)
            inv_new = np.where(good, theta / np.where(good, s * s, 1.0), 0.0)
            inv_new = np.maximum(inv_new, np.where(good, 1.0 / ALPHA_MAX, 0.0))
            bias = self.act[0]
            if not good[bias]:
                inv_new[bias] = 1.0 / ALPHA_MAX
            d = inv_new - inv_old
            Sd = S * d
            gain = 0.5 * (Q * Q * d / (1.0 + Sd) - np.log1p(Sd))
        gain[~np.isfinite(gain)] = 0.0
        gain[d == 0.0] = 0.0
        return inv_new, gain, active

    def apply(self, i: int, inv_new: float, active: bool):
        """Apply the action at working-set position ``i`` (rank-one updates)."""
        beta = self.beta
        a = self.act
        M = len(a)
        GA = self.GA[:M]
        if active and inv_new > 0.0:                       # re-estimate
            j = int(np.flatnonzero(a == i)[0])
            a_old = self.alpha[i]
            a_new = 1.0 / inv_new
            Sj = self.Sigma[:, j].copy()
            kappa = (a_new - a_old) / (self.Sigma[j, j] * (a_new - a_old) + 1.0)
            mu_j = self.mu[j]
            self.Sigma -= kappa * np.outer(Sj, Sj)
            self.mu -= kappa * mu_j * Sj
            v = beta * (Sj @ GA)
            self.S += kappa * v * v
            self.Q += kappa * mu_j * v
            self.alpha[i] = a_new
            return "re-estimate"
        if active:                                           # delete
            j = int(np.flatnonzero(a == i)[0])
            Sj = self.Sigma[:, j].copy()
            sjj = Sj[j]
            mu_j = self.mu[j]
            v = beta * (Sj @ GA)
            self.S += v * v / sjj
            self.Q += (mu_j / sjj) * v
            self.Sigma -= np.outer(Sj, Sj) / sjj
            self.mu -= (mu_j / sjj) * Sj
            # the last basis function takes the deleted one's place: O(N) on the stored columns
            order = np.arange(M - 1)
            if j < M - 1:
                order[j] = M - 1
                self.PhiA[:, j] = self.PhiA[:, M - 1]
                self.GA[j] = self.GA[M - 1]
            self.Sigma = self.Sigma[np.ix_(order, order)]
            self.mu = self.mu[order]
            self.act = a[order]
            self.alpha[i] = np.inf
            return "delete"
        # add
        alpha_i = 1.0 / inv_new
        sii = 1.0 / (alpha_i + self.S[i])
        mu_i = sii * self.Q[i]
        u = beta * (self.Sigma @ GA[:, i])
        w = beta * (self.G[i] - u @ GA)
        Sig = np.empty((M + 1, M + 1))
        Sig[:M, :M] = self.Sigma + sii * np.outer(u, u)
        Sig[:M, M] = -sii * u
        Sig[M, :M] = -sii * u
        Sig[M, M] = sii
        self.Sigma = Sig
        self.mu = np.append(self.mu - mu_i * u, mu_i)
        self.S -= sii * w * w
        self.Q -= mu_i * w
        self.act = np.append(a, i)
        self.alpha[i] = alpha_i
        self._append_column(self.W[i])
        if M + 1 > self.GA.shape[0]:
            grown = np.empty((2 * (M + 1), len(self.W)))
            grown[:M] = self.GA[:M]
            self.GA = grown
        self.GA[M] = self.G[i]
        return "add"

    def _append_column(self, cand: int):
        M = len(self.act)
        if M > self.PhiA.shape[1]:
            grown = np.empty((self.N, max(2 * self.PhiA.shape[1], M)))
            grown[:, : M - 1] = self.PhiA[:, : M - 1]
            self.PhiA = grown
        self.PhiA[:, M - 1] = self.columns(np.array([cand]))[:, 0]

    # ------------------------------------------------------------------ noise
    def update_beta(self) -> float:
        """MacKay's update of beta, kept only if it raises L (with backtracking). Returns gain."""
        if self.fix_beta:
            return 0.0
        ee = self.residual_sq()
        gamma = 1.0 - self.alpha_act * np.diag(self.Sigma)
        dof = max(self.N - float(np.sum(gamma)), 1e-12 * self.N)
        beta_new = dof / ee if ee > 0 else BETA_MAX
        beta_new = float(np.clip(beta_new, BETA_MIN, BETA_MAX))
        old = (self.beta, self.Sigma, self.mu, self.S, self.Q, self.logdetH, self.logml)
        for _ in range(8):
            if abs(math.log(beta_new / old[0])) < 1e-10:
                break
            self.beta = beta_new
            self.recompute()
            if self.logml >= old[6]:
                return self.logml - old[6]
            beta_new = math.sqrt(beta_new * old[0])
        self.beta, self.Sigma, self.mu, self.S, self.Q, self.logdetH, self.logml = old
        return 0.0

    # ------------------------------------------------------------------ sweeps
    def sweep(self, exclude: np.ndarray, need: int | None = None):
        """Add-gains and ``x = Q^2 / S`` of the candidates not in ``exclude`` (blocked kernel pass).

        With ``need``, the kernel candidates are visited in a random order and the pass stops once
        ``need`` of them are nominated (single-precision gain above ``tol / 2``): early in a large
        fit thousands are, and the working set has room for far fewer, so a fraction of a full
        pass nominates as well. Candidates
        not visited get gain 0 and ratio ``-inf``. A pass that finds fewer than ``need`` has
        visited everything, so a pass that finds none certifies the fixed point.

        In single precision: a sweep only nominates candidates for the working set, where their
        gains are recomputed exactly. (Summing the products with the active columns over a
        random quarter of the samples was tried and dropped: near the relevance vectors ``S``
        is a small difference of large sums, and the nominations it missed cost more refills
        than the sweeps it saved.)
        """
        M = len(self.act)
        beta = self.beta
        if getattr(self, "_kernel_block", None) is None:
            self._kernel_block = self._single_precision_kernel()
            self._diag = np.full(self.P, np.nan)
        nm = self.n_mono
        todo = np.ones(self.P, dtype=bool)
        todo[exclude[exclude >= 0]] = False
        idx = np.flatnonzero(todo)
        if need is not None:
            split = int(np.searchsorted(idx, nm))
            idx = np.concatenate([idx[:split], self.rng.permutation(idx[split:])])
        seen = np.zeros(self.P, dtype=bool)
        gain = np.zeros(self.P)
        ratio = np.full(self.P, -np.inf)
        PhiA = self.PhiA[:, :M]
        r32 = (self.t - PhiA @ self.mu).astype(np.float32)
        PhiA32 = PhiA.astype(np.float32)
        found = 0
        with self._wide():
            for blk in self._sweep_blocks(idx):
                if blk[0] < nm:          # monomial candidates (listed first): exact, then cast
                    Kb = self.columns(blk).astype(np.float32)
                else:
                    Kb = self._kernel_block(self.centres[blk - nm])
                new = np.isnan(self._diag[blk])
                if new.any():            # |phi|^2 of a candidate, once
                    self._diag[blk[new]] = np.einsum("ij,ij->j", Kb, Kb)[new]
                Gab = (PhiA32.T @ Kb).astype(np.float64)
                SG = np.einsum("ij,ij->j", self.Sigma @ Gab, Gab)
                S_b = beta * self._diag[blk] - beta**2 * SG
                gain[blk], ratio[blk] = _add_gain(beta * (r32 @ Kb), S_b)
                seen[blk] = True
                if need is not None:
                    found += int(np.sum(gain[blk] > self.nominate))
                    if found >= need:
                        break
        ratio[~np.isfinite(ratio)] = -np.inf
        self.n_sweeps += 1
        self.swept += float(np.mean(seen[todo])) if todo.any() else 1.0
        return gain, ratio

    def _single_precision_kernel(self):
        """``centres -> float32 (N, len(centres))`` kernel block of the sweeps: the one-product
        RBF of :class:`FastRBF`, a float32 product for the linear kernel, a user callable in its
        own precision then cast."""
        kernel = self.kernel
        if kernel is None:                 # a polynomial-only dictionary: no kernel candidates
            return None
        if kernel.name == "rbf":
            return FastRBF(self.X, kernel.gamma)
        if kernel.name == "linear":
            X32 = self.X.astype(np.float32)
            return lambda C: X32 @ C.astype(np.float32).T
        return lambda C: kernel(self.X, C).astype(np.float32)

    def _sweep_blocks(self, idx):
        """Blocks of the candidate ids ``idx`` (monomials first), monomials and kernels never
        mixed."""
        split = int(np.sum(idx < self.n_mono))
        for part in (idx[:split], idx[split:]):
            for start in range(0, len(part), self.block):
                yield part[start: start + self.block]

    def room(self) -> int:
        """Free places of a refilled working set: at least as many as there are relevance
        vectors, however small ``working_set_size`` is."""
        return max(self.L - len(self.act), len(self.act) + 16)

    def refill(self, gain_out, ratio_out, explore=0.0):
        """New working set: bias, the active set, then the best of the rest (by gain, then by
        ``x = Q^2 / S``), a fraction ``explore`` of the free places going to random candidates."""
        inv_new, gain_in, active = self.gains()
        score = np.array(ratio_out)  # over candidates; working-set members get their own
        g = np.array(gain_out)
        inactive_w = np.flatnonzero(~active)
        cw = self.W[inactive_w]
        g[cw] = gain_in[inactive_w]
        with np.errstate(divide="ignore", invalid="ignore"):
            score[cw] = (self.Q[inactive_w] ** 2) / np.maximum(self.S[inactive_w], 1e-300)
        act_c = self.W[self.act[1:]]
        g[act_c] = -np.inf
        score[act_c] = -np.inf
        room = self.room()
        n_best = room - int(explore * room)
        order = np.lexsort((-score, -g))
        chosen = [c for c in order[:n_best] if np.isfinite(score[c]) or g[c] > 0]
        if room > len(chosen):
            free = np.ones(self.P, dtype=bool)
            free[act_c] = False
            free[chosen] = False
            pool = np.flatnonzero(free)
            extra = self.rng.choice(pool, size=min(room - len(chosen), len(pool)), replace=False)
            chosen = np.sort(np.concatenate([np.asarray(chosen, dtype=np.intp), extra]))
        ids = np.concatenate([[BIAS], act_c, np.asarray(chosen, dtype=np.intp)]).astype(np.intp)
        self.set_working_set(ids)
        self.recompute()

    def _initial_from_subsample(self):
        """Relevance vectors, alphas and beta of a fit on a random subsample of the candidates
        (all of them in its working set): a start close to the full solution, so that the full
        problem needs few working-set refills."""
        nm = self.n_mono
        pk = len(self.pool)
        n = max(0, min(pk, self.L - 1 - nm))
        rows = np.sort(self.rng.choice(pk, size=n, replace=False))
        sub = FastSBL(self.kernel, self.X[self.pool[rows]], np.arange(n), self.t[self.pool[rows]],
                      beta=self.beta, fix_beta=self.fix_beta, tol=self.tol, max_iter=self.max_iter,
                      update_beta_every=self.update_beta_every, working_set_size=self.L,
                      block_size=self.block, rng=self.rng, explore=self.explore,
                      subsample_init=False, monomials=self.monomials)
        res = sub._run()
        self.beta = res.beta
        logger.debug("subsample start: %d of %d candidates, %d basis functions", n, self.P,
                     len(res.basis))
        basis = np.where(res.basis < nm, res.basis, nm + rows[np.maximum(res.basis - nm, 0)])
        return basis, res.alpha

    # ------------------------------------------------------------------ main loop
    def run(self) -> SolverResult:
        """Fit; the many small sequential updates run with one BLAS thread (faster than
        several on small matrices), the blocked kernel passes with the caller's setting."""
        blas = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
        self._blas_threads = max(blas, default=1)
        with threadpool_limits(limits=1, user_api="blas"):
            return self._run()

    def _wide(self):
        """Context restoring the caller's BLAS threads for a large blocked pass."""
        if getattr(self, "_blas_threads", 1) <= 1:
            return contextlib.nullcontext()
        return threadpool_limits(limits=self._blas_threads, user_api="blas")

    def _run(self) -> SolverResult:
        P, L = self.P, self.L
        full = P + 1 <= L
        if self.init is None and not full and self.subsample_init:
            self.init = self._initial_from_subsample()
        init_basis, init_alpha = (np.zeros(0, dtype=np.intp), None) if self.init is None else self.init
        init_basis = np.asarray(init_basis, dtype=np.intp)
        # the first working set: everything, or the initial active set (filled by a sweep)
        first = np.concatenate([[BIAS], np.arange(P) if full else init_basis]).astype(np.intp)
        self.W = None
        self.set_working_set(first)
        if init_alpha is None:
            # bias only, alpha from the single-basis optimum (Tipping & Faul eq. 20)
            s = self.beta * self.diagG[0]
            q = self.beta * self.b[0]
            alpha0 = s * s / (q * q - s) if q * q > s else ALPHA_MAX
            self.act = np.array([0], dtype=np.intp)
            self.alpha = np.full(len(self.W), np.inf)
            self.alpha[0] = min(alpha0, ALPHA_MAX)
        else:
            self.act = np.array([0] + [self.pos[int(p)] for p in init_basis], dtype=np.intp)
            self.alpha = np.full(len(self.W), np.inf)
            self.alpha[self.act] = np.clip(init_alpha, 1.0 / ALPHA_MAX, ALPHA_MAX)
        ids = self.W[self.act]
        self.PhiA = np.empty((self.N, max(16, 2 * len(ids))))
        for start in range(0, len(ids), self.block):
            stop = min(start + self.block, len(ids))
            self.PhiA[:, start:stop] = self.columns(ids[start:stop])
        self._build_GA()
        self.recompute()
        if not full:
            gain, ratio = self.sweep(self.W)
            self.refill(gain, ratio, explore=self.explore)
        scores = [self.logml]
        converged = False
        n_iter = 0
        refilled_at = -1
        changes = 0          # actions and significant noise updates (sweeps restart on change)
        since_beta = 0
        beta_every = self.update_beta_every
        since_recompute = 0
        while n_iter < self.max_iter:
            inv_new, gain, active = self.gains()
            i = int(np.argmax(gain))
            if gain[i] <= self.tol:
                if since_recompute:
                    # S and Q carry the rank-one updates' round-off: judge convergence on
                    # fresh ones
                    self.recompute()
                    since_recompute = 0
                    continue
                g_beta = self.update_beta()
                if g_beta > 0.0:                  # kept: it is an iteration of its own
                    n_iter += 1
                    scores.append(self.logml)
                if g_beta > self.tol:
                    changes += 1
                    continue
                if g_beta > 0.0 and self.gains()[1].max() > self.tol:
                    continue                      # a small noise update made an action worth it
                # a sweep, unless nothing has changed since the last one nominated candidates
                if not full and refilled_at != changes:
                    # enough nominees to fill the refilled working set end the sweep early
                    g_out, ratio = self.sweep(self.W, need=self.room())
                    if g_out.max() > self.nominate:
                        logger.debug("sweep %d: %d candidates nominated (%.2f passes so far)",
                                     self.n_sweeps, int(np.sum(g_out > self.nominate)),
                                     self.swept)
                        self.refill(g_out, ratio)
                        refilled_at = changes
                        continue
                converged = True
                break
            what = self.apply(i, float(inv_new[i]), bool(active[i]))
            self.counts[what] = self.counts.get(what, 0) + 1
            self.logml += float(gain[i])
            n_iter += 1
            changes += 1
            since_recompute += 1
            since_beta += 1
            if not self.fix_beta and since_beta >= beta_every:
                # the interval doubles (up to 16 times) while noise updates gain little
                g_beta = self.update_beta()
                beta_every = (self.update_beta_every if g_beta > self.tol
                              else min(2 * beta_every, 16 * self.update_beta_every))
                since_beta = 0
                since_recompute = 0
            elif since_recompute >= 50:
                self.recompute()
                since_recompute = 0
            scores.append(self.logml)
            logger.debug("iteration %d: %s basis %d, M=%d, L=%.6f", n_iter, what, self.W[i],
                         len(self.act) - 1, self.logml)
        self.recompute()
        order = np.argsort(self.W[self.act[1:]], kind="stable")
        perm = np.concatenate([[0], 1 + order])
        return SolverResult(
            basis=self.W[self.act[1:]][order],
            alpha=self.alpha[self.act][perm],
            mu=self.mu[perm],
            sigma=self.Sigma[np.ix_(perm, perm)],
            beta=self.beta,
            log_ml=self.logml,
            scores=scores,
            n_iter=n_iter,
            converged=converged,
            n_sweeps=self.n_sweeps,
        )
