"""Sliding surfaces and the signed power sig(e)^r (THEORY.md section 4).

Plain numpy functions, elementwise over joints. Error convention: ``e = qd - q``,
``edot = qd_dot - q_dot``.
"""

import numpy as np

#: Floor on |e| inside |e|^(r-1) when r < 1 (THEORY.md section 5), so that the derivative of
#: sig(e)^r stays finite at e = 0.
ABS_FLOOR = 1e-6


def sig(e, r):
    """Signed power ``sig(e)^r = |e|^r * sgn(e)``, elementwise (``sig(0) = 0``).

    Args:
        e: array of errors.
        r: positive exponent (scalar or per-element array).
    """
    return np.abs(e) ** r * np.sign(e)


def sig_rate(e, edot, r):
    """Time derivative of sig(e)^r: ``r |e|^(r-1) edot``.

    For r < 1, |e| is floored at :data:`ABS_FLOOR` inside |e|^(r-1) (THEORY.md section 5).

    Args:
        e: array of errors.
        edot: array of error rates.
        r: positive exponent.
    """
    r = np.asarray(r, dtype=float)
    mag = np.abs(e)
    mag = np.where(r < 1.0, np.maximum(mag, ABS_FLOOR), mag)
    return r * mag ** (r - 1.0) * edot


def linear_surface(e, edot, lam):
    """Linear sliding surface ``s = edot + lam * e``.

    Args:
        e: position error qd - q.
        edot: velocity error qd_dot - q_dot.
        lam: positive slope Lambda (scalar or per joint).
    """
    return edot + lam * e


def fast_surface(e, edot, phi1, phi2, r):
    """Fast sliding surface of eq. (6): ``s = edot + phi1 e + phi2 sig(e)^r``.

    Args:
        e: position error qd - q.
        edot: velocity error qd_dot - q_dot.
        phi1: linear gain (scalar or per joint).
        phi2: power-term gain (scalar or per joint).
        r: exponent; r < 1 gives the finite-time (terminal) surface.
    """
    return edot + phi1 * e + phi2 * sig(e, r)


def linear_surface_into(e, edot, lam, out):
    """:func:`linear_surface` written into ``out`` (no allocation); same operations,
    so the same values bit for bit.

    Args:
        e: position error qd - q (n).
        edot: velocity error qd_dot - q_dot (n).
        lam: slope Lambda (scalar or n).
        out: length-n float array that receives s.

    Returns:
        ``out``.
    """
    np.multiply(lam, e, out=out)
    out += edot
    return out


def fast_surface_into(e, edot, phi1, phi2, r, out, work):
    """:func:`fast_surface` written into ``out`` (no allocation); same operations,
    so the same values bit for bit (``sig(e)^r`` is formed as ``copysign(|e|^r, e)``,
    which equals ``|e|^r sgn(e)`` exactly, including 0 at e = 0).

    Args:
        e: position error qd - q (n).
        edot: velocity error qd_dot - q_dot (n).
        phi1: linear gain (scalar or n).
        phi2: power-term gain (scalar or n).
        r: exponent (scalar or n).
        out: length-n float array that receives s.
        work: length-n float scratch array (not aliasing ``out``, ``e`` or ``edot``).

    Returns:
        ``out``.
    """
    np.multiply(phi1, e, out=out)
    out += edot
    sig_into(e, r, work)
    work *= phi2
    out += work
    return out


def sig_into(e, r, out):
    """:func:`sig` written into ``out`` (no allocation) as ``copysign(|e|^r, e)``, which
    equals ``|e|^r sgn(e)`` exactly, including 0 at e = 0.

    Args:
        e: array of errors.
        r: positive exponent (scalar or per-element array).
        out: float array of e's shape that receives sig(e)^r (not aliasing ``e``).

    Returns:
        ``out``.
    """
    np.abs(e, out=out)
    np.power(out, r, out=out)
    return np.copysign(out, e, out=out)


class SurfaceMap:
    """:func:`linear_surface` or :func:`fast_surface` as one matrix-vector product, for a
    cheap evaluation at every sample: ``s = A z`` with ``z = [e, edot]`` and
    ``A = [diag(lam), I]`` (linear), or ``z = [e, edot, sig(e)^r]`` and
    ``A = [diag(phi1), I, diag(phi2)]`` (fast). Equal to the plain functions up to the
    rounding of the sum (the order of the three terms; relative ~1e-16).

    Write ``[e, edot]`` into :attr:`err` (a view into ``z``), then call :meth:`evaluate`.

    Args:
        n: number of joints.
        kind: ``"linear"`` or ``"fast"``.
        lam: slope Lambda (scalar or n), for ``"linear"``.
        phi1: linear gain (scalar or n), for ``"fast"``.
        phi2: power-term gain (scalar or n), for ``"fast"``.
        r: exponent (scalar or n), for ``"fast"``.
    """

    def __init__(self, n, kind, lam=None, phi1=None, phi2=None, r=None):
        fast = kind == "fast"
        self._z = np.zeros((3 if fast else 2) * n)
        self.A = np.zeros((n, self._z.size))
        idx = np.arange(n)
        self.A[idx, n + idx] = 1.0
        if fast:
            self.A[idx, idx] = np.broadcast_to(np.asarray(phi1, dtype=float), n)
            self.A[idx, 2 * n + idx] = np.broadcast_to(np.asarray(phi2, dtype=float), n)
            self._sig = self._z[2 * n :]
            self._r = r
        else:
            self.A[idx, idx] = np.broadcast_to(np.asarray(lam, dtype=float), n)
            self._sig = None
        #: ``[e, edot]`` (2n), a view: write the errors here before :meth:`evaluate`.
        self.err = self._z[: 2 * n]
        #: e and edot, views into :attr:`err`.
        self.e, self.edot = self._z[:n], self._z[n : 2 * n]

    def evaluate(self, out):
        """s at the errors held in :attr:`err`, written into ``out`` (length n).

        Args:
            out: length-n float array that receives s.

        Returns:
            ``out``.
        """
        if self._sig is not None:
            sig_into(self.e, self._r, self._sig)
        return np.dot(self.A, self._z, out=out)
