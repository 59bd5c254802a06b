"""Every public function's numpydoc ``Parameters`` match its signature (as python-control
checks its own): each parameter documented, nothing documented that is not a parameter."""

import importlib
import inspect
import pkgutil
import re

import pytest

import slewopt


def _public_callables():
    seen = set()
    for info in pkgutil.walk_packages(slewopt.__path__, "slewopt."):
        mod = importlib.import_module(info.name)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name, None)
            if inspect.isclass(obj):
                items = [(f"{obj.__module__}.{obj.__qualname__}", obj)]
                items += [(f"{obj.__module__}.{obj.__qualname__}.{m}", f)
                          for m, f in vars(obj).items()
                          if not m.startswith("_") and inspect.isfunction(f)]
            elif inspect.isfunction(obj):
                items = [(f"{obj.__module__}.{obj.__qualname__}", obj)]
            else:
                continue
            for key, f in items:
                if key not in seen and key.startswith("slewopt."):
                    seen.add(key)
                    yield key, f


CALLABLES = sorted(_public_callables())
SECTION = re.compile(r"^\s*(Parameters|Other Parameters)\s*\n\s*-{3,}\s*\n", re.M)
NEXT = re.compile(r"^\s*[A-Z][A-Za-z ]+\s*\n\s*-{3,}\s*$", re.M)


def documented(doc: str) -> list[str] | None:
    """Parameter names of the numpydoc ``Parameters`` sections (None: no such section)."""
    names = None
    for m in SECTION.finditer(doc):
        body = doc[m.end():]
        stop = NEXT.search(body)
        body = body[:stop.start()] if stop else body
        lines = [ln for ln in body.splitlines() if ln.strip()]
        if not lines:
            continue
        indent = min(len(ln) - len(ln.lstrip()) for ln in lines)
        names = names or []
        for ln in lines:
            if len(ln) - len(ln.lstrip()) == indent:
                head = ln.strip().split(" : ")[0].rstrip(":")
                names += [v.strip() for v in head.split(",") if v.strip()]
    return names


def signature_names(f) -> list[str]:
    out = []
    for p in inspect.signature(f).parameters.values():
        if p.name in ("self", "cls"):
            continue
        out.append({p.VAR_POSITIONAL: f"*{p.name}", p.VAR_KEYWORD: f"**{p.name}"}.get(
            p.kind, p.name))
    return out


def test_the_parser_reads_numpydoc():
    doc = """Summary.

    Parameters
    ----------
    a, b : float
        Two.
    c : int, optional
        Three, with a colon: here.
    **kwargs
        More.

    Returns
    -------
    float
    """
    assert documented(doc) == ["a", "b", "c", "**kwargs"]
    assert documented("No sections.") is None


@pytest.mark.parametrize(("name", "func"), CALLABLES, ids=[k for k, _ in CALLABLES])
def test_documented_parameters_match_the_signature(name, func):
    doc = inspect.getdoc(func) or ""
    names = documented(doc)
    if names is None:
        return  # no Parameters section: nothing to check
    sig = signature_names(func)
    strip = [v.lstrip("*") for v in sig]
    own = [d.lstrip("*") for d in names]
    assert sorted(set(own) - set(strip)) == [], f"{name}: documented, not in signature"
    inherited = []
    if inspect.isclass(func):  # a subclass documents its own fields; its bases the rest
        for base in func.__mro__[1:]:
            inherited += documented(inspect.getdoc(base) or "") or []
    doc_names = own + [d.lstrip("*") for d in inherited]
    assert sorted(set(strip) - set(doc_names)) == [], f"{name}: in signature, not documented"


def test_every_front_door_job_documents_its_parameters():
    for job in ("load_problem", "min_time", "compare", "surfaces", "simulate", "tune",
                "validate"):
        f = getattr(slewopt, job)
        assert documented(inspect.getdoc(f)) is not None, job
