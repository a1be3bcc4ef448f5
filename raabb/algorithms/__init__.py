"""The registry of ray/box tests, and loading of user plug-ins.

Built-ins are looked up by name; ``path/to/file.py:function`` loads a user's variant.
A plug-in attribute may be

* an :class:`~raabb.arith.Algorithm`;
* a function ``f(ar, axis)`` of two parameters: a per-axis function returning a
  :class:`~raabb.arith.Slab`, combined with the standard fold;
* a function ``f(ar, ray, box)`` of three parameters returning the decision (a whole
  test; the prover checks it with one three-axis query instead of per-axis lemmas).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.util
import inspect
import pathlib
import sys
import types

from raabb.algorithms import interval as _interval
from raabb.algorithms import embree as _embree
from raabb.algorithms import ize as _ize
from raabb.algorithms import naive as _naive
from raabb.algorithms import pbrt as _pbrt
from raabb.algorithms import williams as _williams
from raabb.algorithms import woo as _woo
from raabb.arith import Algorithm
from raabb.errors import InvalidParameter, PluginError


def _source_key(*objs) -> str:
    h = hashlib.sha256()
    for o in objs:
        h.update(inspect.getsource(o).encode() if not isinstance(o, str) else o.encode())
    return h.hexdigest()


def _interval_variant(name: str, variant: str, summary: str) -> Algorithm:
    return Algorithm(name=name, axis=functools.partial(_interval.interval_axis, variant=variant),
                     summary=summary,
                     source_key=_source_key(_interval, "variant=" + variant))


BUILTINS: dict[str, Algorithm] = {
    "naive": Algorithm(name="naive", axis=_naive.naive_axis,
                       summary="plain slabs test, round-to-nearest everywhere (not safe)",
                       source_key=_source_key(_naive)),
    "interval": _interval_variant(
        "interval", "authors",
        "FPL'18 interval slabs test as the authors' C model computes it"),
    "interval-as-printed": _interval_variant(
        "interval-as-printed", "printed",
        "FPL'18 interval test as the paper's pseudocode prints it (sub1*idUP)"),
    "robust": _interval_variant(
        "robust", "robust",
        "interval test with a non-strict origin split and directed flush: safe under "
        "every named semantics"),
    "interval-ge": _interval_variant(
        "interval-ge", "ge", "interval test with robust's non-strict split only (ablation)"),
    "interval-nudge": _interval_variant(
        "interval-nudge", "nudge", "interval test with robust's directed flush only (ablation)"),
    "williams": Algorithm(name="williams", axis=_williams.williams_axis,
                          combine=_williams.early_exit_fold,
                          summary="Williams et al. (JGT 2005): sign-indexed planes, round to "
                          "nearest, early-exit fold",
                          source_key=_source_key(_williams)),
    "pbrt": Algorithm(name="pbrt", axis=_pbrt.pbrt_axis, combine=_pbrt.pbrt_combine,
                      summary="pbrt-v4 Bounds3::IntersectP: round to nearest, "
                      "tMax *= 1 + 2*gamma(3) at the format",
                      source_key=_source_key(_pbrt, _williams), width_independent=False),
    "ize": Algorithm(name="ize", axis=_ize.ize_axis, combine=_ize.ize_fold,
                     summary="Ize (JCGT 2013): round to nearest, t_far scaled by 1 + 2 ulp",
                     source_key=_source_key(_ize, _williams), width_independent=False),
    "embree-robust": Algorithm(name="embree-robust", axis=_embree.embree_axis,
                               combine=_embree.embree_fold,
                               summary="Embree's robust traversal: reciprocal widened by "
                               "3 ulps toward near/far, tiny directions clamped",
                               source_key=_source_key(_embree, _ize, _williams),
                               width_independent=False),
    # whole test (not per-axis decomposable); width_independent=False: the sweep's width
    # bound (raabb/backends/bounds.py) has no reciprocal converter
    "woo": Algorithm(name="woo", whole=_woo.woo,
                     summary="Woo's candidate planes (Graphics Gems 1990) on intervals, as "
                     "the authors' Fast_Ray_Box_Intersection.c, made sound",
                     source_key=_source_key(_woo, _interval), width_independent=False),
}


def names() -> list[str]:
    return list(BUILTINS)


def _from_attr(obj, name: str, key: str) -> Algorithm:
    if isinstance(obj, Algorithm):
        # the proof cache must see an edit of the file: key it by the file's text too (an
        # Algorithm's own source_key, if any, only describes what it was built from)
        return dataclasses.replace(obj, source_key=hashlib.sha256(
            (key + "\0" + obj.source_key).encode()).hexdigest())
    if not callable(obj):
        raise PluginError(f"{name} is not a function or an Algorithm")
    try:
        params = [p for p in inspect.signature(obj).parameters.values()
                  if p.default is inspect.Parameter.empty
                  and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    except (TypeError, ValueError) as e:
        raise PluginError(f"{name}: cannot read the function's signature: {e}") from e
    # a plug-in function may read ar.fmt.frac_bits: not assumed the same at every width
    if len(params) == 2:
        return Algorithm(name=name, axis=obj, source_key=key, width_independent=False,
                         summary=(inspect.getdoc(obj) or "user per-axis test").splitlines()[0])
    if len(params) == 3:
        return Algorithm(name=name, whole=obj, source_key=key, width_independent=False,
                         summary=(inspect.getdoc(obj) or "user whole test").splitlines()[0])
    raise PluginError(f"{name} must take (ar, axis) or (ar, ray, box); it takes "
                      f"{len(params)} required positional parameters")


def load_source(source: str, function: str, *, label: str = "<plug-in>") -> Algorithm:
    """Build an algorithm from plug-in source text (what the gRPC service receives).

    This executes the text: only call it on code you trust.
    """
    if not function.isidentifier():
        raise PluginError(f"function name must be a Python identifier; got {function!r}")
    key = hashlib.sha256((source + "\0" + function).encode()).hexdigest()
    name = f"raabb_plugin_{key[:16]}"
    mod = types.ModuleType(name)
    mod.__file__ = label
    # registered while it runs, as an import would: dataclasses, typing and pickle look
    # a class's module up in sys.modules (a plug-in declaring a dataclass failed without)
    sys.modules[name] = mod
    try:
        code = compile(source, label, "exec")
        exec(code, mod.__dict__)  # noqa: S102 -- plug-ins are code by design
    except Exception as e:  # a broken plug-in is a user error, reported with its cause
        sys.modules.pop(name, None)
        raise PluginError(f"{label}: cannot load: {type(e).__name__}: {e}") from e
    if not hasattr(mod, function):
        raise PluginError(f"{label} has no attribute {function!r}")
    return _from_attr(getattr(mod, function), f"{label}:{function}", key)


def load_plugin(spec: str) -> Algorithm:
    """Load ``path/to/file.py:function``."""
    path_s, _, function = spec.rpartition(":")
    path = pathlib.Path(path_s)
    if not path_s or not function:
        raise PluginError(f"a plug-in is given as path/to/file.py:function; got {spec!r}")
    if not path.is_file():
        raise PluginError(f"plug-in file {path_s!r} does not exist")
    try:
        source = path.read_text()
    except OSError as e:
        raise PluginError(f"cannot read plug-in file {path_s!r}: {e}") from e
    return load_source(source, function, label=path_s)


def get(spec: str) -> Algorithm:
    """A built-in by name, or a plug-in ``file.py:function``.

    Raises:
        InvalidParameter: an unknown name (listing the built-ins).
        PluginError: a plug-in that cannot be loaded.
    """
    if spec in BUILTINS:
        return BUILTINS[spec]
    from raabb.algorithms import widened
    w = widened.parse(spec)
    if w is not None:
        return w
    if ":" in spec and spec.rpartition(":")[0].endswith(".py"):
        return load_plugin(spec)
    raise InvalidParameter("--algorithm", "one of " + ", ".join(BUILTINS)
                           + ", <base>+<family>=<k> (raabb widen's designs) or "
                           "path/to/file.py:function", spec)


def parse_list(text: str) -> list[Algorithm]:
    """Comma-separated algorithm specs (a plug-in path may itself not contain commas)."""
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts:
        raise InvalidParameter("--algorithm", "one or more of " + ", ".join(BUILTINS), text)
    return [get(p) for p in parts]


__all__ = ["BUILTINS", "get", "load_plugin", "load_source", "names", "parse_list"]
