"""pregme.experiments.stats against cases with known answers: a textbook Wilcoxon example, exact
p-values by enumerating every sign pattern, shifted and unshifted pairs, the bootstrap interval
against the normal-theory one, its coverage, a hand-written BCa, and the small-n edges."""

import itertools
import math

import numpy as np
import pytest
from scipy import special

from pregme.errors import ConfigError
from pregme.experiments.stats import MeanCI, bootstrap_mean_ci, holm, paired_test

# Darwin's data on cross- vs self-fertilised plants, height differences (eighths of an inch),
# as analysed by Fisher; the signed-rank statistic is 24 and the exact two-sided p 0.041259765625
# (= 1352 / 32768: 676 of the 2^15 sign patterns have a rank sum of the negatives <= 24).
DARWIN = [6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75]


def exact_signed_rank_p(d) -> float:
    """Two-sided exact p of the signed-rank test by enumerating every sign pattern (no ties)."""
    ranks = np.argsort(np.argsort(np.abs(d))) + 1.0
    observed = min(ranks[np.asarray(d) > 0].sum(), ranks[np.asarray(d) < 0].sum())
    count = 0
    for signs in itertools.product((0, 1), repeat=len(d)):
        w_plus = float(np.dot(signs, ranks))
        if min(w_plus, ranks.sum() - w_plus) <= observed:
            count += 1
    return count / 2.0 ** len(d)


def test_wilcoxon_gives_the_textbook_answer_on_darwins_data():
    t = paired_test(DARWIN, np.zeros(len(DARWIN)))
    assert t.statistic == 24.0
    assert t.p_value == pytest.approx(0.041259765625, abs=1e-12)
    assert t.n == t.n_nonzero == 15
    assert t.significant()
    # one-sided: a greater than b has half the two-sided p
    assert paired_test(DARWIN, np.zeros(15), alternative="greater").p_value == pytest.approx(0.0206298828125)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_wilcoxon_p_matches_enumerating_every_sign_pattern(seed):
    rng = np.random.default_rng(seed)
    d = rng.normal(0.3, 1.0, 10)
    b = rng.uniform(1.0, 2.0, 10)
    assert paired_test(b + d, b).p_value == pytest.approx(exact_signed_rank_p(d), abs=1e-12)


def test_a_shifted_distribution_is_found_and_its_direction_named():
    rng = np.random.default_rng(5)
    b = rng.lognormal(0.0, 0.3, 20)  # e.g. one controller's per-seed errors, cm
    a = b - 0.3 + rng.normal(0.0, 0.1, 20)  # another that is 0.3 cm better on the same seeds
    t = paired_test(a, b)
    assert t.p_value < 1e-4
    assert t.median_diff == pytest.approx(-0.3, abs=0.1)
    assert t.sentence("a", "b").startswith("a is lower than b")
    assert paired_test(b, a).sentence("b", "a").startswith("a is lower than b")


def test_pairs_without_a_shift_are_not_called_different():
    rng = np.random.default_rng(6)
    b = rng.lognormal(0.0, 0.3, 20)
    a = b + rng.normal(0.0, 0.1, 20)
    t = paired_test(a, b)
    assert not t.significant()
    assert "do not differ significantly" in t.sentence("a", "b")


def test_pairing_matters_a_small_shift_under_large_seed_to_seed_spread():
    # Seed-to-seed spread 1 cm, shift 0.05 cm: unpaired it is invisible, paired it is plain.
    rng = np.random.default_rng(7)
    b = rng.normal(5.0, 1.0, 12)
    a = b + 0.05 + rng.normal(0.0, 0.005, 12)
    assert paired_test(a, b).p_value == pytest.approx(2.0 / 2 ** 12)


def test_five_pairs_can_never_be_significant_and_the_sentence_says_so():
    t = paired_test([1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 3.0, 4.0, 5.0, 6.0])
    assert t.p_value == pytest.approx(0.0625)
    assert t.smallest_possible_p == pytest.approx(0.0625)
    assert not t.significant()
    assert "5 non-zero pairs cannot reach p < 0.05" in t.sentence("a", "b")


