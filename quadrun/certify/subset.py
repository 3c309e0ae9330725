"""Subset simulation (Au & Beck 2001) over standard-normal inputs z, for any performance g(z).

The event is {g(z) > threshold}. Level 0 draws N independent z (plain
Monte Carlo); each next level conditions on the intermediate event
{g > b_j}, where b_j leaves the fraction p0 of the previous level's
samples above it, and refills N samples by Markov chains started from
those seeds (:mod:`quadrun.certify.mcmc`): each seed starts one chain, the
seed being the chain's first state, so a level costs N - N p0 new
evaluations. It stops when at least N p0 samples of a level exceed the
threshold (P = P(F_j) * (count / N)), when the curve is deep enough
(``min_probability``), or at ``max_levels``.

Ties: b_j is the midpoint of the (N p0)-th and (N p0 + 1)-th largest
values, so exactly N p0 samples are above it unless values tie there; with
ties the level probability is the actual fraction above b_j (fewer seeds,
longer chains), and a level with no sample above b_j stops the run
(``stalled``).

The algorithm is written against a *problem* (anything with ``dim``,
``root_z(i)``, ``evaluate_roots(indices)`` and ``evaluate_chains(level,
tasks)``): the analytic tests evaluate g in numpy, ``quadrun certify``
flies it on the sweep executors. Both run a chain with :func:`run_chain`,
so the MCMC rule is written once. Decisions depend only on the values of g
and the seed (proposal noise is keyed, :func:`~quadrun.certify.mcmc.proposal_noise`),
never on timing or worker count: the estimate is bit-identical however it
is evaluated. ``known`` evaluations (from a checkpoint) are replayed
instead of evaluated, which is how ``--resume`` continues a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Protocol, Sequence

import numpy as np

from quadrun.certify.estimate import Estimate, ancestry_spread, chain_cov, lognormal_interval, subset_estimate
from quadrun.certify.mcmc import AdaptiveScale, chain_order, pcn_move, proposal_noise


@dataclass(frozen=True)
class Outcome:
    """One evaluation of g. Failed evaluations carry ``g = +inf`` (counted in the event)."""

    g: float
    status: str = "ok"  # ok | diverged | failed
    message: str = ""
    z_hash: str = ""
    metric: float = math.nan  # the user's metric (g may be a surrogate, e.g. -min_altitude)
    wall_s: float = math.nan
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ChainTask:
    """One Markov chain of a level: ``moves`` pCN moves from ``z0`` restricted to g > ``threshold``."""

    level: int
    chain: int
    seed_fid: int
    threshold: float
    sigma: float
    moves: int
    seed: int
    z0: Any = None  # the seed state's z (numpy float64), filled by the engine


def run_chain(task: ChainTask, z0: np.ndarray, evaluate: Callable[[np.ndarray], Outcome],
              on_candidate: Optional[Callable[[int, np.ndarray], None]] = None) -> list[Outcome]:
    """Run one chain: candidate ``t`` = pcn_move(state, xi(level, chain, t), sigma), accepted iff g > threshold.

    A NaN g is rejected; a failed evaluation (g = +inf) is accepted.
    """
    z = np.asarray(z0, dtype=np.float64)
    outs: list[Outcome] = []
    for t in range(1, task.moves + 1):
        xi = proposal_noise(task.seed, task.level, task.chain, t, z.size)
        cand = pcn_move(z, xi, task.sigma)
        if on_candidate is not None:
            on_candidate(t, cand)
        out = evaluate(cand)
        outs.append(out)
        if out.g > task.threshold:
            z = cand
    return outs


class Problem(Protocol):
    dim: int

    def root_z(self, index: int) -> np.ndarray: ...

    def evaluate_roots(self, indices: Sequence[int]) -> list[Outcome]: ...

    def evaluate_chains(self, level: int, tasks: Sequence[ChainTask]) -> list[list[Outcome]]: ...


@dataclass(frozen=True)
class SubsetSettings:
    n: int = 1000  # samples per level
    p0: float = 0.1
    threshold: Optional[float] = None  # event g > threshold; None: curve only
    min_probability: Optional[float] = None  # stop once a level's conditioning probability <= min_probability / p0
    max_levels: int = 10  # levels including level 0
    seed: int = 0
    adapt_group: Optional[int] = None  # chains per adaptation group (None: 10 % of the chains)
    initial_scale: float = 0.6
    target_acceptance: float = 0.44
    confidence: float = 0.95
    monte_carlo: bool = False  # level 0 only


@dataclass
class Flight:
    """One evaluation as the run folder records it."""

    fid: int
    level: int
    chain: int  # -1 on level 0
    step: int  # level 0: sample index; else move number 1..moves
    parent: int  # the chain state the candidate was proposed from (-1 on level 0)
    sigma: float
    threshold: float  # of the level (-inf on level 0)
    outcome: Outcome
    accepted: bool


@dataclass
class Level:
    """One level's samples and what was decided from them."""

    index: int
    threshold: float  # b_j: its samples are conditional on g > b_j (-inf for level 0)
    chains: list[list[int]]  # state fids per chain, seed first (level 0: one chain per sample)
    g: np.ndarray  # g of the samples, chain by chain
    flights: int  # new evaluations on this level
    acceptance: float = math.nan
    sigma_start: float = math.nan
    sigma_end: float = math.nan
    groups: list[dict] = field(default_factory=list)
    # filled when the next threshold is decided
    next_threshold: float = math.nan
    p: float = math.nan  # fraction of this level's samples above next_threshold
    cov: float = math.nan
    gamma: float = math.nan
    p_cond: float = 1.0  # P(g > threshold) estimate (product of the previous levels' p)

    def indicator(self, x: float) -> list[np.ndarray]:
        """Per chain, which states have g > x (the sequences :func:`chain_cov` reads)."""
        cuts = np.cumsum([len(ch) for ch in self.chains])[:-1]
        return np.split(self.g > x, cuts)

    def as_dict(self) -> dict:
        return {"level": self.index, "threshold": self.threshold, "samples": int(self.g.size),
                "flights": self.flights, "chains": len(self.chains), "acceptance": self.acceptance,
                "sigma_start": self.sigma_start, "sigma_end": self.sigma_end, "next_threshold": self.next_threshold,
                "p": self.p, "cov": self.cov, "gamma": self.gamma, "p_conditioning": self.p_cond,
                "groups": self.groups}


