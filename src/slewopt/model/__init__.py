"""Discretized models of a problem's structure: finite elements, lumped systems, modes, CasADi."""

from __future__ import annotations

from slewopt.model.base import EnergyPart, Model, Output, Parameter
from slewopt.model.exact_modal import MODEL_KINDS, exact_modal_model, modal_model
from slewopt.model.fem import build_hub_beam_model
from slewopt.model.lumped import build_lumped_model
from slewopt.model.modal import ModalBasis, ModalModel, modal_analysis, truncate
from slewopt.model.symbolic import SymbolicModel, symbolic_model
from slewopt.problem.spec import HubBeamStructure, LumpedStructure, Problem

__all__ = [
    "MODEL_KINDS",
    "EnergyPart",
    "ModalBasis",
    "ModalModel",
    "Model",
    "Output",
    "Parameter",
    "SymbolicModel",
    "build_hub_beam_model",
    "build_lumped_model",
    "build_model",
    "exact_modal_model",
    "modal_analysis",
    "modal_model",
    "symbolic_model",
    "truncate",
]

DEFAULT_ELEMENTS = 20


def build_model(
    source: Problem | HubBeamStructure | LumpedStructure, n_elements: int = DEFAULT_ELEMENTS
) -> Model:
    """Discretize a problem's plant (or a structure) into a :class:`Model`.

    Parameters
    ----------
    source : Problem, HubBeamStructure or LumpedStructure
        What to discretize.
    n_elements : int
        Hermite-cubic elements per beam (hub-beam structures only).
    """
    structure = source.structure if isinstance(source, Problem) else source
    if isinstance(structure, HubBeamStructure):
        return build_hub_beam_model(structure, n_elements)
    if isinstance(structure, LumpedStructure):
        return build_lumped_model(structure)
    raise TypeError(f"cannot build a model of {type(structure).__name__}")
