"""The subcommands of ``slewopt``: where each lives and its one-line help.

Light on purpose (no slewopt imports): ``slewopt --help`` lists every command from this table
without importing any of them, and ``slewopt COMMAND`` imports only that command's module, so
a command pays only for what it uses (CasADi, SciPy's optimizers, Matplotlib, Dask).
"""

from __future__ import annotations

__all__ = ["COMMANDS", "HELP"]

#: subcommand -> the module whose ``register(sub)`` adds it, in the order ``--help`` lists them
COMMANDS: dict[str, str] = {
    "check": "slewopt.cli.check",
    "modes": "slewopt.cli.modes",
    "compare": "slewopt.cli.compare",
    "surfaces": "slewopt.cli.surfaces",
    "mintime": "slewopt.cli.mintime",
    "frontier": "slewopt.cli.frontier",
    "simulate": "slewopt.cli.simulate",
    "tune": "slewopt.cli.tune",
    "paper": "slewopt.cli.paper",
    "sweep": "slewopt.cli.sweep",
}

#: subcommand -> its one-line help (the modules register their parsers with these)
HELP: dict[str, str] = {
    "check": "validate a problem file and print derived quantities",
    "modes": "coupled and clamped natural frequencies, discretized against exact",
    "compare": "compare bang-bang, torque-shaped and input-shaped profiles open loop on the "
               "flexible model",
    "surfaces": "maneuver time (Fig 5) and residual energy (Fig 6) over alpha and u_max",
    "mintime": "minimum-time slew by collocation, exact switch times and a Pontryagin "
               "certificate",
    "frontier": "certified minimum time against the torque-rate limit, with the torque-shaped "
                "and versine families on the same axes",
    "simulate": "closed-loop slew with law I, II or Eq 20",
    "tune": "search g1, g2 (g3) inside the Lyapunov-stable region, then validate over plant "
            "errors",
    "paper": "reproduce the paper: Figs 4-10 and the claims table",
    "sweep": "run a sweep spec (grids over problem fields, Monte Carlo draws) into a resumable "
             "results folder; serial, processes or Dask",
}
