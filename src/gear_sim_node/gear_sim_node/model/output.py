"""Output stages applied to the simulated pinion acceleration, in order, chunk by chunk.

Each stage keeps its own state (filter memory, random generator), so a stream cut into
chunks gives the same samples as one long run.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from gear_sim_node.model.params import SimConfig

__all__ = ['OutputStage', 'SensorNoise', 'TransferPath', 'output_stages_for']


class OutputStage(Protocol):
    """Turns a chunk of acceleration (m/s^2) into the next stage's input."""

    def process(self, signal: np.ndarray) -> np.ndarray:
        """Process one chunk."""
        ...


class TransferPath:
    """Second-order resonance between mesh and sensor: H(s) = w^2 / (s^2 + 2 zeta w s + w^2).

    Unity gain well below ``natural_hz``; discretised with the bilinear transform, prewarped
    at the resonance.
    """

    def __init__(self, natural_hz: float, damping: float, fs_hz: float) -> None:
        # Imported here: only a configured transfer path needs scipy.signal (~0.5 s to load).
        import scipy.signal

        w = 2.0 * math.pi * natural_hz
        # Prewarp so that the discrete resonance sits exactly at natural_hz.
        wp = 2.0 * fs_hz * math.tan(w / (2.0 * fs_hz))
        num, den = scipy.signal.bilinear([wp * wp], [1.0, 2.0 * damping * wp, wp * wp],
                                         fs=fs_hz)
        self._b = num
        self._a = den
        self._zi = np.zeros(max(len(num), len(den)) - 1)
        self._lfilter = scipy.signal.lfilter

    def process(self, signal: np.ndarray) -> np.ndarray:
        """Filter one chunk, keeping the filter state."""
        out, self._zi = self._lfilter(self._b, self._a, signal, zi=self._zi)
        return out


class SensorNoise:
    """White Gaussian sensor noise of standard deviation ``std_ms2``, seeded."""

    def __init__(self, std_ms2: float, seed: int | None) -> None:
        self.std_ms2 = float(std_ms2)
        self._rng = np.random.default_rng(seed)

    def process(self, signal: np.ndarray) -> np.ndarray:
        """Add noise to one chunk."""
        if self.std_ms2 <= 0.0:
            return signal
        # The draws of normal(0, std) (std times standard normals), summed in place.
        noise = self._rng.standard_normal(signal.shape)
        noise *= self.std_ms2
        noise += signal
        return noise


def output_stages_for(config: SimConfig) -> list[OutputStage]:
    """Transfer path (when configured) then sensor noise."""
    stages: list[OutputStage] = []
    ext = config.extensions
    if ext.transfer_path_hz > 0.0:
        stages.append(TransferPath(ext.transfer_path_hz, ext.transfer_path_damping,
                                   config.fs_hz))
    stages.append(SensorNoise(config.noise_std_ms2, config.seed))
    return stages
