"""Band-limited DFT amplitude of the estimated force over a sliding window (Paper II Eq. 4).

For each Cartesian axis ``i`` and the last ``N`` samples ``x_i[n-N+1 .. n]``,

    X_k     = sum_{j=0}^{N-1} x_i[n-N+1+j] exp(-2 pi i k j / N)          (window DFT, bin k)
    A_k     = 2 |X_k| / N                                                (single-sided amplitude [N])
    F_w^i   = max_{k : k/(N h) in [w_min, w_max]} A_k                    (L-inf norm over the band)

The amplitude normalisation ``2|X_k|/N`` (a sinusoid of amplitude ``a`` at bin ``k`` gives
``A_k = a``) is this implementation's reading: the paper gives ``F_th`` in newtons without the
scaling; with it a sudden force step ``s`` peaks at ``A_5 = 2 s / (N sin(pi 5/N)) ~ 0.127 s`` for
N = 500 at 10 Hz.

:class:`SlidingDFT` updates only the band's bins, ``O(bins)`` per sample and axis: with the
bins accumulated in absolute-index phase, ``X'_k += (x[n] - x[n-N]) W[k, n mod N]`` with the
table ``W[k, m] = exp(-2 pi i k m / N)``; ``|X'_k| = |X_k|`` (a pure phase shift), and there is no
multiplicative twiddle recursion, so rounding errors only add (an exact :meth:`SlidingDFT.resync`
runs every ``resync_every`` samples anyway). :class:`NaiveSpectrum` recomputes a full FFT of the
window every sample, the reference and the per-step cost comparison.

Start-up: the window is pre-filled with the first sample (a constant signal before time 0), so
a constant force offset at start does not look like a step.
"""

from __future__ import annotations

import numpy as np

from pandahrc.contact.parameters import ContactParameters


class SlidingDFT:
    """Recursive DFT of ``channels`` signals restricted to ``bins``; :meth:`update` is O(bins)."""

    def __init__(
        self, N: int, bins: range | np.ndarray, channels: int = 3, resync_every: int = 60_000
    ) -> None:
        if N < 2:
            raise ValueError(f"sliding DFT needs N >= 2, got {N}")
        self.N = int(N)
        self.bins = np.asarray(list(bins), dtype=int)
        if self.bins.size == 0:
            raise ValueError("sliding DFT needs at least one bin")
        if np.any(self.bins < 0) or np.any(self.bins > self.N // 2):
            raise ValueError(f"bins must lie in [0, N/2] = [0, {self.N // 2}]")
        self.channels = int(channels)
        m = np.arange(self.N)
        self._W = np.exp(-2j * np.pi * np.outer(self.bins, m) / self.N)  # (bins, N)
        self._scale = np.where((self.bins == 0) | (2 * self.bins == self.N), 1.0, 2.0) / self.N
        self.resync_every = int(resync_every)
        self.reset()

    @classmethod
    def from_parameters(cls, params: ContactParameters, channels: int = 3) -> SlidingDFT:
        return cls(params.N, params.bins, channels)

    def reset(self) -> None:
        """Forget the window; the next sample pre-fills it."""
        self._buffer = np.zeros((self.N, self.channels))
        self._X = np.zeros((self.bins.size, self.channels), dtype=complex)
        self._n = 0  # absolute index of the next sample
        self._started = False

    def update(self, x: np.ndarray) -> np.ndarray:
        """Push one sample ``x`` (channels,); returns ``F_w`` per channel (max band amplitude)."""
        x = np.asarray(x, dtype=float)
        if not self._started:
            self._buffer[:] = x
            self._X = self._W @ self._buffer  # the constant window's DFT (non-zero at DC only)
            self._started = True
        slot = self._n % self.N
        delta = x - self._buffer[slot]
        self._buffer[slot] = x
        self._X += self._W[:, slot, None] * delta[None, :]
        self._n += 1
        if self._n % self.resync_every == 0:
            self.resync()
        return self.norms()

    def amplitudes(self) -> np.ndarray:
        """``A_k`` for every band bin and channel, shape (bins, channels) [signal units]."""
        return np.abs(self._X) * self._scale[:, None]

    def norms(self) -> np.ndarray:
        """``F_w^i = max_k A_k`` per channel."""
        return self.amplitudes().max(axis=0)

    def window(self) -> np.ndarray:
        """The current window in time order, shape (N, channels)."""
        slot = self._n % self.N
        return np.roll(self._buffer, -slot, axis=0)

    def resync(self) -> None:
        """Recompute the bins exactly from the buffer (absolute phase), O(N bins)."""
        self._X = self._W @ self._buffer


class NaiveSpectrum:
    """The same ``F_w`` by a full real FFT of the whole window every sample (O(N log N))."""

    def __init__(self, N: int, bins: range | np.ndarray, channels: int = 3) -> None:
        self.N = int(N)
        self.bins = np.asarray(list(bins), dtype=int)
        self.channels = int(channels)
        self._scale = np.where((self.bins == 0) | (2 * self.bins == self.N), 1.0, 2.0) / self.N
        self.reset()

    @classmethod
    def from_parameters(cls, params: ContactParameters, channels: int = 3) -> NaiveSpectrum:
        return cls(params.N, params.bins, channels)

    def reset(self) -> None:
        self._buffer = np.zeros((self.N, self.channels))
        self._n = 0
        self._started = False

    def update(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if not self._started:
            self._buffer[:] = x
            self._started = True
        self._buffer[self._n % self.N] = x
        self._n += 1
        window = np.roll(self._buffer, -(self._n % self.N), axis=0)
        spectrum = np.fft.rfft(window, axis=0)[self.bins]
        return (np.abs(spectrum) * self._scale[:, None]).max(axis=0)
