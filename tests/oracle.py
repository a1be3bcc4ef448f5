"""An independent oracle: correct rounding of exact rationals to a format, by hand.

Written from IEEE 754-2019 §4.3 and §7.4 with Python's Fraction, sharing no code with the
backends, so the gmpy2 model (and through it the numpy estimator) is checked against
arithmetic it does not use. Values are returned as Python floats (every format value is
a binary64), zeros with their IEEE sign.
"""

from __future__ import annotations

import math
from fractions import Fraction

from raabb.formats import Format


def _floor_log2(a: Fraction) -> int:
    e = a.numerator.bit_length() - a.denominator.bit_length()
    if Fraction(2) ** e > a:
        e -= 1
    while Fraction(2) ** (e + 1) <= a:
        e += 1
    return e


def round_exact(x: Fraction, fmt: Format, rnd: str, *, zero_sign: bool = False,
                flush: str = "zero") -> float:
    """Round the exact value x to fmt in direction rnd ('rne', 'rtp', 'rtn').

    zero_sign is the sign bit to give an exact zero x (IEEE §6.3 decides it per op).
    flush ('zero' or 'directed') applies only to FTZ formats.
    """
    if x == 0:
        return -0.0 if zero_sign else 0.0
    neg = x < 0
    a = -x if neg else x
    e = _floor_log2(a)
    qe = (e if fmt.ftz else max(e, fmt.emin)) - fmt.frac_bits
    q = Fraction(2) ** qe
    n = a / q
    lo = math.floor(n)
    # the magnitude rounds up for RTP on positives, RTN on negatives
    if rnd == "rne":
        frac = n - lo
        up = frac > Fraction(1, 2) or (frac == Fraction(1, 2) and lo % 2 == 1)
    elif (rnd == "rtp") != neg:
        up = n != lo
    else:
        up = False
    r = (lo + (1 if up else 0)) * q
    if r > fmt.max_finite:
        away = rnd == "rne" or ((rnd == "rtp") != neg)
        val = math.inf if away else float(fmt.max_finite)
        return -val if neg else val
    if fmt.ftz and r < fmt.min_normal:
        if r == 0 or flush == "zero" or rnd == "rne" or not ((rnd == "rtp") != neg):
            return -0.0 if neg else 0.0
        r = fmt.min_normal
    return -float(r) if neg else float(r)
