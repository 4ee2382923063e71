"""Paired comparisons (docs/compare.md): the measures the paper judges a flight by, the band
each difference is judged with, and the verdicts.

A comparison changes one thing (lambda, the law, the gains) between two flights, a and its
baseline b, and judges every measure: tracking (RMS position and velocity error, the
settled position error), effort (||u||^2_L2 and its peak) and the success test. The band
of a difference d = a - b is its own numerical error, measured: both flights are flown again
at ``refine`` times the control rate, and the change of d, scaled by Richardson's factor
r/(r - 1) for an error of first order in the control period (the zero-order hold), estimates
the error of d. The two flights of a pair share gains, start, hold and rate, so their errors
move together and d's error is far smaller than the sum of theirs (``sum``, kept as an
option). A difference is clear when it exceeds its band, and then it has the same sign at
both rates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Mapping, NamedTuple, Optional

import numpy as np

from rmp.config.schema import CompareConfig

VERDICTS = ("better", "negligible", "tie", "worse", "failed", "unresolved")
OUTCOMES = ("better", "trade-off", "worse", "negligible", "tie", "failed", "unresolved")
KINDS = ("tracking", "effort", "success")
BANDS = ("paired", "sum", "fixed")
# a batch and its runs flown one by one agree to 1e-9 (relative) under jax, whose programs of
# other batch shapes round differently (docs/engine.md): no band is narrower than that
ROUNDING = 1e-9


@dataclass(frozen=True)
class Measure:
    """One measure of a flight: its label, unit, kind, the time series its per-sample shares
    are taken of (None: a single number) and whether higher is better (the success test)."""

    label: str
    unit: str
    kind: Literal["tracking", "effort", "success"]
    series: Optional[str] = None
    higher_is_better: bool = False
    segments: bool = True  # judged per segment (transient, rest, corridors) too


MEASURES = {
    "pos_rms": Measure("RMS position error", "m", "tracking", "pos"),
    "vel_rms": Measure("RMS velocity error", "m/s", "tracking", "vel"),
    "pos_settled": Measure("settled position error", "m", "tracking", segments=False),
    "u2_l2": Measure("effort ‖u‖²_L2", "", "effort", "u2"),
    "u2_peak": Measure("peak ‖u‖²", "", "effort"),
    "success": Measure("success test", "", "success", higher_is_better=True, segments=False),
}


@dataclass(frozen=True)
class Judgement:
    """One difference judged: d = a - b, the same difference at the finer rate (NaN with the
    fixed band), its extrapolation to a zero control period, the band and the verdict."""

    diff: float
    diff_fine: float
    diff_extrapolated: float
    band: float
    verdict: str


@dataclass(frozen=True)
class BandRule:
    """How a difference d = a - b is judged (``compare.band``). ``paired``: its band is d's own
    numerical error |d - d_fine| r/(r - 1), d_fine the same difference between both flights
    flown at ``refine`` times the control rate (beyond it, d has the same sign at both
    rates); ``sum``: the band is the sum of both flights' errors
    |m - m_fine| r/(r - 1); ``fixed``: max(absolute, relative * max(|a|, |b|)) with the
    absolute part ``position`` (m) or ``velocity`` (m/s) for those measures and none for
    effort. Every measured band adds the rounding term ROUNDING * max(|a|, |b|). A difference
    beyond its band but within ``practical`` * max(|a|, |b|) (compare.practical) is real but
    ``negligible``; the success test has no such threshold."""

    mode: Literal["paired", "sum", "fixed"]
    refine: int
    position: float
    velocity: float
    relative: float
    practical: float = 0.0

    @property
    def measured(self) -> bool:
        """Whether the band is measured by flights at ``refine`` times the rate."""
        return self.mode != "fixed"

    def error(self, coarse, fine):
        """The numerical error of ``coarse`` estimated from the same quantity at ``refine``
        times the rate: Richardson's |coarse - fine| r/(r - 1), for an error of first order in T."""
        r = self.refine
        return np.abs(np.asarray(coarse, dtype=float) - np.asarray(fine, dtype=float)) * r / (r - 1)

    def extrapolated(self, coarse, fine):
        """Richardson's extrapolation to T -> 0 of a first-order quantity: (r fine - coarse)/(r - 1)."""
        r = self.refine
        return (r * np.asarray(fine, dtype=float) - np.asarray(coarse, dtype=float)) / (r - 1)

    def band(self, name: str, a, b, fa=None, fb=None):
        """The band of the difference a - b of measure (or series) ``name``; ``fa``, ``fb`` the
        same flights at ``refine`` times the rate (arrays broadcast)."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        scale = np.maximum(np.abs(a), np.abs(b))
        if self.mode == "paired":
            return self.error(a - b, np.asarray(fa, dtype=float) - fb) + ROUNDING * scale
        if self.mode == "sum":
            return self.error(a, fa) + self.error(b, fb) + ROUNDING * scale
        absolute = {"pos": self.position, "vel": self.velocity}.get(name.split("_")[0], 0.0)
        if MEASURES.get(name, Measure("", "", "tracking")).kind == "success":
            absolute = 0.5
        return np.maximum(absolute, self.relative * scale)

    def direction(self, name: str, a, b, fa=None, fb=None, band=None):
        """-1 where a is clearly better than b, +1 where clearly worse, 0 where they tie (arrays
        broadcast; ``band`` when already computed). Beyond the paired band d keeps its sign at
        the finer rate: |d| > r/(r - 1) |d - d_fine| gives |d_fine| > |d|/r, of d's sign."""
        d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
        band = self.band(name, a, b, fa, fb) if band is None else np.asarray(band, dtype=float)
        clear = np.isfinite(band) & (np.abs(d) > band)
        sign = -1.0 if MEASURES.get(name, Measure("", "", "tracking")).higher_is_better else 1.0
        return np.where(clear, np.sign(d) * sign, 0.0).astype(int)

    def judge(self, name: str, a: float, b: float, fa=None, fb=None) -> Judgement:
        """Measure ``name`` of flight a against its baseline b (``fa``, ``fb``: both at the finer
        rate when the band is measured): better, tie or worse, or negligible when the difference
        is real but within the practical threshold (a success that holds at one rate only ties:
        its band is r/(r - 1) > 1)."""
        band = float(self.band(name, a, b, fa, fb))
        step = int(self.direction(name, a, b, fa, fb, band))
        d = float(a) - float(b)
        d_fine = float(fa) - float(fb) if self.measured else np.nan
        small = abs(d) <= self.practical * max(abs(float(a)), abs(float(b)))
        success = MEASURES.get(name, Measure("", "", "tracking")).kind == "success"
        verdict = "negligible" if step and small and not success else WORDS[step]
        return Judgement(d, d_fine, float(self.extrapolated(d, d_fine)), band, verdict)

    def practical_text(self) -> str:
        """The practical threshold in words."""
        return (
            f"a difference beyond its band but within {100 * self.practical:g} % of the larger value "
            "(compare.practical) is real but negligible"
        )

    def text(self) -> str:
        """The band in words, for the verdict's lead."""
        r = self.refine
        if self.mode == "paired":
            return (
                f"the difference's own numerical error, measured by flying both flights again at {r}× the "
                f"control rate (|d − d_fine|·{r}/{r - 1}, first order in the period); a difference beyond it "
                "has the same sign at both rates"
            )
        if self.mode == "sum":
            return (
                f"the sum of both flights' numerical errors, each measured against the same flight at {r}× "
                f"the control rate (|m − m_fine|·{r}/{r - 1}, first order in the period)"
            )
        return (
            f"max({1000 * self.position:g} mm, {100 * self.relative:g} %) in position, "
            f"max({100 * self.velocity:g} cm/s, {100 * self.relative:g} %) in velocity, "
            f"{100 * self.relative:g} % in effort (the fixed band of the earlier release)"
        )


