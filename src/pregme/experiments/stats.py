"""Statistics for comparing controllers over seeds: a bootstrap confidence interval of a mean and a
paired test (a leaf module: numbers in, numbers out; no simulator, no files).

Choices, stated once:

* **Confidence interval of a mean**: the bias-corrected and accelerated (BCa) bootstrap,
  ``scipy.stats.bootstrap(method="BCa")``, 95 %, 9 999 resamples by default, its resampling driven
  by a ``numpy.random.Generator`` seeded by ``seed`` (same data and seed, same interval, bit for
  bit). BCa rather than the plain percentile interval because per-trial errors are skewed (a long
  tail of bad flights) and BCa corrects the percentile interval's bias and skew to second order.
  With few trials (the benchmark's 10) every bootstrap interval is somewhat too narrow (coverage
  about 90 % for normal data at n = 10); the tests measure it. ``n < 2`` has no interval (NaN); a
  sample of identical values has the zero-width interval at that value.
* **Paired test over seeds**: the Wilcoxon signed-rank test on the per-seed differences
  ``a_i − b_i`` (``scipy.stats.wilcoxon``), two-sided by default. The same seed gives both
  controllers the same noise, initial perturbation and timing, so the pairs share everything but
  the controller; the test needs no normality, only a symmetric distribution of the differences.
  Exact p-values where scipy gives them (small n, no ties or zeros), the normal approximation
  otherwise (``method="auto"``). Zero differences are dropped (Wilcoxon's treatment); pairs where
  either value is not finite (a failed flight) are left out and counted in ``n_dropped``. With
  ``n`` pairs the smallest two-sided p is ``2 / 2^n`` (0.0625 at n = 5): fewer than six pairs can
  never show a difference at the 5 % level, and :meth:`PairedTest.sentence` says so.
* **Several comparisons at once** (a ranking of k controllers): :func:`holm` adjusts the p-values
  (Holm–Bonferroni step-down, which controls the family-wise error rate without assuming
  independence).
* **What the report prints** (:data:`MIN_N`): below five trials (or pairs) a report shows the mean
  alone and one line, :func:`too_few_text`, instead of an interval or a test: five is the least
  where a paired test can come near 5 % (2/2⁵ = 0.0625) and where a bootstrap interval is more than
  the spread of a handful of values. :func:`mean_text` and :func:`p_text` apply the rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pregme.errors import ConfigError

CONFIDENCE = 0.95
N_RESAMPLES = 9999
ALPHA = 0.05
#: The fewest trials (pairs) for which a report prints an interval or a test (module docstring).
MIN_N = 5


def too_few_text(n: int) -> str:
    """The one line a report prints instead of intervals and tests below :data:`MIN_N`."""
    return f"n = {n}: no interval or test (fewer than {MIN_N}); run `--trials 10`"


def mean_text(mean: float, low: float, high: float, n: int, digits: int = 2) -> str:
    """``"1.23 [1.10, 1.41]"`` with ``n >= MIN_N`` and a finite interval, else ``"1.23"``; ``"—"``
    without a mean."""
    if not math.isfinite(mean):
        return "—"
    if n >= MIN_N and math.isfinite(low) and math.isfinite(high):
        return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"
    return f"{mean:.{digits}f}"


def p_text(p: float | None, n: int) -> str:
    """A p-value for a table cell: ``"0.031"``, or ``"—"`` without one or with ``n < MIN_N``."""
    if p is None or not math.isfinite(p) or n < MIN_N:
        return "—"
    return f"{p:.2g}"


def _finite_1d(name: str, values) -> np.ndarray:
    try:
        x = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}={values!r} must be a sequence of numbers") from None
    if x.ndim != 1:
        raise ConfigError(f"{name} must be one-dimensional (got shape {x.shape})")
    return x


@dataclass(frozen=True)
class MeanCI:
    """The mean of a sample and its bootstrap confidence interval.

    Attributes
    ----------
    mean : float
        Sample mean of the finite values (NaN if none).
    low, high : float
        The interval's ends (NaN where ``n < 2``).
    n : int
        Finite values used.
    n_dropped : int
        Values left out because they were not finite (failed trials).
    confidence : float
        Nominal coverage, e.g. 0.95.
    method : str
        ``"BCa"`` or ``"percentile"``.
    """

    mean: float
    low: float
    high: float
    n: int
    n_dropped: int
    confidence: float
    method: str

    def text(self, digits: int = 2) -> str:
        """``"1.23 [1.10, 1.41]"`` (``"1.23"`` alone where there is no interval)."""
        if not math.isfinite(self.mean):
            return "–"
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def bootstrap_mean_ci(values, *, confidence: float = CONFIDENCE, n_resamples: int = N_RESAMPLES,
                      seed: int = 0, method: str = "BCa") -> MeanCI:
    """Mean of the finite ``values`` and its bootstrap confidence interval (module docstring).

    Parameters
    ----------
    values : sequence of float
        One number per trial; NaN/inf (failed trials) are left out and counted.
    confidence : float
        In (0, 1).
    n_resamples : int
        Bootstrap resamples (>= 100).
    seed : int
        Seed of the resampling generator.
    method : {"BCa", "percentile"}
    """
    from scipy import stats

    x = _finite_1d("values", values)
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise ConfigError(f"confidence={confidence!r} must be in (0, 1)")
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) or n_resamples < 100:
        raise ConfigError(f"n_resamples={n_resamples!r} must be an integer >= 100")
    if method not in ("BCa", "percentile"):
        raise ConfigError(f"method={method!r} must be 'BCa' or 'percentile'")
    finite = x[np.isfinite(x)]
    n, dropped = int(finite.size), int(x.size - finite.size)
    if n == 0:
        return MeanCI(math.nan, math.nan, math.nan, 0, dropped, confidence, method)
    mean = float(np.mean(finite))
    if n < 2:
        return MeanCI(mean, math.nan, math.nan, n, dropped, confidence, method)
    if np.all(finite == finite[0]):  # every resample has the same mean; BCa's acceleration is 0/0
        return MeanCI(mean, mean, mean, n, dropped, confidence, method)
    res = stats.bootstrap((finite,), np.mean, confidence_level=confidence, n_resamples=int(n_resamples),
                          method=method, vectorized=True, rng=np.random.default_rng(seed))
    low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return MeanCI(mean, low, high, n, dropped, confidence, method)


@dataclass(frozen=True)
class PairedTest:
    """A Wilcoxon signed-rank test of ``a`` against ``b`` on the same seeds.

    Attributes
    ----------
    n : int
        Pairs with both values finite (zero differences included).
    n_nonzero : int
        Pairs with a non-zero difference (what the test ranks).
    n_dropped : int
        Pairs left out because a value was not finite.
    statistic : float
        scipy's statistic (for two-sided: the smaller of the signed rank sums); NaN without pairs.
    p_value : float
        1.0 when every difference is zero; NaN with no pair at all.
    median_diff : float
        Median of ``a_i − b_i`` over the finite pairs (negative: ``a`` lower).
    mean_diff : float
        Mean of ``a_i − b_i``.
    alternative : str
        ``"two-sided"``, ``"less"`` (a lower) or ``"greater"``.
    """

    n: int
    n_nonzero: int
    n_dropped: int
    statistic: float
    p_value: float
    median_diff: float
    mean_diff: float
    alternative: str

    def significant(self, alpha: float = ALPHA) -> bool:
        """p < alpha (False when there is no p-value)."""
        return bool(math.isfinite(self.p_value) and self.p_value < alpha)

    @property
    def smallest_possible_p(self) -> float:
        """The smallest p-value any data could give with ``n_nonzero`` pairs (exact test)."""
        if self.n_nonzero == 0:
            return 1.0
        sides = 2.0 if self.alternative == "two-sided" else 1.0
        return min(1.0, sides / 2.0 ** self.n_nonzero)

    def sentence(self, name_a: str, name_b: str, *, unit: str = "cm", alpha: float = ALPHA,
                 p_value: float | None = None) -> str:
        """One sentence for a report: which is lower, by how much, the p-value, or that the
        difference is not significant (and why, when too few pairs could ever show one).

        ``p_value`` replaces the test's own (e.g. a Holm-adjusted one, :func:`holm`)."""
        p = self.p_value if p_value is None else p_value
        if self.n == 0:
            return f"{name_a} vs {name_b}: no seed where both flew"
        stats = f"median paired difference {self.median_diff:+.2f} {unit}, Wilcoxon p = {p:.3g}, n = {self.n}"
        if math.isfinite(p) and p < alpha:
            lower, higher = (name_a, name_b) if self.median_diff < 0 else (name_b, name_a)
            return f"{lower} is lower than {higher} ({stats})"
        why = (f"; {self.n_nonzero} non-zero pairs cannot reach p < {alpha:g}"
               if self.smallest_possible_p >= alpha else "")
        return f"{name_a} and {name_b} do not differ significantly ({stats}{why})"


