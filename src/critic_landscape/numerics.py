"""The package's tanh for numba kernels, from arithmetic only (no libm call) so that a loop of
them vectorizes: libm's scalar tanh (what numba calls) costs ~25 ns, this ~1 ns.

One method: with y = 2|x| = k ln2 + r, |r| <= ln2/2, expm1(y) = 2^k expm1(r) + (2^k - 1),
expm1(r) by its degree-13 Taylor polynomial (truncation < 2e-17 relative), 2^k exact from an
integer shift, and tanh|x| = expm1(y) / (expm1(y) + 2), which keeps full relative precision
near 0. From |x| = 20 the result is exactly 1, as is np.tanh's in float64 (from |x| = 18.9903;
below 20 this one may still give 1 - 2^-53).

Accuracy (tests/test_numerics.py holds both forms to it against np.tanh over [-50, 50], random
values and 1e-300..50): within 2.3e-16 absolute, 6.4e-16 relative (5 ulp) of tanh.

Two evaluation orders of that one method, each the one its caller needs:

* :func:`tanh_of_scaled` (the ADHDP kernel, adhdp/kernels.py): the training cycles wait on each
  squash, so the polynomial is in Estrin's form (a short dependency chain) and the clamp sits off
  the path to the result; the argument comes as zs q / 2, the bipolar sigmoid (zs = 1) or tanh
  (zs = 2);
* :func:`tanh_throughput` (the landscape engine, landscape/mlp_engine.py): a grid sweep is
  bound by throughput, so Horner's form (fewest operations), with Cody-Waite's split of ln 2.

Merging them into one changes 3.8% of the values, by up to 4 ulp (benchmarks/tanh_forms.py),
and so the bits of every training run (tanh_throughput in the kernel) or of every landscape
(tanh_of_scaled in the engine): both are kept, side by side here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_INV_LN2 = 1.44269504088896338700e00
# ln 2 rounded to double: the one-step reduction's error (k times that of ln 2) is damped by
# tanh's slope ~2^-k, which is enough where the result is rounded to 5 ulp anyway.
_LN2 = 6.93147180559945286227e-01
# Cody-Waite split of ln 2 (fdlibm): k * _LN2_HI is exact for the k <= 58 used here.
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_ROUND = 6755399441055744.0  # 1.5 * 2^52: (t + _ROUND) - _ROUND is t rounded to an integer


# The ADHDP kernel's flags (adhdp/kernels.py says why): no ZeroDivisionError checks, fused
# multiply-adds only.
@njit(cache=True, error_model="numpy", fastmath={"contract"})
def tanh_of_scaled(q: float, zs: float) -> float:
    """tanh(zs q / 2): the bipolar sigmoid (1 - e^-q)/(1 + e^-q) (zs = 1) or tanh(q) (zs = 2).

    y = zs |q| (the method's y = 2|x|); for y > 40 the result is 1, selected after the
    arithmetic (whose k is capped so the shift stays valid). A NaN q gives NaN.
    """
    y = abs(zs * q)
    kf = (y * _INV_LN2 + _ROUND) - _ROUND
    r = y - kf * _LN2
    r2 = r * r
    r4 = r2 * r2
    # expm1(r) = r (c1 + c2 r + ... + c13 r^12), c_n = 1/n!, in pairs, quads, octets
    a0 = 1.0 + r * (1.0 / 2.0)
    a1 = 1.0 / 6.0 + r * (1.0 / 24.0)
    a2 = 1.0 / 120.0 + r * (1.0 / 720.0)
    a3 = 1.0 / 5040.0 + r * (1.0 / 40320.0)
    a4 = 1.0 / 362880.0 + r * (1.0 / 3628800.0)
    a5 = 1.0 / 39916800.0 + r * (1.0 / 479001600.0)
    b0 = a0 + r2 * a1
    b1 = a2 + r2 * a3
    b2 = a4 + r2 * a5
    d0 = b0 + r4 * b1
    d1 = b2 + r4 * (1.0 / 6227020800.0)
    em1_r = r * (d0 + (r4 * r4) * d1)
    k = kf if kf < 58.0 else 58.0  # also maps a NaN kf to a valid shift
    s = np.float64(np.int64(1) << np.int64(k))  # 2^k, exact
    em1 = s * em1_r + (s - 1.0)
    t = em1 / (em1 + 2.0) if y <= 40.0 else 1.0
    t = math.copysign(t, q)
    return t if q == q else q


# Inlined into the landscape engine's kernels (numba IR), so compiled with their flags; these
# are the same (landscape/mlp_engine.py's _FASTMATH).
@njit(
    fastmath={"nsz", "arcp", "contract", "afn", "reassoc"},
    error_model="numpy",
    inline="always",
    cache=True,
)
def tanh_throughput(x: float) -> float:
    """tanh(x); |x| is clamped at 20 before the arithmetic."""
    y = min(abs(x), 20.0) * 2.0
    k = np.int64(y * _INV_LN2 + 0.5)
    kf = np.float64(k)
    r = (y - kf * _LN2_HI) - kf * _LN2_LO
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r
    s = np.float64(np.int64(1) << k)
    em1 = s * p + (s - 1.0)
    return math.copysign(em1 / (em1 + 2.0), x)