WORDS = {-1: "better", 0: "tie", 1: "worse"}


def band_rule(c: CompareConfig) -> BandRule:
    """The BandRule of the ``compare`` section (compare.band, compare.refine, compare.tie,
    compare.practical)."""
    return BandRule(str(c.band), c.refine, c.tie.position, c.tie.velocity, c.tie.relative, c.practical)


class Shares(NamedTuple):
    """Shares of samples clearly better, tied, clearly worse."""

    better: float
    tied: float
    worse: float


def shares(direction: np.ndarray) -> Shares:
    """The :class:`Shares` of samples by their :meth:`BandRule.direction`."""
    d = np.asarray(direction)
    if not d.size:
        return Shares(0.0, 0.0, 0.0)
    return Shares(float(np.mean(d < 0)), float(np.mean(d == 0)), float(np.mean(d > 0)))


def kind_verdict(verdicts: list[str], both: str = "mixed") -> str:
    """One verdict for several: ``failed`` or ``unresolved`` if any is, ``both`` (``mixed``)
    when some are better and some worse, better or worse when the clear ones agree, else
    ``negligible`` if some differ within the practical threshold, else ``tie``."""
    found = set(verdicts)
    for stop in ("failed", "unresolved"):
        if stop in found:
            return stop
    if {"better", "worse"} <= found:
        return both
    for clear in ("better", "worse", "negligible"):
        if clear in found:
            return clear
    return "tie"


def outcome(verdicts: Mapping[str, str]) -> str:
    """The comparison's outcome from its measures' verdicts: ``failed`` if a flight did not fly
    to the end, ``unresolved`` if a flight ends otherwise at the finer rate, ``worse`` if it
    loses the success test its λ = 0 twin passes (whatever else improves), ``tie`` if every
    measure ties, ``negligible`` if the only real differences are within the practical
    threshold, ``better``/``worse`` if the clear ones agree, ``trade-off`` if some measures
    are better and others worse."""
    found = kind_verdict(list(verdicts.values()), both="trade-off")
    lost = verdicts.get("success") == "worse" and found not in ("failed", "unresolved")
    return "worse" if lost else found


