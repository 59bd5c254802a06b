"""Reproduce Junkins, Rahman & Bang (1991): its figures and the table of its claims.

:func:`reproduce` writes Figs 4-10 (PNG and PDF, in the problem's units) and ``claims.md`` /
``claims.json``; :class:`PaperConfig` sets the resolution (:meth:`PaperConfig.quick_run` for a
coarse run) and the values the paper does not give; :class:`Claim` is one row of the table,
its verdict derived from its numbers.
"""

from slewopt.paper.claims import Assumption, Claim, claims_table
from slewopt.paper.compute import PaperConfig
from slewopt.paper.reproduce import PaperResult, reproduce

__all__ = ["Assumption", "Claim", "PaperConfig", "PaperResult", "claims_table", "reproduce"]
