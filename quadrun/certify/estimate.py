"""Probability estimates and their uncertainty: Monte Carlo and subset simulation.

Monte Carlo (k hits in n independent flights)
    P = k / n; c.o.v. sqrt((1 - P) / (n P)); exact Clopper-Pearson
    interval [B(a/2; k, n-k+1), B(1-a/2; k+1, n-k)] (B the beta quantile),
    which holds its level for every n and P (conservative).

Subset simulation (Au & Beck 2001, Probabilistic Engineering Mechanics 16, 263-277)
    P = prod_j p_j, with p_j the fraction of the samples of level j (drawn
    conditional on the previous level's event) that pass the next
    threshold. The c.o.v. of a level's p_j is Au & Beck's Eq. (29):

        delta_j^2 = (1 - p_j) / (N p_j) (1 + gamma_j),
        gamma_j = 2 sum_{k=1}^{L-1} (1 - k/L) rho_j(k),

    with rho_j(k) the lag-k correlation of the indicator along the Markov
    chains (Eq. 27, estimated from the chains themselves, Eq. 28); level 0
    (independent samples) has gamma_0 = 0. For chains of unequal length L_c
    the sum is taken chain by chain (:func:`chain_cov`). The estimate's
    c.o.v. is delta^2 = sum_j delta_j^2, Au & Beck's Eq. (30) for
    uncorrelated levels (they note the levels' correlation makes this a
    slight under-estimate; the fully correlated bound (sum_j delta_j)^2 is
    reported alongside).

Shared ancestry (this implementation's addition to Eq. 30)
    Au & Beck treat a level's chains as independent and the levels as
    uncorrelated. They are not: a level's seeds come in families (several
    states of one chain of the previous level, often the same state twice),
    so chains of one family, and the levels built on them, share their
    errors. With N = 1000, p0 = 0.1 in the analytic tests Eq. (30) then
    under-states the spread by 10 % at P = 1e-5 and 20-25 % at 1e-7 (200-300
    repetitions; an ideal sampler with independent conditional draws agrees
    with it within 7 %). :func:`ancestry_spread` adds what the genealogy shows:
    log P = sum_j log p_j is linearised, each sample's deviation
    (I - p_j) / (N p_j) is credited to its ancestor two levels up (the seed
    of the chain that produced its seed; level 0 and 1 samples to their
    level-0 ancestor), and the variance of the sum is the cluster-robust
    (sandwich) sum over ancestors: within a level it replaces Eq. (29)'s
    term when larger, across levels it gives the covariances. That total is
    the standard deviation of ln P (``sd_log``, below); ``cov_au_beck`` is
    Eq. (30) alone.

Confidence interval (subset simulation)
    The sums above are the delta-method variance of ln P = sum_j ln p_j
    (each term (I - p_j) / (N p_j) is the linearised deviation of ln p_j),
    so they estimate s^2 = Var(ln P) directly; the estimate is treated as
    lognormal, ln P ~ N(ln P_hat, s^2) (the product of level probabilities
    is close to lognormal; Au & Beck show its spread is set by delta), the
    interval is [P_hat e^{-q s}, P_hat e^{q s}], and the reported c.o.v. of
    P is that of the lognormal, sqrt(e^{s^2} - 1). s is itself estimated,
    from few effective units: the cluster sums of a handful of genealogies
    carry most of s^2 (their effective number, (sum T_g)^2 / sum T_g^2, is
    about 11 at P = 1e-7), so s varies by 14 % from run to run. q is
    therefore Student's t quantile of the confidence level with
    Satterthwaite's degrees of freedom for s^2 (:func:`ancestry_spread`;
    median about 32 at 1e-7, 54 at 1e-3), as for any interval whose scale
    is estimated; the normal quantile when they are infinite. On the
    linear limit state this took the 95 % interval's coverage from 93.9 to
    95.0 % at 1e-7 (800 runs), 94.5 to 95.5 % at 1e-5 and 94.25 to 94.5 %
    at 1e-3 (400 runs each; docs/certify.md). (Au & Beck's Eq. 30 reads the same sum as
    the c.o.v.^2 of P, which agrees to first order; at s ~ 0.45, seven
    levels, reading it as c.o.v. and converting back, s^2 = ln(1 + cov^2),
    narrowed the interval by 5 % and cost 1-2 points of coverage.) It covers
    the sampling error of the estimator only: not the error of the flight
    model, its inputs or the chosen input distributions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from scipy.stats import beta, norm
from scipy.stats import t as student_t


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) binomial interval for k successes in n trials."""
    if n <= 0:
        return (0.0, 1.0)
    a = 1.0 - confidence
    lo = 0.0 if k <= 0 else float(beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k >= n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


def lognormal_interval(p: float, cov: float, confidence: float = 0.95) -> tuple[float, float]:
    """[p e^{-z s}, p e^{z s}] with s^2 = ln(1 + cov^2): the interval of a lognormal of c.o.v. ``cov``."""
    if not math.isfinite(cov):
        return (0.0, math.nan)
    return log_interval(p, math.sqrt(math.log1p(cov * cov)), confidence)


def log_interval(p: float, sd_log: float, confidence: float = 0.95, dof: float = math.inf) -> tuple[float, float]:
    """[p e^{-q s}, p e^{q s}] for ln P about ln p with standard deviation s = ``sd_log`` (module docstring).

    q is the normal quantile of the confidence level, or Student's t
    quantile with ``dof`` degrees of freedom when s is itself an estimate
    with that many (finite ``dof``).
    """
    if not (p > 0) or not math.isfinite(sd_log):
        return (0.0, float("nan") if not math.isfinite(sd_log) else 0.0)
    a = 0.5 + confidence / 2
    q = float(norm.ppf(a)) if not dof < math.inf else float(student_t.ppf(a, max(dof, 1.0)))
    return p * math.exp(-q * sd_log), p * math.exp(q * sd_log)


def chain_cov(indicator: Sequence[np.ndarray]) -> tuple[float, float, float]:
    """(p, delta, gamma) of the fraction of true entries over Markov chains.

    ``indicator[c]`` is chain c's boolean sequence (its states in order, the
    seed first). Au & Beck (2001) Eqs. (27)-(29): R(k) is estimated from
    all pairs k apart within a chain, rho(k) = R(k) / R(0), and the
    variance of the pooled fraction is

        Var = (1/N^2) sum_c [ L_c R(0) + 2 sum_{k>=1} (L_c - k) R(k) ],

    which for equal lengths L is R(0)/N (1 + gamma) with Au & Beck's
    gamma = 2 sum_k (1 - k/L) rho(k). Returns gamma for that form
    (gamma = N Var / R(0) - 1).
    """
    chains = [np.asarray(c, dtype=np.float64) for c in indicator if len(c)]
    n = sum(len(c) for c in chains)
    if n == 0:
        return math.nan, math.nan, math.nan
    p = float(sum(c.sum() for c in chains) / n)
    r0 = p * (1.0 - p)
    if p <= 0.0:
        return 0.0, math.inf, 0.0
    if r0 <= 0.0:
        return p, 0.0, 0.0
    lmax = max(len(c) for c in chains)
    total = n * r0
    for k in range(1, lmax):
        pairs = 0
        s = 0.0
        for c in chains:
            if len(c) > k:
                s += float(np.dot(c[:-k], c[k:]))
                pairs += len(c) - k
        if pairs == 0:
            break
        rk = s / pairs - p * p
        total += 2.0 * sum(max(len(c) - k, 0) for c in chains) * rk
    var = total / (n * n)
    gamma = n * var / r0 - 1.0
    return p, math.sqrt(max(var, 0.0)) / p, gamma


@dataclass(frozen=True)
class Estimate:
    """A probability estimate with its uncertainty."""

    probability: float
    cov: float  # coefficient of variation (c.o.v.) of the estimator
    lower: float  # confidence interval
    upper: float
    confidence: float
    method: str  # monte_carlo | subset
    cov_upper: float = math.nan  # subset: c.o.v. if the levels were fully correlated (Au & Beck's bound)
    hits: int = -1  # monte_carlo: flights in the event
    cov_au_beck: float = math.nan  # subset: Au & Beck Eq. (30) alone
    sd_log: float = math.nan  # subset: standard deviation of ln P (the interval's s)
    dof: float = math.inf  # subset: degrees of freedom of s^2 (the interval's t quantile)

    def as_dict(self) -> dict:
        return {"probability": self.probability, "cov": self.cov, "lower": self.lower, "upper": self.upper,
                "confidence": self.confidence, "method": self.method, "cov_au_beck": self.cov_au_beck,
                "cov_upper": self.cov_upper, "sd_log": self.sd_log, "dof": self.dof, "hits": self.hits}


def monte_carlo_estimate(k: int, n: int, confidence: float = 0.95) -> Estimate:
    """k flights in the event among n independent ones."""
    p = k / n if n else math.nan
    cov = math.sqrt((1.0 - p) / (n * p)) if n and p > 0 else math.inf
    lo, hi = clopper_pearson(k, n, confidence)
    return Estimate(p, cov, lo, hi, confidence, "monte_carlo", hits=int(k))


def ancestry_spread(terms: Sequence[tuple[int, np.ndarray, np.ndarray]], ancestors,
                    au_beck: Sequence[float]) -> tuple[float, float]:
    """``(s, dof)``: the standard deviation of ln P with shared ancestry, and the degrees of freedom of s^2.

    ``terms[k] = (level j, sample fids, deviations (I - p_j) / (N p_j))``
    for the levels entering the estimate; ``ancestors(fids, L)`` maps
    samples to their ancestor at level L (the flight they descend from that
    was made at level <= L). Pair (i <= j) is clustered by the ancestors
    at level max(i - 2, 0); the level's own term is max(Au & Beck's
    delta_j^2, the cluster sum). See the module docstring.

    s^2 is a sum of cluster contributions T_g (cluster g's squared sum plus
    its cross-level products), and a few genealogies often carry most of
    it. Its degrees of freedom are Satterthwaite's (1946),
    nu = (sum_g sigma_g^2)^2 / sum_g sigma_g^4 for a sum of independent
    squared normal sums S_g of variances sigma_g^2 (Var S_g^2 = 2 sigma_g^4),
    estimated with E[S_g^4] = 3 sigma_g^4: nu = 3 (sum_g T_g)^2 / sum_g T_g^2.
    """
    total = 0.0
    contributions = []
    for a, (i, fi, di) in enumerate(terms):
        L = max(i - 2, 0)
        ci = ancestors(fi, L)
        keys, inv = np.unique(ci, return_inverse=True)
        si = np.bincount(inv, weights=di, minlength=keys.size)
        tg = si * si
        for j, fj, dj in terms[a:]:
            cj = ancestors(fj, L)
            pos = np.searchsorted(keys, cj)
            pos = np.minimum(pos, keys.size - 1)
            match = keys[pos] == cj
            sj = np.bincount(pos[match], weights=dj[match], minlength=keys.size)
            c = float(np.dot(si, sj))
            if j == i:
                total += max(c, float(au_beck[a]) ** 2 if math.isfinite(au_beck[a]) else c)
            else:
                total += 2.0 * c
                tg = tg + 2.0 * si * sj
        contributions.append(tg)
    t = np.concatenate(contributions) if contributions else np.zeros(0)
    t2 = float(np.dot(t, t))
    dof = 3.0 * float(t.sum()) ** 2 / t2 if t2 > 0.0 else math.inf
    return math.sqrt(max(total, 0.0)), dof


def subset_estimate(level_p: Sequence[float], level_cov: Sequence[float], confidence: float = 0.95,
                    sd_log: Optional[float] = None, dof: float = math.inf) -> Estimate:
    """Product of the level probabilities with its lognormal interval.

    ``sd_log`` is the standard deviation of ln P (:func:`ancestry_spread`;
    default: Au & Beck's Eq. 30 sum, sqrt(sum_j delta_j^2)) and ``dof`` the
    degrees of freedom of its square (the interval takes Student's t
    quantile; infinite: the normal's); the reported c.o.v. is the
    lognormal's, sqrt(e^{s^2} - 1). ``cov_au_beck`` is the Eq. (30) value
    itself, ``cov_upper`` the fully correlated sum_j delta_j.
    """
    p = float(np.prod(level_p)) if len(level_p) else math.nan
    d = np.asarray(level_cov, dtype=np.float64)
    au_beck = float(math.sqrt(np.sum(d * d)))
    s = au_beck if sd_log is None else float(sd_log)
    cov = math.sqrt(math.expm1(s * s)) if math.isfinite(s) else math.inf
    lo, hi = log_interval(p, s, confidence, dof)
    return Estimate(p, cov, lo, hi, confidence, "subset", cov_upper=float(np.sum(d)), cov_au_beck=au_beck,
                    sd_log=s, dof=float(dof))


__all__ = ["clopper_pearson", "lognormal_interval", "log_interval", "chain_cov", "ancestry_spread", "Estimate", "monte_carlo_estimate",
           "subset_estimate"]