CATEGORIES = ("both", "tracking", "effort", "negligible", "tie", "trade-off", "worse", "failed", "unresolved")


def category(kinds: Mapping[str, str]) -> str:
    """Where a comparison falls on a map: better in ``both`` tracking (the success test
    included) and effort, in ``tracking`` or ``effort`` alone, ``negligible`` (real
    differences within the practical threshold only), ``tie``, ``trade-off`` (better in one,
    worse in another), ``worse`` (also whenever the success test is lost), or ``failed`` /
    ``unresolved``."""
    found = set(kinds.values())
    for stop in ("failed", "unresolved"):
        if stop in found:
            return stop
    if kinds.get("success") == "worse":
        return "worse"
    worse = bool(found & {"worse", "mixed"})
    better = {k for k, v in kinds.items() if v in ("better", "mixed")}
    if worse and better:
        return "trade-off"
    if worse:
        return "worse"
    if not better:
        return "negligible" if "negligible" in found else "tie"
    tracking = bool(better & {"tracking", "success"})
    return "both" if tracking and "effort" in better else "tracking" if tracking else "effort"


def judge_pair(
    rule: BandRule, a: Mapping, b: Mapping, fa: Optional[Mapping] = None, fb: Optional[Mapping] = None
):
    """Every measure of one comparison of whole flights given by their measures (mappings with
    ``status`` and each name of MEASURES; ``fa``, ``fb`` the same flights at the finer rate):
    one row per measure (base, value, diff, the finer rate's diff and the extrapolated one,
    band, verdict), and the verdict of each kind."""
    rows, kinds = [], {}
    flew = a["status"] == "ok" and b["status"] == "ok"
    resolved = not rule.measured or (fa["status"] == a["status"] and fb["status"] == b["status"])
    for name, m in MEASURES.items():
        fine = (fa[name], fb[name]) if rule.measured else ()
        j = rule.judge(name, float(a[name]), float(b[name]), *fine)
        verdict = "failed" if not flew and m.kind != "success" else j.verdict if resolved else "unresolved"
        rows.append({"measure": name, "base": float(b[name]), "value": float(a[name])} | row_of(j, verdict))
    for kind in KINDS:
        kinds[kind] = kind_verdict([r["verdict"] for r in rows if MEASURES[r["measure"]].kind == kind])
    return rows, kinds


def row_of(j: Judgement, verdict: str) -> dict:
    """A judgement's columns in the tables (compare_paired.csv and the studies' own)."""
    return {
        "diff": j.diff,
        "diff_fine": j.diff_fine,
        "diff_extrapolated": j.diff_extrapolated,
        "band": j.band,
        "verdict": verdict,
    }


def holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values: max_{j <= i} min(1, (m - j + 1) p_(j)) in ascending order."""
    p = np.asarray(p, dtype=float)
    order = np.argsort(p, kind="stable")
    m = len(p)
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def benjamini_hochberg(p: np.ndarray) -> np.ndarray:
    """Benjamini and Hochberg's adjusted p-values (false discovery rate): the least over j >= i of
    min(1, m p_(j) / j), in ascending order."""
    p = np.asarray(p, dtype=float)
    order = np.argsort(p, kind="stable")
    m = len(p)
    scaled = m * p[order] / np.arange(1, m + 1)
    adjusted = np.minimum(1.0, np.minimum.accumulate(scaled[::-1])[::-1])
    out = np.empty(m)
    out[order] = adjusted
    return out


def rank_correlation(x, y) -> Optional[dict]:
    """Spearman's rank correlation of y with x and its p-value; None where there is no test
    (fewer than 3 samples, or a constant)."""
    from scipy.stats import spearmanr

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(y) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    rho, p = spearmanr(x, y)
    return {"samples": len(y), "spearman": float(rho), "p_value": float(p)}


def corrected(rows: list[dict], columns: list[str]):
    """The table of rank tests ``rows`` with Holm's and Benjamini-Hochberg's corrections over
    all of them (the family of tests)."""
    import pandas as pd

    table = pd.DataFrame(rows, columns=[*columns, "samples", "spearman", "p_value"])
    p = table["p_value"].to_numpy()
    return table.assign(p_holm=holm(p), p_bh=benjamini_hochberg(p))


def wilson(k, n, z: float = 1.959964) -> tuple[np.ndarray, np.ndarray]:
    """Wilson's 95 % score interval of a share k/n."""
    k, n = np.asarray(k, dtype=float), np.asarray(n, dtype=float)
    p = k / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    return np.maximum(centre - half, 0.0), np.minimum(centre + half, 1.0)


def row_measures(row) -> dict:
    """A flight's table row (score_batch's columns) as the mapping :func:`judge_pair` judges:
    its status and every measure of MEASURES (the settled error is pos_max_settled)."""
    return {"status": row["status"], "success": float(row["success"])} | {
        name: float(row["pos_max_settled" if name == "pos_settled" else name])
        for name in MEASURES
        if name != "success"
    }
