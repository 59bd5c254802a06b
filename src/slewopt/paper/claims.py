"""The paper's quantitative claims beside slewopt's numbers, with a verdict derived from them.

Every :class:`Claim` carries the paper's value, slewopt's, how the two are compared and the
tolerance; its :attr:`~Claim.deviation`, :attr:`~Claim.verdict` and :attr:`~Claim.reason` are
computed from those numbers only (change a tolerance and the verdict follows):

* ``"rel"``: ``|slewopt - paper| / |paper|``; ``"abs"``: ``|slewopt - paper|``;
* ``"log10"``: ``|log10 slewopt - log10 paper|`` (orders of magnitude);
* ``"at_least"`` / ``"at_most"``: the paper's value is a bound, the deviation is how far
  slewopt's value falls on the wrong side of it (0 when it satisfies it).

Verdict: *reproduced* when the deviation is within the tolerance, *partly* within
``PARTLY_FACTOR`` times it, *not reproduced* beyond. Where the paper is silent, a claim names the
value slewopt assumed and where that is documented (``assumed``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["COMPARISONS", "PARTLY_FACTOR", "VERDICTS", "Assumption", "Claim", "claims_json",
           "claims_markdown", "claims_table"]

COMPARISONS = ("rel", "abs", "log10", "at_least", "at_most")
VERDICTS = ("reproduced", "partly", "not reproduced")
PARTLY_FACTOR = 2.0
"""A deviation within this many tolerances is *partly* reproduced."""


@dataclass(frozen=True)
class Assumption:
    """A value the paper does not give, the one slewopt used, and where it is documented."""

    what: str
    value: str
    where: str


@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper and slewopt's value for it.

    Attributes
    ----------
    key : str
        Stable identifier (e.g. ``"law1_overshoot"``).
    claim : str
        What the paper says, in one line.
    source : str
        Where (figure, equation, section).
    quantity : str
        What is compared, with the conditions slewopt computed it in.
    unit : str
        Unit of both values (``""`` for ratios and counts).
    paper : float
        The paper's value (or bound).
    paper_text : str
        The paper's value as printed (``"~10 deg"``, ``"3 orders of magnitude"``).
    slewopt : float
        slewopt's value.
    comparison : str
        One of :data:`COMPARISONS`.
    tolerance : float
        In the comparison's measure (a fraction for ``"rel"``, orders for ``"log10"``, the unit
        otherwise), ``>= 0``.
    assumed : str
        Where the paper is silent: the values slewopt assumed for this row (see the
        assumptions list for where each is documented); ``""`` if none.
    note : str
        One short clause on why the numbers differ, shown when the claim is not reproduced.
    """

    key: str
    claim: str
    source: str
    quantity: str
    unit: str
    paper: float
    paper_text: str
    slewopt: float
    comparison: str
    tolerance: float
    assumed: str = ""
    note: str = ""

    def __post_init__(self) -> None:
        if self.comparison not in COMPARISONS:
            raise ValueError(f"claim {self.key!r}: comparison = {self.comparison!r}: must be one "
                             f"of {', '.join(COMPARISONS)}")
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0):
            raise ValueError(f"claim {self.key!r}: tolerance = {self.tolerance!r}: must be a "
                             "finite number >= 0")
        if not math.isfinite(self.paper):
            raise ValueError(f"claim {self.key!r}: paper = {self.paper!r}: must be finite")
        if self.comparison == "rel" and self.paper == 0:
            raise ValueError(f"claim {self.key!r}: a relative comparison needs paper != 0")
        if self.comparison == "log10" and not self.paper > 0:
            raise ValueError(f"claim {self.key!r}: a log10 comparison needs paper > 0")

    @property
    def deviation(self) -> float:
        """How far slewopt's value is from the paper's, in the comparison's measure (``inf``
        when slewopt's value is not finite, or not positive for ``"log10"``)."""
        s, p = self.slewopt, self.paper
        if not math.isfinite(s):
            return math.inf
        if self.comparison == "rel":
            return abs(s - p) / abs(p)
        if self.comparison == "abs":
            return abs(s - p)
        if self.comparison == "log10":
            return abs(math.log10(s) - math.log10(p)) if s > 0 else math.inf
        if self.comparison == "at_least":
            return max(0.0, p - s)
        return max(0.0, s - p)

    @property
    def verdict(self) -> str:
        """``"reproduced"``, ``"partly"`` or ``"not reproduced"`` (see the module docstring)."""
        d = self.deviation
        if d <= self.tolerance:
            return "reproduced"
        if d <= PARTLY_FACTOR * self.tolerance:
            return "partly"
        return "not reproduced"

    @property
    def reason(self) -> str:
        """One line: the measure, its value against the tolerance, and the note if the claim is
        not fully reproduced."""
        d, tol, u = self.deviation, self.tolerance, f" {self.unit}" if self.unit else ""
        n = _digits(self)
        measure = {
            "rel": (f"|{_g(self.slewopt, n)} - {_g(self.paper, n)}| / {_g(abs(self.paper))} = "
                    f"{_pct(d)}", _pct(tol)),
            "abs": (f"|{_g(self.slewopt)} - {_g(self.paper)}| = {_g(d)}{u}", f"{_g(tol)}{u}"),
            "log10": (f"|log10 {_g(self.slewopt)} - log10 {_g(self.paper)}| = {d:.2f} orders",
                      f"{tol:g} orders"),
            "at_least": (f"{_g(self.slewopt)}{u} is {_g(d)}{u} below the bound >= "
                         f"{_g(self.paper)}{u}", f"the slack {_g(tol)}{u}"),
            "at_most": (f"{_g(self.slewopt)}{u} is {_g(d)}{u} above the bound <= "
                        f"{_g(self.paper)}{u}", f"the slack {_g(tol)}{u}"),
        }[self.comparison]
        v = self.verdict
        bound = self.comparison in ("at_least", "at_most")
        rel = ("within" if v == "reproduced" else "beyond") if bound else (
            "<=" if v == "reproduced" else ">")
        text = f"{measure[0]}, {rel} {measure[1]}" if bound else f"{measure[0]} {rel} {measure[1]}"
        if self.comparison in ("at_least", "at_most") and d == 0:
            op = ">=" if self.comparison == "at_least" else "<="
            text = f"{_g(self.slewopt)}{u} {op} {_g(self.paper)}{u}: the bound holds"
        if v == "partly":
            text += f" (within {PARTLY_FACTOR:g}x)"
        if v != "reproduced" and self.note:
            text += f": {self.note}"
        return text

    def as_dict(self) -> dict:
        """Every field plus ``deviation``, ``verdict`` and ``reason`` (JSON-ready)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d.update(deviation=self.deviation, verdict=self.verdict, reason=self.reason)
        return d


def _g(x: float, digits: int = 4) -> str:
    return ("inf" if x > 0 else "-inf") if not math.isfinite(x) else f"{x:.{digits}g}"


def _digits(c: Claim) -> int:
    """Significant digits that show a deviation of the size of the tolerance."""
    if c.comparison == "rel" and 0 < c.tolerance < 1e-4:
        return min(15, 2 + math.ceil(-math.log10(c.tolerance)))
    return 4


def _pct(x: float) -> str:
    return "inf" if not math.isfinite(x) else f"{100 * x:.3g} %"


def claims_table(claims: Sequence[Claim]) -> str:
    """A plain-text table (what the command prints): claim, paper, slewopt, tolerance,
    verdict."""
    rows = [[c.key, c.paper_text, f"{_g(c.slewopt, _digits(c))} {c.unit}".strip(), _tol(c),
             c.verdict] for c in claims]
    head = ["claim", "paper", "slewopt", "tolerance", "verdict"]
    w = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(n) for h, n in zip(head, w, strict=True)),
             "  ".join("-" * n for n in w)]
    lines += ["  ".join(c.ljust(n) for c, n in zip(r, w, strict=True)) for r in rows]
    return "\n".join(lines)


def _tol(c: Claim) -> str:
    rel = f"{c.tolerance:.3g} rel" if c.tolerance < 1e-4 else f"{_pct(c.tolerance)} rel"
    return {"rel": rel, "abs": f"{_g(c.tolerance)} {c.unit}".strip(),
            "log10": f"{c.tolerance:g} orders",
            "at_least": f">= {_g(c.paper)} - {_g(c.tolerance)}",
            "at_most": f"<= {_g(c.paper)} + {_g(c.tolerance)}"}[c.comparison]


def claims_markdown(claims: Sequence[Claim], assumptions: Sequence[Assumption], *,
                    title: str, preamble: str = "") -> str:
    """``claims.md``: the table with the reasons, then the assumptions."""
    out = [f"# {title}", ""]
    if preamble:
        out += [preamble, ""]
    out += ["| claim | source | quantity | paper | slewopt | tolerance | verdict | reason | "
            "assumed |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for c in claims:
        cells = [f"**{c.key}**: {c.claim}", c.source, c.quantity, c.paper_text,
                 f"{_g(c.slewopt, _digits(c))} {c.unit}".strip(), _tol(c), c.verdict, c.reason,
                 c.assumed or "-"]
        out.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    counts = {v: sum(c.verdict == v for c in claims) for v in VERDICTS}
    out += ["", "Verdicts: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + f" (of "
            f"{len(claims)}). A deviation within the tolerance is reproduced, within "
            f"{PARTLY_FACTOR:g}x the tolerance partly, beyond it not reproduced.", "",
            "## Where the paper is silent: what slewopt assumed", "",
            "| what | slewopt's value | documented in |", "| --- | --- | --- |"]
    out += [f"| {a.what} | {a.value} | {a.where} |" for a in assumptions]
    return "\n".join(out) + "\n"


def claims_json(claims: Sequence[Claim], assumptions: Sequence[Assumption]) -> dict:
    """``claims.json``: ``claims`` (every field, deviation, verdict, reason) and
    ``assumptions``."""
    return {"partly_factor": PARTLY_FACTOR,
            "claims": [c.as_dict() for c in claims],
            "assumptions": [{"what": a.what, "value": a.value, "where": a.where}
                            for a in assumptions]}