def paired_test(a, b, *, alternative: str = "two-sided") -> PairedTest:
    """Wilcoxon signed-rank test of the per-seed values ``a`` against ``b`` (module docstring).

    Parameters
    ----------
    a, b : sequence of float
        Same length, element i from the same seed; NaN/inf (a failed flight) drops the pair.
    alternative : {"two-sided", "less", "greater"}
        ``"less"``: the alternative that ``a`` is lower.
    """
    from scipy import stats

    x, y = _finite_1d("a", a), _finite_1d("b", b)
    if x.shape != y.shape:
        raise ConfigError(f"a and b must pair up seed by seed (lengths {x.size} and {y.size})")
    if alternative not in ("two-sided", "less", "greater"):
        raise ConfigError(f"alternative={alternative!r} must be 'two-sided', 'less' or 'greater'")
    keep = np.isfinite(x) & np.isfinite(y)
    d = x[keep] - y[keep]
    n, dropped = int(d.size), int(x.size - d.size)
    nonzero = int(np.count_nonzero(d))
    if n == 0:
        return PairedTest(0, 0, dropped, math.nan, math.nan, math.nan, math.nan, alternative)
    median, mean = float(np.median(d)), float(np.mean(d))
    if nonzero == 0:
        return PairedTest(n, 0, dropped, 0.0, 1.0, median, mean, alternative)
    res = stats.wilcoxon(d, zero_method="wilcox", alternative=alternative, method="auto")
    return PairedTest(n, nonzero, dropped, float(res.statistic), float(res.pvalue), median, mean, alternative)


def holm(p_values) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values (same order as given; NaN stays NaN and is not counted).

    The i-th smallest of m p-values becomes ``max_{j<=i} min(1, (m − j + 1) p_(j))``: reject where
    the adjusted p is below alpha and the family-wise error rate is at most alpha.
    """
    p = _finite_1d("p_values", p_values)
    out = np.full(p.shape, math.nan)
    idx = np.flatnonzero(np.isfinite(p))
    if idx.size == 0:
        return out
    if np.any((p[idx] < 0) | (p[idx] > 1)):
        raise ConfigError(f"p_values={p_values!r} must lie in [0, 1]")
    order = idx[np.argsort(p[idx], kind="stable")]
    m = order.size
    adjusted = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(adjusted)
    return out
