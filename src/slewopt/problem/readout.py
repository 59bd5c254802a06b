"""The units a person reads a problem's results in: angles or lengths, torques or forces.

A rotation problem (a hub-beam structure, or a lumped system with ``coordinate = "rotation"``)
reports its slewed coordinate in degrees and its effort in the file's torque unit; a translation
problem (a lumped system with ``coordinate = "translation"``) reports positions in the file's
displacement unit, forces in its force unit and energies in J (or force unit x length unit).

JSON keys: rotation results keep their historical ``_deg`` / ``_deg_s`` names (e.g.
``overshoot_deg``); translation results use the neutral name (``overshoot``) and name its unit
in the result's ``units`` map (``units["overshoot"] == "m"``). :meth:`Readout.key` builds both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slewopt.problem.spec import LumpedStructure, Problem
from slewopt.problem.units import to_display

__all__ = ["Readout", "readout"]


@dataclass(frozen=True)
class Readout:
    """Display units of one problem's slewed coordinate and effort.

    Attributes
    ----------
    rotation : bool
        The slewed coordinate is an angle (else a length).
    position : str
        Unit of the slewed coordinate: ``"deg"``, or the file's displacement unit.
    effort : str
        Unit of the control: the file's torque unit, or its force unit.
    energy : str
        Unit of energies (torque x rad, or force x displacement; ``"J"`` for N and m).
    """

    rotation: bool
    position: str
    effort: str
    energy: str

    @property
    def rate(self) -> str:
        """Unit of the slewed coordinate's rate."""
        return f"{self.position}/s"

    @property
    def position_name(self) -> str:
        """``"angle"`` or ``"position"``."""
        return "angle" if self.rotation else "position"

    @property
    def effort_name(self) -> str:
        """``"torque"`` or ``"force"``."""
        return "torque" if self.rotation else "force"

    def pos(self, value_si):
        """A coordinate (rad or m, scalar or array) in :attr:`position`."""
        if self.rotation:
            return np.degrees(value_si)
        return np.asarray(value_si, float) * to_display(1.0, self.position)

    def eff(self, value_si):
        """An effort (N m or N) in :attr:`effort`."""
        return np.asarray(value_si, float) * to_display(1.0, self.effort)

    def en(self, value_si):
        """An energy (J) in :attr:`energy`."""
        return np.asarray(value_si, float) * to_display(1.0, self.energy)

    def key(self, name: str, suffix: str = "deg", neutral: str | None = None) -> str:
        """JSON key of a coordinate: ``name_suffix`` (rotation) or ``neutral`` (translation;
        default ``name``)."""
        return f"{name}_{suffix}" if self.rotation else (neutral or name)


def readout(problem: Problem) -> Readout:
    """The :class:`Readout` of ``problem`` (from its structure's coordinate and file units)."""
    u = problem.units
    s = problem.structure
    rotation = not (isinstance(s, LumpedStructure) and s.coordinate == "translation")
    if rotation:
        return Readout(True, "deg", u.torque, u.torque)
    energy = f"{u.torque}*{u.angle}"
    if abs(to_display(1.0, energy) - 1.0) < 1e-12:
        energy = "J"
    return Readout(False, u.angle, u.torque, energy)
