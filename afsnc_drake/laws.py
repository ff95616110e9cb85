"""Control laws of THEORY.md section 4: the switching function, the torque shared by the
four controllers, and the bounded update of the adaptive gain xi."""

import numpy as np

SWITCHING_MODES = ("sign", "saturation")
#: Leakage modes of the weight update (THEORY.md section 10).
LEAKAGE_MODES = ("none", "sigma", "e")


def switching(s, mode="sign", boundary=0.05):
    """Switching function ``sgn(s)`` or the boundary layer ``sat(s / boundary)``.

    Args:
        s: sliding surface.
        mode: ``"sign"`` or ``"saturation"``.
        boundary: boundary-layer width Phi (> 0), used with ``"saturation"``.
    """
    if mode == "sign":
        return np.sign(s)
    if mode == "saturation":
        return np.clip(s / boundary, -1.0, 1.0)
    raise ValueError(f"switching must be one of {SWITCHING_MODES}, got {mode!r}")


def switching_into(s, mode, boundary, out):
    """:func:`switching` written into ``out`` (no allocation; the same values).

    Args:
        s: sliding surface (n).
        mode: ``"sign"`` or ``"saturation"``.
        boundary: boundary-layer width Phi (> 0), used with ``"saturation"``.
        out: length-n float array that receives sw(s).

    Returns:
        ``out``.
    """
    if mode == "sign":
        return np.sign(s, out=out)
    if mode == "saturation":
        np.divide(s, boundary, out=out)
        return np.clip(out, -1.0, 1.0, out=out)
    raise ValueError(f"switching must be one of {SWITCHING_MODES}, got {mode!r}")


def sliding_torque(s, f_hat, k1, k2, xi, sw):
    """The torque all four controllers share: ``f_hat + (K1 + xi) s + K2 sw(s)``.

    SMC is the case f_hat = 0, xi = 0; NNSMC has xi = 0.

    Args:
        s: sliding surface (n).
        f_hat: network estimate (n), zeros without a network.
        k1: proportional gain K1 (scalar or n).
        k2: switching gain K2 (scalar or n).
        xi: adaptive gain (scalar), 0 without adaptation.
        sw: switching function value sw(s) (n).
    """
    return f_hat + (k1 + xi) * s + k2 * sw


def sliding_torque_into(s, f_hat, k1, k2, xi, sw, out, work):
    """:func:`sliding_torque` written into ``out`` (no allocation; the same operations,
    so the same values bit for bit).

    Args:
        s: sliding surface (n).
        f_hat: network estimate (n), or None for none (SMC).
        k1: proportional gain K1 (scalar or n).
        k2: switching gain K2 (scalar or n).
        xi: adaptive gain (scalar).
        sw: switching function value sw(s) (n).
        out: length-n float array that receives tau (not aliasing the inputs).
        work: length-n float scratch array.

    Returns:
        ``out``.
    """
    np.add(k1, xi, out=work)
    np.multiply(work, s, out=out)
    if f_hat is not None:
        out += f_hat
    np.multiply(k2, sw, out=work)
    out += work
    return out


def xi_update(xi, s, gamma_xi, sigma_xi, xi0, xi_max, period):
    """One sampled step of the bounded adaptive gain:
    ``clip(xi + T (gamma ||s||^2 - sigma (xi - xi0)), 0, xi_max)``.

    With gamma_xi = sigma_xi = 0 (the default) xi stays constant.
    """
    xi_next = xi + period * (gamma_xi * float(s @ s) - sigma_xi * (xi - xi0))
    return min(max(xi_next, 0.0), xi_max)


class TorqueMap:
    """:func:`sliding_torque` as one matrix-vector product, for a cheap evaluation at
    every sample: ``tau = K [s, sw, f_hat]`` with ``K = [diag(K1 + xi), diag(K2), I]``
    (the diagonal of the first block is refreshed when xi changes). Equal to
    :func:`sliding_torque` up to the rounding of the sum (relative ~1e-16).

    Write s, sw(s) and f_hat into :attr:`s`, :attr:`sw` and :attr:`f_hat` (views into
    one buffer; f_hat stays 0 for a controller without a network), then call
    :meth:`evaluate`.

    Args:
        n: number of joints.
        k1: proportional gain K1 (scalar or n).
        k2: switching gain K2 (scalar or n).
    """

    def __init__(self, n, k1, k2):
        self._u = np.zeros(3 * n)
        self.s, self.sw, self.f_hat = self._u[:n], self._u[n : 2 * n], self._u[2 * n :]
        self.K = np.zeros((n, 3 * n))
        idx = np.arange(n)
        self.K[idx, n + idx] = np.broadcast_to(np.asarray(k2, dtype=float), n)
        self.K[idx, 2 * n + idx] = 1.0
        # The diagonal of the first block, a strided view into K.
        self._gain = self.K.reshape(-1)[:: 3 * n + 1]
        self._k1 = np.broadcast_to(np.asarray(k1, dtype=float), n).copy()
        self._xi = None

    def evaluate(self, xi, out):
        """tau for the adaptive gain ``xi`` (0 without adaptation), into ``out``.

        Args:
            xi: adaptive gain (scalar).
            out: length-n float array that receives tau.

        Returns:
            ``out``.
        """
        if xi != self._xi:
            np.add(self._k1, xi, out=self._gain)
            self._xi = xi
        return np.dot(self.K, self._u, out=out)