@dataclass
class SubsetResult:
    status: str  # reached | curve | bound | stalled
    estimate: Optional[Estimate]
    levels: list[Level]
    flights: list[Flight]
    settings: SubsetSettings
    statement: str = ""
    event_hits: int = 0  # samples of the last level in the event
    z_of: Optional[Callable[[int], np.ndarray]] = None  # rebuild a flight's z from its recipe

    @property
    def n_flights(self) -> int:
        return len(self.flights)

    @property
    def failed(self) -> int:
        return sum(1 for f in self.flights if f.outcome.status == "failed")

    def curve(self, points_per_level: int = 60) -> "ExceedanceCurve":
        return exceedance_curve(self.levels, self.settings.n, self.settings.confidence, points_per_level)


def next_threshold(g: np.ndarray, nc: int) -> float:
    """b with exactly ``nc`` values of ``g`` above it (midpoint of the nc-th and nc+1-th largest), ties aside."""
    s = np.sort(g)[::-1]
    hi, lo = s[nc - 1], s[nc]
    if math.isinf(hi) and not math.isinf(lo):
        return float(np.nextafter(lo, math.inf))
    if math.isinf(lo) and lo > 0:
        return math.inf
    return float(lo + 0.5 * (hi - lo))


def chain_lengths(n: int, n_chains: int) -> list[int]:
    """N samples over n_chains chains: lengths differ by at most one (longer chains first)."""
    base, extra = divmod(n, n_chains)
    return [base + (1 if c < extra else 0) for c in range(n_chains)]


