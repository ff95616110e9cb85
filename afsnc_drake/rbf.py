"""Gaussian RBF network of eq. (16)-(17) and its weight update of eq. (24)."""

import numpy as np


def rbf_centers(num_centers, c_span, input_size):
    """Centres of THEORY.md section 4: centre j has all ``input_size`` coordinates equal to
    ``linspace(-c_span, c_span, num_centers)[j]``.

    Args:
        num_centers: number of nodes b (>= 1); one node sits at 0.
        c_span: half-width of the spread of the centres.
        input_size: length of the network input (5 n).

    Returns:
        A (b, input_size) array.
    """
    levels = np.linspace(-c_span, c_span, num_centers) if num_centers > 1 else np.zeros(1)
    return np.repeat(levels[:, None], input_size, axis=1)


def rbf_features(x, centers, width):
    """Gaussian features ``phi_j(x) = exp(-||x - mu_j||^2 / (2 sigma^2))``.

    Args:
        x: network input of length m.
        centers: (b, m) array of centres mu_j.
        width: sigma (> 0).

    Returns:
        A length-b array.
    """
    d = x[None, :] - centers
    return np.exp(-np.einsum("ij,ij->i", d, d) / (2.0 * width * width))


def network_input(q, v, qd, vd, ad):
    """The input ``x = [q, q_dot, qd, qd_dot, qd_ddot]`` (5 n values)."""
    return np.concatenate([q, v, qd, vd, ad])


def weight_update(W, phi, s, q_gain, period):
    """One sampled step of eq. (24): ``W + T phi s^T Q`` with Q = diag(q_gain).

    Args:
        W: (b, n) weights.
        phi: length-b features at this sample.
        s: length-n sliding surface at this sample.
        q_gain: learning rate per joint (scalar or length n).
        period: control period T.
    """
    return W + period * np.outer(phi, s * q_gain)


def weight_update_into(W, phi, s, q_period, work_row, work_bn):
    """:func:`weight_update` done in place: ``W += phi (s Q T)^T`` (no allocation).

    The product T Q is folded into ``q_period``, so the result differs from
    :func:`weight_update` only by rounding (at most one unit in the last place of each
    increment).

    Args:
        W: (b, n) float weights, updated in place.
        phi: length-b features at this sample, or the same as a (b, 1) column (which
            saves making the column view at each call).
        s: length-n sliding surface at this sample.
        q_period: ``q_gain * period``, the learning rate per joint times T (scalar or n).
        work_row: (1, n) float scratch array.
        work_bn: (b, n) float scratch array.

    Returns:
        ``W``.
    """
    np.multiply(s, q_period, out=work_row[0])
    # A (b, 1) x (1, n) product is the outer product (one multiplication per entry).
    np.dot(phi if phi.ndim == 2 else phi[:, None], work_row, out=work_bn)
    W += work_bn
    return W


class RbfFeatureMap:
    """:func:`rbf_features` for fixed centres and width, precomputed for a cheap
    evaluation at every sample.

    It uses ``||x - mu_j||^2 = ||x||^2 - 2 mu_j . x + ||mu_j||^2``: with the augmented
    input ``z = [x, 1, ||x||^2]`` the exponents are one matrix-vector product
    ``G z`` with ``G = [mu / sigma^2, -||mu||^2 / (2 sigma^2), -1 / (2 sigma^2)]``.
    The result equals :func:`rbf_features` up to rounding in the exponent (about
    1e-16 (||x||^2 + ||mu||^2) / (2 sigma^2) absolute, so a relative error of ~1e-15
    on phi for inputs of order one).

    Write the network input into :attr:`x` (a view into the augmented buffer), then
    call :meth:`evaluate`. The buffers belong to the map: one map per controller.

    Args:
        centers: (b, m) array of centres mu_j.
        width: sigma (> 0).
    """

    def __init__(self, centers, width):
        centers = np.asarray(centers, dtype=float)
        b, m = centers.shape
        inv = 1.0 / (2.0 * width * width)
        self.G = np.empty((b, m + 2))
        self.G[:, :m] = 2.0 * inv * centers
        self.G[:, m] = -inv * np.einsum("ij,ij->i", centers, centers)
        self.G[:, m + 1] = -inv
        self._z = np.zeros(m + 2)
        self._z[m] = 1.0
        self._m = m
        #: The network input (length m), a view: write x here before :meth:`evaluate`.
        self.x = self._z[:m]
        #: The features of the last :meth:`evaluate` (length b).
        self.phi = np.empty(b)
        #: :attr:`phi` as a (b, 1) column (a view).
        self.phi_col = self.phi[:, None]

    def evaluate(self, xx=None):
        """The features at the input held in :attr:`x`.

        Args:
            xx: ``||x||^2`` if the caller has already computed it, else None.

        Returns:
            :attr:`phi` (length b), overwritten at each call.
        """
        if xx is None:
            xx = np.dot(self.x, self.x)
        self._z[self._m + 1] = xx
        np.dot(self.G, self._z, out=self.phi)
        np.exp(self.phi, out=self.phi)
        return self.phi
