"""The reference vocabulary: one text names any reference a loop can fly.

``parse_reference_spec(text)`` reads what ``--reference SPEC`` (Python: ``reference=``) takes::

    torque-shaped[:alpha=A,umax=U]      the paper's Eqs 12-16 (the default)
    bang-bang                           the rigid minimum-time slew
    versine[:alpha=A]                   versine-blended switches
    zv | zvd | zvdd | ei                a bang-bang through an input shaper on the first mode
    mintime[:modes=N,model=M]           the certified minimum-time slew of rigid + N modes
    frontier:rate=R[,modes=N,model=M]   the certified rate-limited minimum-time slew
    robust[:modes=N,model=M]            the robust (zero frequency derivative) minimum-time slew
    robust-models:uncertainty[,modes=N,model=M]
                                        at rest on the stiffness corners of [uncertainty]
    PATH.csv | PATH.npz                 a torque history (time and torque columns)

Values are in the problem's units (``umax`` in its torque unit, ``rate`` in its torque unit per
second). This module only reads the text (no model, no solver): building the profiles is
:func:`slewopt.jobs.reference.build_reference`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

__all__ = ["CLOSED_LOOP_REFERENCES", "DEFAULT_REFERENCE", "MODEL_CHOICES", "REFERENCE_NAMES",
           "SPEC_HELP", "ReferenceSpec", "parse_reference_spec"]

DEFAULT_REFERENCE = "torque-shaped"
"""The reference every loop flew before the vocabulary: the paper's torque-shaped profile."""

MODEL_CHOICES = ("fe", "exact")
"""Modal models a solved reference (``mintime``, ``frontier``, ``robust``) may be solved on."""

# name -> {parameter: kind}; kind "float+" (finite > 0), "alpha" (in [0, 0.25]),
# "int0" (integer >= 0), "int1" (integer >= 1), "model" (one of MODEL_CHOICES)
_PARAMS: dict[str, dict[str, str]] = {
    "torque-shaped": {"alpha": "alpha", "umax": "float+"},
    "bang-bang": {},
    "versine": {"alpha": "alpha"},
    "zv": {},
    "zvd": {},
    "zvdd": {},
    "ei": {},
    "mintime": {"modes": "int0", "model": "model"},
    "frontier": {"rate": "float+", "modes": "int0", "model": "model"},
    "robust": {"modes": "int1", "model": "model"},
    "robust-models": {"modes": "int1", "model": "model"},
}
_REQUIRED = {"frontier": ("rate",)}
_SOURCES = {"robust-models": ("uncertainty",)}  # a bare word naming where the plants come from
FILE_SUFFIXES = (".csv", ".npz")

REFERENCE_NAMES = tuple(_PARAMS)
"""Every named reference (a file path is the other kind)."""

CLOSED_LOOP_REFERENCES = ("torque-shaped", "bang-bang", "versine", "zv", "zvd", "zvdd", "ei",
                          "mintime")
"""The references ``compare --closed-loop`` flies by default (each a valid spec)."""

SPEC_HELP = ("torque-shaped[:alpha=A,umax=U] (default), bang-bang, versine[:alpha=A], zv, zvd, "
             "zvdd, ei, mintime[:modes=N,model=fe|exact], frontier:rate=R[,modes=N], "
             "robust[:modes=N], robust-models:uncertainty[,modes=N], or a .csv/.npz file of "
             "time and torque")
"""What a spec may be, for help texts and errors."""


@dataclass(frozen=True)
class ReferenceSpec:
    """A parsed reference spec.

    Attributes
    ----------
    name : str
        One of :data:`REFERENCE_NAMES`, or ``"file"``.
    params : tuple of (str, object)
        The parameters given, in the family's canonical order (floats, ints or strings).
    source : str or None
        ``robust-models``: where the plants come from (``"uncertainty"``).
    path : str or None
        The file of a ``"file"`` spec.
    """

    name: str
    params: tuple[tuple[str, float | int | str], ...] = ()
    source: str | None = None
    path: str | None = None

    def get(self, key: str, default=None):
        """The value of parameter ``key`` as given, or ``default``."""
        return dict(self.params).get(key, default)

    @property
    def is_file(self) -> bool:
        """Whether the spec is a torque history file."""
        return self.name == "file"

    @property
    def text(self) -> str:
        """The canonical text (parses back to the same spec)."""
        if self.is_file:
            return str(self.path)
        items = ([self.source] if self.source else []) + [
            f"{k}={_fmt(v)}" for k, v in self.params]
        return self.name + (":" + ",".join(items) if items else "")

    def __str__(self) -> str:
        return self.text


def _fmt(v: float | int | str) -> str:
    return format(v, ".12g") if isinstance(v, float) else str(v)


