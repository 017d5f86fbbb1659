"""The exponential of eq 4 in plain arithmetic, so that the loops of the sound sums vectorise.

``math.exp`` compiles to a call of the C library's ``exp``, one value per call: a loop over
receivers that calls it cannot be vectorised (numba vectorises such calls only with Intel's
SVML, which the llvmlite wheels from the package index do not have; ``numba -s`` here:
"SVML Operational: False").  :func:`exp` below is made of additions, multiplications, a
floor and a table lookup, which LLVM's loop vectoriser turns into AVX2 / AVX-512 code, and
its value depends on no C library: the same bits on every machine and libc.

Method (the textbook one, e.g. Muller, *Elementary Functions*, ch. 11): ``x = k ln2 + r``
with ``k = floor(x / ln2 + 1/2)``, so ``|r| <= ln2 / 2``; ``ln2`` is split into a high part
with trailing zero bits and a low part (Cody and Waite), so ``k * LN2_HI`` is exact for
``|k| <= 2^11``; ``exp(r)`` is the Taylor polynomial of degree 13, its terms of degree 4 to 13 by Estrin's
scheme (short chains of operations, which the scalar loops need too) and the last four
steps by Horner's (truncation below 5e-18 relative, under a twentieth of a unit in the
last place); then
``exp(x) = 2^k exp(r)``, ``2^k`` from a table.  Against the C library: at most 1 unit in the
last place apart, the same value for about 9 in 10 arguments
(``test/core/test_fast_exp.py``).

Domain: ``x`` in [:data:`X_MIN`, :data:`X_MAX`] (the C library's exp is finite and not 0 there
but for the subnormal tail); ``x`` outside is clamped to it (eq 4 takes ``x = -alpha d <= 0``).
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.jit import njit

#: ln 2 in two parts (fdlibm's e_exp.c constants): LN2_HI has 11 trailing zero bits
LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e+00
#: the arguments :func:`exp` takes as they are; others are clamped to this range
X_MIN = -745.0
X_MAX = 709.0
#: 2^k for k = K_MIN .. K_MAX (2^-1075 is 0.0)
K_MIN = -1075
K_MAX = 1023
POW2 = np.ldexp(1.0, np.arange(K_MIN, K_MAX + 1))
#: 1 / n! for n = 13 .. 2, the Taylor coefficients above the linear term
_C13, _C12, _C11, _C10, _C9, _C8, _C7, _C6, _C5, _C4, _C3, _C2 = (
    1.0 / math.factorial(n) for n in range(13, 1, -1))


@njit(inline="always")
def exp(x):
    """Return e^x (``x`` a float; clamped to [X_MIN, X_MAX]), within 1 ulp of the C library's exp."""
    x = min(max(x, X_MIN), X_MAX)
    k = math.floor(x * INV_LN2 + 0.5)
    r = (x - k * LN2_HI) - k * LN2_LO
    # the terms of degree 4..13 by Estrin's scheme (short chains of operations), then
    # the last four steps by Horner's, which keep the rounding of the result within 1 ulp
    r2 = r * r
    r4 = r2 * r2
    t = ((_C4 + _C5 * r) + (_C6 + _C7 * r) * r2) + ((_C8 + _C9 * r) + (_C10 + _C11 * r) * r2) * r4
    t = t + (_C12 + _C13 * r) * (r4 * r4)
    q = t * r + _C3
    q = q * r + _C2
    q = q * r + 1.0
    q = q * r + 1.0
    return q * POW2[k - K_MIN]
