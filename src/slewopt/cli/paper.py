"""``slewopt paper [PROBLEM] --out DIR``: the paper's figures and its claims table."""

from __future__ import annotations

from pathlib import Path

from slewopt.cli.commands import HELP
from slewopt.cli.common import dumps
from slewopt.paper import PaperConfig, claims_table, reproduce
from slewopt.problem.load import load_problem

DEFAULT_PROBLEM = "problems/tamu1991.toml"


def register(sub) -> None:
    """Add the ``paper`` subcommand."""
    p = sub.add_parser("paper", help=HELP["paper"])
    p.add_argument("problem", metavar="PROBLEM", nargs="?", default=DEFAULT_PROBLEM,
                   help=f"hub-beams problem file (default {DEFAULT_PROBLEM})")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.add_argument("--quick", action="store_true",
                   help="coarse grids, fewer modes (under 2 minutes; what the tests run)")
    p.add_argument("--no-3d", action="store_true", help="skip the 3-D views of Figs 5-7")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def run(args) -> int:
    """Reproduce, then print the claims table (text or JSON)."""
    out = Path(args.out)
    if not str(args.out).strip() or (out.exists() and not out.is_dir()):
        raise ValueError(f"--out = {args.out!r}: must be a folder (created if missing)")
    problem = load_problem(args.problem)
    cfg = PaperConfig.quick_run() if args.quick else PaperConfig()
    if args.no_3d:
        from dataclasses import replace

        cfg = replace(cfg, three_d=False)
    res = reproduce(problem, args.out, cfg)
    if args.json:
        print(dumps({"problem": problem.name, "out": str(args.out),
                     "mode": "quick" if cfg.quick else "full", "seconds": res.seconds,
                     "files": [str(f) for f in res.files],
                     "claims": [c.as_dict() for c in res.claims]}))
        return 0
    counts = {v: sum(c.verdict == v for c in res.claims)
              for v in ("reproduced", "partly", "not reproduced")}
    print(f"{problem.name}: the paper reproduced ({'quick' if cfg.quick else 'full'} run, "
          f"{res.seconds:.0f} s); {len(res.files)} files in {args.out}")
    print(claims_table(res.claims))
    print(", ".join(f"{n} {v}" for v, n in counts.items()) + f" of {len(res.claims)}; reasons "
          f"and assumptions in {args.out}/claims.md")
    return 0
