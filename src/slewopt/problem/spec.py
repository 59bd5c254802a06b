"""Problem specification: frozen dataclasses in one consistent internal unit system.

Everything inside slewopt is SI with angles in radians: m, kg, s, N, N m, kg m^2, rad, Hz.
Problem files carry their own units (see :mod:`slewopt.problem.load`); they are converted once,
on load, and the unit strings the user wrote are kept in :class:`DisplayUnits` so results can be
reported back in the user's units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "TUNING_OBJECTIVES",
    "BeamSpec",
    "DesignModel",
    "DisplayUnits",
    "Experiment",
    "HubBeamStructure",
    "LumpedStructure",
    "Maneuver",
    "Problem",
    "RigidBodyProblem",
    "Tuning",
    "Uncertainty",
]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class BeamSpec:
    """One of ``count`` identical uniform Euler-Bernoulli beams cantilevered to the hub.

    Attributes
    ----------
    count : int
        Number of identical beams; they deform antisymmetrically in unison.
    root_radius : float
        Distance hub centre to beam root (clamp), ``lo`` [m].
    tip_radius : float
        Distance hub centre to beam tip (tip mass), ``l`` [m].
    EI : float
        Bending stiffness [N m^2].
    mass_per_length : float
        ``rho`` [kg/m].
    tip_mass : float
        ``m`` [kg].
    tip_rotary_inertia : float
        Rotary inertia of the tip mass about its own centre [kg m^2].
    """

    count: int
    root_radius: float
    tip_radius: float
    EI: float
    mass_per_length: float
    tip_mass: float
    tip_rotary_inertia: float = 0.0

    @property
    def length(self) -> float:
        """Beam length ``l - lo`` [m]."""
        return self.tip_radius - self.root_radius

    @property
    def mass(self) -> float:
        """Mass of one beam, tip mass excluded [kg]."""
        return self.mass_per_length * self.length

    @property
    def inertia_about_hub(self) -> float:
        """Undeformed inertia of one beam with its tip mass about the hub axis [kg m^2].

        ``rho (l^3 - lo^3) / 3 + m l^2 + J_tip``.
        """
        lo, l = self.root_radius, self.tip_radius
        return (
            self.mass_per_length * (l**3 - lo**3) / 3.0
            + self.tip_mass * l**2
            + self.tip_rotary_inertia
        )


@dataclass(frozen=True)
class HubBeamStructure:
    """A rigid hub (explicit inertia) with identical cantilevered beams.

    Attributes
    ----------
    hub_inertia : float
        Hub inertia about its axis, appendages excluded [kg m^2].
    beams : BeamSpec
        The beams.
    damping_ratio : float
        Modal damping ratio applied to every flexible mode (0 = undamped).
    """

    hub_inertia: float
    beams: BeamSpec
    damping_ratio: float = 0.0

    @property
    def appendage_inertia(self) -> float:
        """Undeformed inertia of all beams and tip masses about the hub axis [kg m^2]."""
        return self.beams.count * self.beams.inertia_about_hub

    @property
    def total_inertia(self) -> float:
        """Undeformed total inertia, hub plus appendages [kg m^2]."""
        return self.hub_inertia + self.appendage_inertia


@dataclass(frozen=True)
class LumpedStructure:
    """A general lumped linear flexible system ``M q'' + K q = b u``; output ``y = c . q``.

    Attributes
    ----------
    mass, stiffness : ndarray, shape (n, n)
        Symmetric mass (positive definite) and stiffness (positive semidefinite) matrices, SI.
    input : ndarray, shape (n,)
        Input vector ``b``: generalized force per unit control.
    output : ndarray, shape (n,)
        The slewed output ``y = c . q`` (e.g. the position of the first mass).
    coordinate : str
        ``"translation"`` (m, kg, N) or ``"rotation"`` (rad, kg m^2, N m).
    damping_ratio : float
        Modal damping ratio for the flexible modes.
    """

    mass: np.ndarray
    stiffness: np.ndarray
    input: np.ndarray
    output: np.ndarray
    coordinate: str = "translation"
    damping_ratio: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass", "stiffness", "input", "output"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    @property
    def dof(self) -> int:
        """Number of generalized coordinates."""
        return self.mass.shape[0]

    @property
    def rigid_inertia(self) -> float:
        """Inertia of the rigid-body motion seen by the input: ``r^T M r`` with ``c . r = 1``.

        ``r`` spans the null space of ``K`` (one rigid mode is required).
        """
        w, v = np.linalg.eigh(self.stiffness)
        r = v[:, np.argmin(np.abs(w))]
        r = r / float(self.output @ r)
        return float(r @ self.mass @ r)

    @property
    def total_inertia(self) -> float:
        """Alias of :attr:`rigid_inertia`, for code written against hub-beam structures."""
        return self.rigid_inertia


@dataclass(frozen=True)
class Maneuver:
    """The rest-to-rest slew.

    Attributes
    ----------
    angle : float
        Slew size, ``theta_f - theta_o`` [rad] (or [m] for a translational lumped system).
    start : float
        Initial angle ``theta_o`` [rad] (or [m]).
    torque_limit : float
        ``u_max`` [N m] (or [N]).
    alpha : float
        Torque-shaping parameter of the reference maneuver (Eq 15), ``0 <= alpha <= 1/4``.
    torque_rate_limit : float or None
        Optional ``|du/dt| <= r`` [N m/s] for optimal control; ``None`` for none.
    """

    angle: float
    torque_limit: float
    start: float = 0.0
    alpha: float = 0.2
    torque_rate_limit: float | None = None

    @property
    def final(self) -> float:
        """Final angle ``theta_f`` [rad] (or [m])."""
        return self.start + self.angle


@dataclass(frozen=True)
class DesignModel:
    """The model the reference maneuver and the gains are designed with.

    Attributes
    ----------
    inertia : float or None
        Rigid inertia used for the reference maneuver and the gains [kg m^2]; ``None`` means the
        plant's own total inertia.
    """

    inertia: float | None = None


#: The most points one closed-loop run may have on its time grid: the control samples of the
#: realistic loop, the output points of the ideal continuous one. A run's histories then stay
#: within a few hundred MB; a longer run is refused, never truncated.
MAX_RUN_POINTS = 1_000_000
#: Output grid spacing of the ideal (exact continuous) closed-loop run [s].
IDEAL_OUTPUT_STEP = 1e-3


@dataclass(frozen=True)
class Experiment:
    """Settings of the experiment's digital loop and disturbances (closed-loop work).

    All rates in Hz, angles in rad, torques in N m, forces in N. A zero noise or resolution
    means an ideal sensor; zero friction means a frictionless bearing. ``damping_ratio`` is the
    modal damping of the real structure in realistic closed-loop runs (``None``: the structure's
    own ``damping_ratio``); the paper's model (Eqs 5) is undamped, the hardware is not.
    """

    sample_rate: float = 75.0
    encoder_resolution: float = 0.0
    rate_filter_cutoff: float = 10.0
    gauge_sample_rate: float = 750.0
    gauge_filter_cutoff: float = 20.0
    gauge_noise_shear: float = 0.0
    gauge_noise_moment: float = 0.0
    friction_coulomb: float = 0.0
    friction_viscous: float = 0.0
    disturbance_sigma: float = 0.0
    duration: float = 20.0
    damping_ratio: float | None = None


#: Objective names a ``[tuning]`` table may give (the gain search defines each one).
TUNING_OBJECTIVES = ("settling_time", "overshoot", "itae", "ise", "residual_energy",
                     "peak_root_moment", "peak_torque", "saturation_time", "maneuver_time",
                     "mu_max", "robust_settling_time", "robust_overshoot")


@dataclass(frozen=True)
class Tuning:
    """Default objective and constraints of a gain search (SI; ``None``: no constraint).

    The command line overrides each of them.

    Attributes
    ----------
    objective : str
        One of :data:`TUNING_OBJECTIVES`.
    max_overshoot : float or None
        [rad] (or [m] for translation).
    max_settling : float or None
        [s].
    max_saturation : float or None
        Time at the torque limit [s].
    max_mu : float or None
        Bound on ``max mu`` of Eq 22 along law II's reference [rad/s] (or [m/s]).
    min_stability_margin : float
        Required ``1 - spectral radius`` of the sampled loop.
    """

    objective: str = "settling_time"
    max_overshoot: float | None = None
    max_settling: float | None = None
    max_saturation: float | None = None
    max_mu: float | None = None
    min_stability_margin: float = 1e-3


@dataclass(frozen=True)
class Uncertainty:
    """Plant errors for Monte Carlo validation: relative half-ranges of uniform factors.

    A draw multiplies each quantity by ``1 + U(-r, r)``; 0 means no error. The design model
    stays as given, so the design-inertia mismatch of each draw follows from its plant.

    Attributes
    ----------
    stiffness, tip_mass, hub_inertia, friction : float
        Half-ranges for EI (or the lumped stiffness), the tip masses, the hub inertia and the
        bearing friction (both coefficients), each in ``[0, 1)``.
    """

    stiffness: float = 0.0
    tip_mass: float = 0.0
    hub_inertia: float = 0.0
    friction: float = 0.0


@dataclass(frozen=True)
class DisplayUnits:
    """The unit strings a problem file used, for reporting results back in them.

    Each attribute is a unit expression parseable by :mod:`pint` (e.g. ``"ozf*in*s^2"``).
    """

    length: str = "m"
    inertia: str = "kg*m^2"
    torque: str = "N*m"
    angle: str = "deg"
    mass: str = "kg"


@dataclass(frozen=True)
class Problem:
    """A complete slew problem: the plant, the maneuver, the design model, the experiment.

    Attributes
    ----------
    name : str
        Short identifier.
    structure : HubBeamStructure or LumpedStructure
        The plant.
    maneuver : Maneuver
        The slew.
    design : DesignModel
        The model the reference and gains are designed with.
    experiment : Experiment
        Digital-loop and disturbance settings.
    description : str
        Free text.
    units : DisplayUnits
        The units the problem file used.
    source : Path or None
        The file it was loaded from.
    uncertainty : Uncertainty
        Plant-error ranges for Monte Carlo validation.
    tuning : Tuning
        Default objective and constraints of the gain search.
    """

    name: str
    structure: HubBeamStructure | LumpedStructure
    maneuver: Maneuver
    design: DesignModel = field(default_factory=DesignModel)
    experiment: Experiment = field(default_factory=Experiment)
    description: str = ""
    units: DisplayUnits = field(default_factory=DisplayUnits)
    source: Path | None = None
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    tuning: Tuning = field(default_factory=Tuning)

    @property
    def beam_inertia(self) -> float:
        """``J_b = rho (l^3 - lo^3) / 3 + m l^2`` of one beam about the hub, the rigid root
        quantity's factor ``(lo S0 - M0)_ref = J_b theta''`` (0 for lumped systems)."""
        s = self.structure
        return s.beams.inertia_about_hub if isinstance(s, HubBeamStructure) else 0.0

    @property
    def design_inertia(self) -> float:
        """Inertia used for the reference maneuver and gains [kg m^2]."""
        if self.design.inertia is None:
            return self.structure.total_inertia
        return self.design.inertia


