"""A modal model from the exact characteristic-equation solution of the hub-beam structure.

The finite elements approximate every frequency from above (by ``h^4``); a minimum time computed
on them is the discretization's, about 4e-9 off at 20 elements on the default problem. This
model keeps the *exact* frequencies (:func:`slewopt.model.exact.coupled_lambdas`) and each mode's
exact hub participation (the hub rotation of the mass-normalized continuum mode,
:func:`slewopt.model.exact.mode_shape`), which alone set the modal equations
``eta_k'' + omega_k^2 eta_k = theta_k u``: a minimum time on it is the continuum's to round-off.

Output rows (tip deflection, root moment, ...) need shapes in coordinates: each exact mode is
sampled at the finite-element nodes (deflection and slope), so outputs read through the element
interpolation (accurate to the element error) while the dynamics stay exact. The rigid mode is
the exact rigid motion (the elements represent it exactly).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from slewopt.model.base import Model
from slewopt.model.exact import coupled_lambdas, lambda_to_omega, mode_shape
from slewopt.model.fem import build_hub_beam_model
from slewopt.model.lumped import build_lumped_model
from slewopt.model.modal import ModalModel, modal_model_from_modes, truncate
from slewopt.problem.spec import HubBeamStructure, LumpedStructure, Problem

__all__ = ["MODEL_KINDS", "exact_modal_model", "modal_model"]

#: The modal models ``modal_model`` builds.
MODEL_KINDS = ("fe", "exact")


def exact_modal_model(structure: HubBeamStructure, n_flexible: int,
                      n_elements: int = 20) -> ModalModel:
    """Rigid mode plus the first ``n_flexible`` exact modes of a hub-beam structure.

    Parameters
    ----------
    structure : HubBeamStructure
        Hub and beams.
    n_flexible : int
        Flexible modes kept (>= 0).
    n_elements : int
        Elements per beam of the coordinate model the shapes are sampled on (outputs only).

    Returns
    -------
    ModalModel
        Its ``model.info`` carries ``"exact_modes"``.
    """
    if not isinstance(n_flexible, int | np.integer) or n_flexible < 0:
        raise ValueError(f"n_flexible = {n_flexible!r}: must be an integer >= 0")
    fe = build_hub_beam_model(structure, n_elements)
    model: Model = dataclasses.replace(fe, info={**fe.info, "exact_modes": float(n_flexible)})
    lam = coupled_lambdas(structure, int(n_flexible))
    omega = np.concatenate([[0.0], lambda_to_omega(lam, structure.beams)])
    nodes = np.linspace(structure.beams.root_radius, structure.beams.tip_radius,
                        n_elements + 1)[1:]
    Phi = np.zeros((model.n_dof, n_flexible + 1))
    Phi[:, 0] = model.rigid / np.sqrt(model.rigid_inertia)
    for k, lk in enumerate(lam, start=1):
        y, theta = mode_shape(lk, structure, nodes)
        dy, _ = mode_shape(lk, structure, nodes, derivative=1)
        sign = 1.0 if theta >= 0 else -1.0  # as modal_analysis: the mode moves the hub positively
        Phi[0, k] = sign * theta
        Phi[1::2, k] = sign * y
        Phi[2::2, k] = sign * dy
    return modal_model_from_modes(model, omega, Phi)


def modal_model(source: Problem | HubBeamStructure | LumpedStructure, n_flexible: int,
                kind: str = "fe", n_elements: int = 20) -> ModalModel:
    """The modal model a command flies: finite elements (``"fe"``) or exact (``"exact"``).

    Lumped structures are exact as given: both kinds return their modal truncation.

    Parameters
    ----------
    source : Problem, HubBeamStructure or LumpedStructure
    n_flexible : int
        Flexible modes kept.
    kind : {"fe", "exact"}
    n_elements : int
        Elements per beam (the FE model; the exact model's output sampling).
    """
    if kind not in MODEL_KINDS:
        raise ValueError(f"--model = {kind!r}: must be one of {', '.join(MODEL_KINDS)}")
    structure = source.structure if isinstance(source, Problem) else source
    if isinstance(structure, LumpedStructure):
        return truncate(build_lumped_model(structure), n_flexible)
    if kind == "exact":
        return exact_modal_model(structure, n_flexible, n_elements)
    return truncate(build_hub_beam_model(structure, n_elements), n_flexible)