class _Engine:
    def __init__(self, settings: SubsetSettings, problem: Problem, known: Optional[dict] = None,
                 on_level: Optional[Callable[["_Engine", Level], None]] = None, progress=None):
        self.s = settings
        self.problem = problem
        self.known = known or {}
        self.on_level = on_level
        self.progress = progress
        self.flights: list[Flight] = []
        self.levels: list[Level] = []
        self.memo: dict[int, np.ndarray] = {}
        self.scale = AdaptiveScale(settings.initial_scale, settings.target_acceptance)
        self.replayed = 0
        self.terms: list[tuple[int, np.ndarray, np.ndarray]] = []  # levels in the estimate (ancestry_spread)
        self._anc: dict[int, np.ndarray] = {}

    # ---------------------------------------------------------------- states
    def z_of(self, fid: int) -> np.ndarray:
        """z of a chain state, rebuilt from its recipe (root draw, then accepted pCN moves)."""
        path = []
        f = fid
        while f not in self.memo:
            fl = self.flights[f]
            if fl.level == 0:
                self.memo[f] = np.asarray(self.problem.root_z(fl.step), dtype=np.float64)
                break
            path.append(f)
            f = fl.parent
        z = self.memo[f]
        for f in reversed(path):
            fl = self.flights[f]
            z = pcn_move(z, proposal_noise(self.s.seed, fl.level, fl.chain, fl.step, self.problem.dim), fl.sigma)
            self.memo[f] = z
        return self.memo[fid]

    def ancestors(self, fids: np.ndarray, level: int) -> np.ndarray:
        """The flight each of ``fids`` descends from that was made at level <= ``level``."""
        arr = self._anc.get(level)
        n = len(self.flights)
        if arr is None or arr.size < n:
            old = arr if arr is not None else np.empty(0, dtype=np.int64)
            arr = np.empty(n, dtype=np.int64)
            arr[:old.size] = old
            for f in range(old.size, n):
                fl = self.flights[f]
                arr[f] = f if fl.level <= level else arr[fl.parent]
            self._anc[level] = arr
        return arr[np.asarray(fids, dtype=np.int64)]

    def _term(self, lvl: Level, x: float, p: float) -> None:
        fids = np.array([f for ch in lvl.chains for f in ch], dtype=np.int64)
        if p > 0:
            self.terms.append((lvl.index, fids, ((lvl.g > x).astype(np.float64) - p) / (self.s.n * p)))

    def _add(self, **kw) -> Flight:
        fl = Flight(fid=len(self.flights), **kw)
        self.flights.append(fl)
        return fl

    # ---------------------------------------------------------------- levels
    def level0(self) -> Level:
        n = self.s.n
        key = [(0, -1, i) for i in range(n)]
        if all(k in self.known for k in key):
            outs = [self.known[k] for k in key]
            self.replayed += n
        else:
            if self.progress:
                self.progress.level_start(0, n)
            outs = self.problem.evaluate_roots(list(range(n)))
        fids = [self._add(level=0, chain=-1, step=i, parent=-1, sigma=math.nan, threshold=-math.inf, outcome=o,
                          accepted=True).fid for i, o in enumerate(outs)]
        g = np.array([o.g for o in outs], dtype=np.float64)
        return Level(0, -math.inf, [[f] for f in fids], g, flights=n)

    def level(self, j: int, b: float, seeds: list[int]) -> Level:
        s = self.s
        order = chain_order(s.seed, j, len(seeds))
        seeds = [seeds[i] for i in order]
        lengths = chain_lengths(s.n, len(seeds))
        group = s.adapt_group or max(1, int(round(0.1 * len(seeds))))
        self.scale.start_level()
        sigma_start = self.scale.sigma
        chains: list[list[int]] = [[sd] for sd in seeds]
        new = 0
        accepted_total = 0
        groups = []
        fly = self.progress is not None and not all(
            (j, c, t) in self.known for c in range(len(seeds)) for t in range(1, lengths[c]))
        if fly and self.progress:
            self.progress.level_start(j, sum(L - 1 for L in lengths))
        for g0 in range(0, len(seeds), group):
            members = list(range(g0, min(g0 + group, len(seeds))))
            sigma = self.scale.sigma
            tasks = [ChainTask(j, c, seeds[c], b, sigma, lengths[c] - 1, s.seed) for c in members]
            keys = [[(j, c, t) for t in range(1, lengths[c])] for c in members]
            if all(k in self.known for ks in keys for k in ks):
                results = [[self.known[k] for k in ks] for ks in keys]
                self.replayed += sum(len(ks) for ks in keys)
            else:
                tasks = [ChainTask(t.level, t.chain, t.seed_fid, t.threshold, t.sigma, t.moves, t.seed,
                                   z0=self.z_of(t.seed_fid)) for t in tasks]
                results = self.problem.evaluate_chains(j, tasks)
            acc = moves = 0
            for task, outs in zip(tasks, results):
                state = task.seed_fid
                for t, o in enumerate(outs, start=1):
                    ok = bool(o.g > b)
                    fl = self._add(level=j, chain=task.chain, step=t, parent=state, sigma=sigma, threshold=b,
                                   outcome=o, accepted=ok)
                    if ok:
                        state = fl.fid
                        acc += 1
                    moves += 1
                    chains[task.chain].append(state)
            new += moves
            accepted_total += acc
            rate = acc / moves if moves else math.nan
            groups.append({"chains": len(members), "sigma": sigma, "acceptance": rate})
            if moves:
                self.scale.update(rate)
        g = np.array([self.flights[f].outcome.g for ch in chains for f in ch], dtype=np.float64)
        return Level(j, b, chains, g, flights=new, acceptance=accepted_total / new if new else math.nan,
                     sigma_start=sigma_start, sigma_end=self.scale.sigma, groups=groups)

    def _done(self, lvl: Level) -> None:
        self.levels.append(lvl)
        if self.on_level is not None:
            self.on_level(self, lvl)
        # only the seeds of the next level need their z; older states are rebuilt on demand
        keep = {f for ch in lvl.chains for f in ch}
        self.memo = {f: z for f, z in self.memo.items() if f in keep}

    def run(self) -> SubsetResult:
        s = self.s
        nc = int(round(s.p0 * s.n))
        lvl = self.level0()
        p_cond = 1.0
        covs: list[float] = []
        ps: list[float] = []
        while True:
            lvl.p_cond = p_cond
            hits = int(np.sum(lvl.g > s.threshold)) if s.threshold is not None else 0
            last_allowed = s.monte_carlo or lvl.index >= s.max_levels - 1
            if s.threshold is not None and (hits >= nc or last_allowed):
                p, cov, gamma = chain_cov(lvl.indicator(s.threshold))
                lvl.next_threshold, lvl.p, lvl.cov, lvl.gamma = s.threshold, p, cov, gamma
                self._done(lvl)
                if hits == 0:
                    return self._finish("bound", ps, covs, lvl, hits)
                ps.append(p)
                covs.append(cov)
                self._term(lvl, s.threshold, p)
                return self._finish("reached", ps, covs, lvl, hits)
            if s.threshold is None and (last_allowed or (s.min_probability is not None
                                                         and p_cond <= s.min_probability / s.p0)):
                self._done(lvl)
                return self._finish("curve", ps, covs, lvl, 0)
            b = next_threshold(lvl.g, nc)
            seeds = [f for ch in lvl.chains for f in ch if self.flights[f].outcome.g > b]
            if not seeds or not (b > lvl.threshold):
                lvl.next_threshold = b
                self._done(lvl)
                return self._finish("stalled", ps, covs, lvl, 0)
            p, cov, gamma = chain_cov(lvl.indicator(b))
            lvl.next_threshold, lvl.p, lvl.cov, lvl.gamma = b, p, cov, gamma
            ps.append(p)
            covs.append(cov)
            self._term(lvl, b, p)
            self._done(lvl)
            p_cond *= p
            lvl = self.level(lvl.index + 1, b, seeds)

    def _finish(self, status: str, ps, covs, last: Level, hits: int) -> SubsetResult:
        s = self.s
        est = None
        statement = ""
        if status == "reached":
            est = subset_estimate(ps, covs, s.confidence, *self._spread(covs)) if not s.monte_carlo else None
            if s.monte_carlo:
                from quadrun.certify.estimate import monte_carlo_estimate

                est = monte_carlo_estimate(hits, s.n, s.confidence)
        elif status == "stalled" and s.threshold is None:
            statement = (f"level {last.index} stalled (no sample above its next threshold: values tie or cannot "
                         f"grow); the curve ends at P = {last.p_cond:.3g}")
        elif status in ("bound", "stalled") and s.threshold is not None:
            # P(event) <= P(g > last threshold): the probability the run did reach
            if s.monte_carlo:
                from quadrun.certify.estimate import monte_carlo_estimate

                est = monte_carlo_estimate(0, s.n, s.confidence)
            else:
                est = subset_estimate(ps, covs, s.confidence, *self._spread(covs)) if ps else None
            statement = self._bound_statement(status, last, est)
        return SubsetResult(status, est, self.levels, self.flights, s, statement, hits, z_of=self.z_of)

    def _spread(self, covs) -> tuple[float, float]:  # the standard deviation of ln P and its degrees of freedom
        return ancestry_spread(self.terms, self.ancestors, covs)

    def _bound_statement(self, status: str, last: Level, est: Optional[Estimate]) -> str:
        s = self.s
        why = (f"no sample reached the event within {len(self.levels)} level(s) (max_levels = {s.max_levels})"
               if status == "bound" else
               f"level {last.index} stalled: no sample above its next threshold (values tie or cannot grow)")
        if s.monte_carlo:
            return f"{why}: 0 hits in {s.n} flights, P < {est.upper:.3g} ({100 * s.confidence:g} % upper bound)"
        if est is None:
            return f"{why}: P(event) < 1 is all that can be said"
        return (f"{why}: P(event) <= P(g > {last.threshold:.6g}) = {est.probability:.3g} "
                f"(upper {100 * s.confidence:g} % limit {est.upper:.3g})")


