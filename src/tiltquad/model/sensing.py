"""What the controller measures: the state, and the tool's contact force, some samples old, with seeded Gaussian noise."""

import numpy as np

from ..core.kernel import kernel


@kernel(inline=True)
def measure_into(ring, k, delay, xi, dxi, noise_xi, noise_dxi, row, xi_m, dxi_m):
    """The measurement at sample ``k``: the true state ``delay`` samples old (the first one while there
    is none that old) plus the noise of this sample.

    ``ring`` (delay + 1, 16) keeps the last true states ``[xi, dxi]``; this sample's is stored first.
    ``noise_xi[row]``, ``noise_dxi[row]`` (8,) are this sample's noise, already scaled by the
    standard deviations (m, rad; m/s, rad/s).
    """
    d1 = ring.shape[0]
    slot = k % d1
    for i in range(8):
        ring[slot, i] = xi[i]
        ring[slot, 8 + i] = dxi[i]
    src = max(0, k - delay) % d1
    for i in range(8):
        xi_m[i] = ring[src, i] + noise_xi[row, i]
        dxi_m[i] = ring[src, 8 + i] + noise_dxi[row, i]


@kernel(inline=True)
def measure_force_into(ring, k, delay, f, noise, row, f_m):
    """The force sensor at sample ``k``: the contact force ``f`` (3,) N ``delay`` samples old (the first one
    while there is none that old) plus this sample's noise ``noise[row]`` (3,) N, into ``f_m`` (3,).
    ``ring`` (delay + 1, 3) keeps the last true forces, as :func:`measure_into`'s."""
    d1 = ring.shape[0]
    slot = k % d1
    for i in range(3):
        ring[slot, i] = f[i]
    src = max(0, k - delay) % d1
    for i in range(3):
        f_m[i] = ring[src, i] + noise[row, i]


class Sensor:
    """The controller's measurement: ``delay`` samples old, with Gaussian noise (seeded).

    Each sample draws 16 standard normals from the run's generator (8 for ``xi``, then 8 for
    ``dxi``), so both simulation paths see the same noise for the same seed.

    The force sensor at the tool (:func:`measure_force_into`) has the same delay; its noise comes
    from a generator of its own (spawned from the run's), so adding it leaves the state's noise as it was;
    its bias is added to every sample's noise (both paths read the force's offsets from :meth:`force_noise`).

    Parameters
    ----------
    noise_xi, noise_dxi : float or array_like (8,)
        Standard deviations (m, rad; m/s, rad/s), >= 0.
    delay : int
        Samples of delay, >= 0 (before enough samples exist, the first state is repeated).
    noise_force : float or array_like (3,)
        Standard deviation of the force sensor's noise (N, per F_W axis), >= 0.
    bias_force : float or array_like (3,)
        The force sensor's constant offset (N, per F_W axis), any sign.
    """

    def __init__(self, noise_xi=0.0, noise_dxi=0.0, delay=0, noise_force=0.0, bias_force=0.0):
        self.noise_xi = np.broadcast_to(np.asarray(noise_xi, float), (8,)).copy()
        self.noise_dxi = np.broadcast_to(np.asarray(noise_dxi, float), (8,)).copy()
        if not (np.all(np.isfinite(self.noise_xi)) and np.all(np.isfinite(self.noise_dxi))):
            raise ValueError("sensing: noise standard deviations must be finite")
        if np.any(self.noise_xi < 0) or np.any(self.noise_dxi < 0):
            raise ValueError("sensing: noise standard deviations must be >= 0")
        self.noise_force = np.broadcast_to(np.asarray(noise_force, float), (3,)).copy()
        if not np.all(np.isfinite(self.noise_force)) or np.any(self.noise_force < 0):
            raise ValueError("sensing.noise_force: standard deviations must be finite and >= 0")
        self.bias_force = np.broadcast_to(np.asarray(bias_force, float), (3,)).copy()
        if not np.all(np.isfinite(self.bias_force)):
            raise ValueError("sensing.bias_force: must be finite")
        if int(delay) != delay or delay < 0:
            raise ValueError(f"sensing.delay: must be a whole number >= 0, got {delay}")
        self.delay = int(delay)
        self.rng = None
        self._ring = None
        self._k = 0

    @property
    def ideal(self):
        return (self.delay == 0 and not np.any(self.noise_xi) and not np.any(self.noise_dxi)
                and not np.any(self.noise_force) and not np.any(self.bias_force))

    def reset(self, rng=None):
        self.rng = np.random.default_rng() if rng is None else rng
        # spawning does not advance the run's generator: the state's noise stays what it was
        self.force_rng = self.rng.spawn(1)[0] if np.any(self.noise_force) else None
        self._ring = np.zeros((self.delay + 1, 16))
        self._force_ring = np.zeros((self.delay + 1, 3))
        self._k = 0
        self._kf = 0

    def force_noise(self, n):
        """The force sensor's offsets of the next ``n`` samples (n, 3) N: its scaled noise plus its bias."""
        if self.force_rng is None:
            return np.broadcast_to(self.bias_force, (n, 3)).copy()
        return self.noise_force * self.force_rng.standard_normal((n, 3)) + self.bias_force

    def measure_force(self, f):
        """The measured contact force (3,) N for the true one ``f`` at this sample (once per sample, in order)."""
        out = np.empty(3)
        measure_force_into(self._force_ring, self._kf, self.delay, np.ascontiguousarray(f, dtype=float),
                           self.force_noise(1), 0, out)
        self._kf += 1
        return out

    def noise(self, n):
        """The scaled noise of the next ``n`` samples: ``(xi (n, 8), dxi (n, 8))``, drawn as :meth:`measure` would."""
        draws = self.rng.standard_normal((n, 16))
        return self.noise_xi * draws[:, :8], self.noise_dxi * draws[:, 8:]

    def measure(self, xi, dxi):
        """``(xi_m, dxi_m)`` (8,) for the true state at this sample (call once per sample, in order)."""
        nx, ndx = self.noise(1)
        xi_m, dxi_m = np.empty(8), np.empty(8)
        measure_into(self._ring, self._k, self.delay, np.ascontiguousarray(xi, dtype=float),
                     np.ascontiguousarray(dxi, dtype=float), nx, ndx, 0, xi_m, dxi_m)
        self._k += 1
        return xi_m, dxi_m