@dataclass(frozen=True)
class RigidBodyProblem:
    """A rest-to-rest three-axis reorientation of a rigid body (``kind = "rigid-body"``).

    Attributes
    ----------
    name : str
        Short identifier.
    inertia : ndarray, shape (3, 3)
        Inertia tensor in body axes [kg m^2], symmetric positive definite.
    torque_limit : ndarray, shape (3,)
        Per-axis bounds ``|u_i| <= torque_limit[i]`` [N m], each > 0.
    start, target : ndarray, shape (4,)
        Start and target attitudes: unit quaternions (Euler parameters), scalar first, of the
        rotation carrying the inertial frame onto the body frame (the convention of
        :mod:`slewopt.attitude.kinematics`). Rest at both ends.
    description : str
        Free text.
    units : DisplayUnits
        The units the problem file used (inertia, torque, angle).
    source : Path or None
        The file it was loaded from.
    """

    name: str
    inertia: np.ndarray
    torque_limit: np.ndarray
    start: np.ndarray
    target: np.ndarray
    description: str = ""
    units: DisplayUnits = field(default_factory=DisplayUnits)
    source: Path | None = None

    def __post_init__(self) -> None:
        for name in ("inertia", "torque_limit", "start", "target"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    @property
    def principal(self) -> bool:
        """Whether the body axes are principal axes (the inertia tensor is diagonal)."""
        return bool(np.all(self.inertia == np.diag(np.diag(self.inertia))))