def subset_simulation(settings: SubsetSettings, problem: Problem, *, known: Optional[dict] = None,
                      on_level: Optional[Callable] = None, progress=None) -> SubsetResult:
    """Run subset simulation (or plain Monte Carlo with ``settings.monte_carlo``).

    ``known`` maps ``(level, chain, step)`` (level 0: ``(0, -1, i)``) to the
    :class:`Outcome` of evaluations already made (a checkpoint): whole
    groups found there are not evaluated again. ``on_level(engine, level)``
    is called as each level is complete (checkpointing).
    """
    s = settings
    if not (0 < s.p0 <= 0.5):
        raise ValueError(f"p0 must be in (0, 0.5], got {s.p0}")
    if s.n * s.p0 < 2 or s.n < 2 / s.p0:
        raise ValueError(f"samples per level must be >= 2/p0 = {2 / s.p0:g}, got {s.n}")
    return _Engine(settings, problem, known, on_level, progress).run()


# --------------------------------------------------------------------------- the exceedance curve
@dataclass
class ExceedanceCurve:
    x: np.ndarray
    p: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    level: np.ndarray

    def frame(self):
        import pandas as pd

        return pd.DataFrame({"x": self.x, "p": self.p, "lower": self.lower, "upper": self.upper,
                             "level": self.level})


