"""raabb: verification of reduced-precision ray/box intersection hardware.

Core modules: :mod:`raabb.formats` (formats and hardware semantics), :mod:`raabb.arith`
(the arithmetic interface), :mod:`raabb.algorithms` (the tests, written once),
:mod:`raabb.backends` (their interpreters), :mod:`raabb.reference` (the exact answer),
:mod:`raabb.vectors` (workloads and files) and :mod:`raabb.sweep` (false-hit rates).
"""

__version__ = "0.1.0"
