"""The flags of the robust variant of ``slewopt mintime`` (the rate-limited and robust slews
are solved and assembled by :func:`slewopt.min_time`; the command only prints them)."""

from __future__ import annotations

__all__ = ["add_arguments"]


def add_arguments(p) -> None:
    """``--robust`` and ``--robust-models`` on ``mintime``."""
    p.add_argument("--robust", action="store_true",
                   help="robust minimum time: the terminal state and its derivative with respect "
                   "to every modeled frequency both zero")
    p.add_argument("--robust-models", default=None, metavar="F1,F2,...|uncertainty",
                   help="also bring to rest the plants whose flexible frequencies are the "
                   "nominal ones times each factor (a stiffness off by the factor squared); "
                   "'uncertainty' takes the stiffness corners of the problem's [uncertainty] "
                   "(factors sqrt(1 -+ stiffness)); mass and inertia corners change the rigid "
                   "mode, which no single torque brings to rest on every plant")