def exceedance_curve(levels: Sequence[Level], n: int, confidence: float = 0.95,
                     points_per_level: int = 60) -> ExceedanceCurve:
    """P(g > x) from every level of one run, with pointwise intervals.

    Level j's samples (conditional on g > b_j) give P(g > x) = P(F_j) *
    (fraction of its samples above x) for b_j <= x < b_{j+1} (the last
    level: every x >= b_j). The c.o.v. at x combines the levels' c.o.v.
    up to b_j with that of the fraction (chain correlation included,
    :func:`chain_cov`); intervals as for the estimate (lognormal). Points
    are taken at up to ``points_per_level`` sample values per level,
    evenly spaced in the fraction.
    """
    xs, ps, los, his, lv = [], [], [], [], []
    cov2 = 0.0
    for j, lvl in enumerate(levels):
        lo_x = lvl.threshold
        hi_x = levels[j + 1].threshold if j + 1 < len(levels) else math.inf
        vals = np.sort(lvl.g[np.isfinite(lvl.g)])
        vals = vals[(vals >= lo_x) & (vals < hi_x)] if j else vals[vals < hi_x]
        if vals.size:
            picks = np.unique(np.linspace(0, vals.size - 1, min(points_per_level, vals.size)).astype(int))
            for x in vals[picks]:
                x = float(x)
                frac, c, _ = chain_cov(lvl.indicator(x))
                if frac <= 0:
                    continue
                p = lvl.p_cond * frac
                total = math.sqrt(cov2 + c * c)
                lo, hi = lognormal_interval(p, total, confidence)
                xs.append(x)
                ps.append(p)
                los.append(lo)
                his.append(hi)
                lv.append(j)
        if math.isfinite(lvl.cov):
            cov2 += lvl.cov ** 2
    return ExceedanceCurve(np.array(xs), np.array(ps), np.array(los), np.array(his), np.array(lv, dtype=int))


__all__ = ["Outcome", "ChainTask", "run_chain", "SubsetSettings", "SubsetResult", "Level", "Flight",
           "subset_simulation", "exceedance_curve", "ExceedanceCurve", "next_threshold", "chain_lengths"]