def _allowed_params(name: str) -> str:
    keys = list(_PARAMS[name])
    src = _SOURCES.get(name)
    parts = ([f"{'|'.join(src)} (first)"] if src else []) + keys
    return ", ".join(parts) if parts else "no parameters"


def _value(text: str, name: str, key: str, raw: str) -> float | int | str:
    kind = _PARAMS[name][key]
    where = f"reference {text!r}: {key} = {raw!r}"
    if kind == "model":
        if raw not in MODEL_CHOICES:
            raise ValueError(f"{where}: must be one of {', '.join(MODEL_CHOICES)}")
        return raw
    if kind.startswith("int"):
        lo = int(kind[3:])
        try:
            v = int(raw)
        except ValueError:
            raise ValueError(f"{where}: must be an integer >= {lo}") from None
        if v < lo:
            raise ValueError(f"{where}: must be an integer >= {lo}")
        return v
    try:
        x = float(raw)
    except ValueError:
        x = math.nan
    if kind == "alpha":
        if not (math.isfinite(x) and 0.0 <= x <= 0.25):
            raise ValueError(f"{where}: must be a number in [0, 0.25]")
        return x
    if not (math.isfinite(x) and x > 0):
        unit = "the problem's torque unit" + (" per second" if key == "rate" else "")
        raise ValueError(f"{where}: must be a finite number > 0 (in {unit})")
    return x


def parse_reference_spec(text: str | os.PathLike | ReferenceSpec) -> ReferenceSpec:
    """Read a reference spec (module docstring); a :class:`ReferenceSpec` is returned as is.

    Parameters
    ----------
    text : str, path or ReferenceSpec
        E.g. ``"torque-shaped:alpha=0.1"``, ``"mintime:modes=3"``, ``"frontier:rate=4000"``,
        ``"measured.csv"``.

    Returns
    -------
    ReferenceSpec
        The name and the parameters given (defaults are filled in by the builder).

    Raises
    ------
    ValueError
        One line naming the spec and what is allowed: an unknown name or parameter, a bad value,
        a parameter given twice, a missing required one, a file that is not .csv or .npz.
    """
    if isinstance(text, ReferenceSpec):
        return text
    if isinstance(text, os.PathLike):
        text = os.fspath(text)
    if not isinstance(text, str):
        raise ValueError(f"reference {text!r}: must be a text, one of {SPEC_HELP}")
    raw = text.strip()
    if not raw:
        raise ValueError(f"reference {text!r}: empty; give one of {SPEC_HELP}")
    path = raw[5:].strip() if raw.lower().startswith("file:") else raw
    if path.lower().endswith(FILE_SUFFIXES):
        return ReferenceSpec("file", path=path)
    if raw.lower().startswith("file:"):
        raise ValueError(f"reference {text!r}: a reference file must be .csv or .npz")
    name, _, rest = raw.partition(":")
    name = name.strip().lower()
    if name not in _PARAMS:
        raise ValueError(f"reference {text!r}: unknown reference {name!r}; allowed: {SPEC_HELP}")
    items = [s.strip() for s in rest.split(",")] if rest.strip() else []
    if rest and not rest.strip():
        raise ValueError(f"reference {text!r}: nothing after ':'; {name} takes "
                         f"{_allowed_params(name)}")
    source = None
    given: dict[str, float | int | str] = {}
    for i, item in enumerate(items):
        if not item:
            raise ValueError(f"reference {text!r}: an empty parameter; {name} takes "
                             f"{_allowed_params(name)}")
        if "=" not in item:
            if i == 0 and item in _SOURCES.get(name, ()):
                source = item
                continue
            raise ValueError(f"reference {text!r}: {item!r} is not key=value; {name} takes "
                             f"{_allowed_params(name)}")
        key, _, val = (s.strip() for s in item.partition("="))
        if key not in _PARAMS[name]:
            raise ValueError(f"reference {text!r}: unknown parameter {key!r}; {name} takes "
                             f"{_allowed_params(name)}")
        if key in given:
            raise ValueError(f"reference {text!r}: {key} given twice")
        given[key] = _value(text, name, key, val)
    if name in _SOURCES and source is None:
        raise ValueError(f"reference {text!r}: {name} needs where its plants come from first: "
                         f"{name}:{'|'.join(_SOURCES[name])}")
    for key in _REQUIRED.get(name, ()):
        if key not in given:
            raise ValueError(f"reference {text!r}: {name} needs {key}= (e.g. {name}:{key}=4000, "
                             "in the problem's torque unit per second)")
    params = tuple((k, given[k]) for k in _PARAMS[name] if k in given)
    return ReferenceSpec(name, params, source)