def test_identical_results_have_p_one_and_failed_pairs_are_dropped():
    same = paired_test([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert (same.p_value, same.n, same.n_nonzero) == (1.0, 3, 0)
    t = paired_test([1.0, math.nan, 3.0, 4.0], [2.0, 2.0, math.inf, 5.0])
    assert (t.n, t.n_dropped) == (2, 2)
    none = paired_test([math.nan], [1.0])
    assert none.n == 0 and math.isnan(none.p_value)
    assert "no seed where both flew" in none.sentence("a", "b")


def test_zero_differences_are_dropped_before_ranking():
    d = [0.0, 0.0, 1.0, 2.0, -0.5, 3.0, 4.0, 5.0, 6.0]
    t = paired_test(d, np.zeros(9))
    assert (t.n, t.n_nonzero) == (9, 7)
    assert t.p_value == pytest.approx(exact_signed_rank_p([x for x in d if x != 0.0]), abs=1e-12)


def test_bad_pairs_raise_one_line_naming_the_parameter():
    with pytest.raises(ConfigError, match="pair up seed by seed"):
        paired_test([1.0, 2.0], [1.0])
    with pytest.raises(ConfigError, match="alternative="):
        paired_test([1.0], [1.0], alternative="lower")
    with pytest.raises(ConfigError, match="a=.*sequence of numbers"):
        paired_test(["x"], [1.0])


def test_bootstrap_interval_of_a_large_normal_sample_is_the_normal_theory_one():
    rng = np.random.default_rng(1)
    x = rng.normal(5.0, 2.0, 2000)
    ci = bootstrap_mean_ci(x, n_resamples=4000)
    half = 1.96 * np.std(x, ddof=1) / math.sqrt(x.size)  # 0.088
    assert ci.mean == pytest.approx(np.mean(x))
    assert ci.low == pytest.approx(ci.mean - half, abs=0.01)
    assert ci.high == pytest.approx(ci.mean + half, abs=0.01)
    assert (ci.n, ci.n_dropped, ci.method, ci.confidence) == (2000, 0, "BCa", 0.95)


def hand_bca(x, level, resamples, rng):
    """BCa interval written out (Efron & Tibshirani 1993, ch. 14): bias z0 from the share of
    resampled means below the mean, acceleration from the jackknife's skewness."""
    n = x.size
    means = x[rng.integers(0, n, (resamples, n))].mean(axis=1)
    z0 = special.ndtri(np.mean(means < x.mean()))
    jack = (x.sum() - x) / (n - 1)
    u = jack.mean() - jack
    a = np.sum(u ** 3) / (6.0 * np.sum(u ** 2) ** 1.5)
    ends = []
    for alpha in ((1 - level) / 2, (1 + level) / 2):
        z = special.ndtri(alpha)
        ends.append(np.quantile(means, special.ndtr(z0 + (z0 + z) / (1 - a * (z0 + z)))))
    return ends


def test_bca_matches_a_hand_written_bca_on_skewed_data_and_differs_from_percentile():
    rng = np.random.default_rng(2)
    x = rng.exponential(1.0, 25)  # skewed: a long tail of bad flights
    ours = bootstrap_mean_ci(x, n_resamples=40000, seed=3)
    low, high = hand_bca(x, 0.95, 40000, np.random.default_rng(4))
    assert ours.low == pytest.approx(low, abs=0.01)
    assert ours.high == pytest.approx(high, abs=0.015)
    perc = bootstrap_mean_ci(x, n_resamples=40000, seed=3, method="percentile")
    # skewed right: BCa moves both ends up relative to the percentile interval
    assert ours.low - perc.low > 0.02 and ours.high - perc.high > 0.02
    # and the interval is longer above the mean than below it
    assert ours.high - ours.mean > ours.mean - ours.low


def test_bootstrap_coverage_at_ten_trials_is_near_nominal():
    # 300 samples of n = 10 from N(0, 1): a 95 % interval must cover the true mean 0 in most of them;
    # the bootstrap is known to undercover at this n (about 0.90). Wrong level or a standard-error
    # interval of the wrong width would fall far outside [0.85, 0.98].
    rng = np.random.default_rng(8)
    covered = 0
    for k in range(300):
        ci = bootstrap_mean_ci(rng.normal(0.0, 1.0, 10), n_resamples=999, seed=k)
        covered += ci.low <= 0.0 <= ci.high
    assert 0.85 <= covered / 300 <= 0.98


def test_bootstrap_is_seeded_and_reproducible():
    x = np.random.default_rng(9).normal(1.0, 0.3, 10)
    a, b = bootstrap_mean_ci(x, seed=11), bootstrap_mean_ci(x, seed=11)
    assert (a.low, a.high) == (b.low, b.high)
    c = bootstrap_mean_ci(x, seed=12)
    assert (c.low, c.high) != (a.low, a.high)
    assert c.low == pytest.approx(a.low, abs=0.05)


def test_bootstrap_small_and_degenerate_samples():
    one = bootstrap_mean_ci([2.5, math.nan])
    assert (one.mean, one.n, one.n_dropped) == (2.5, 1, 1)
    assert math.isnan(one.low) and math.isnan(one.high)
    assert one.text() == "2.50"
    flat = bootstrap_mean_ci([1.0, 1.0, 1.0])
    assert (flat.low, flat.mean, flat.high) == (1.0, 1.0, 1.0)
    empty = bootstrap_mean_ci([math.nan, math.inf])
    assert empty.n == 0 and math.isnan(empty.mean) and empty.text() == "–"
    two = bootstrap_mean_ci([1.0, 3.0], n_resamples=999)
    assert 1.0 <= two.low <= two.mean == 2.0 <= two.high <= 3.0


def test_bootstrap_text_and_bad_input():
    assert MeanCI(1.234, 1.1, 1.41, 10, 0, 0.95, "BCa").text() == "1.23 [1.10, 1.41]"
    with pytest.raises(ConfigError, match="confidence=1.5"):
        bootstrap_mean_ci([1.0, 2.0], confidence=1.5)
    with pytest.raises(ConfigError, match="n_resamples=10"):
        bootstrap_mean_ci([1.0, 2.0], n_resamples=10)
    with pytest.raises(ConfigError, match="method='bca'"):
        bootstrap_mean_ci([1.0, 2.0], method="bca")
    with pytest.raises(ConfigError, match="one-dimensional"):
        bootstrap_mean_ci([[1.0, 2.0]])


def test_holm_adjusts_a_known_family():
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> running max
    adjusted = holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, math.nan, 0.9]) == pytest.approx([1.0, math.nan, 1.0], nan_ok=True)
    assert holm([0.3, 0.3]) == pytest.approx([0.6, 0.6])
    with pytest.raises(ConfigError, match="p_values="):
        holm([1.5])
