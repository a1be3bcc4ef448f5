"""Backends: interpreters of the one algorithm definition.

=========  =======================================  ======  ==========  ========
name       class                                    EXACT   VECTORISED  SYMBOLIC
=========  =======================================  ======  ==========  ========
mpfr       :class:`raabb.backends.mpfr.MpfrArith`   yes     no          no
numpy      :class:`raabb.backends.numpy.NumpyArith` yes     yes         no
z3         :class:`raabb.backends.z3.Z3FPArith`     yes     no          yes
abstract   :class:`raabb.backends.abstract.AbstractArith` no  no        yes
count      :class:`raabb.backends.count.CountArith` no      no          no
=========  =======================================  ======  ==========  ========

Backends are imported lazily; a missing library raises
:class:`~raabb.errors.BackendUnavailable` naming what to install.
"""

from __future__ import annotations

import importlib

from raabb.errors import BackendUnavailable, InvalidParameter

_REGISTRY = {
    "mpfr": ("raabb.backends.mpfr", "MpfrArith", "gmpy2"),
    "numpy": ("raabb.backends.numpy", "NumpyArith", "numpy"),
    "z3": ("raabb.backends.z3", "Z3FPArith", "z3-solver"),
    "abstract": ("raabb.backends.abstract", "AbstractArith", "z3-solver"),
    "count": ("raabb.backends.count", "CountArith", None),
}


def names() -> list[str]:
    return list(_REGISTRY)


def get(name: str):
    """The backend class registered as ``name``."""
    try:
        module, cls, package = _REGISTRY[name]
    except KeyError:
        raise InvalidParameter("backend", "one of " + ", ".join(_REGISTRY), name) from None
    try:
        mod = importlib.import_module(module)
    except ImportError as e:
        if isinstance(e, BackendUnavailable):
            raise
        raise BackendUnavailable(f"the {name} backend needs {package}: pip install {package}"
                                 f" ({e})") from e
    return getattr(mod, cls)
