"""Disturbance ``random``: band-limited Gaussian force and torque, seeded (SPEC §5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


@disturbance("random", "band-limited Gaussian force and torque (std_F, std_T, Butterworth low-pass at cutoff_hz), seeded")
@dataclass
class RandomNoise(Part):
    """Band-limited Gaussian force and torque: white noise through a zero-phase Butterworth
    low-pass of the given order and cutoff, drawn on the half-step grid, scaled to std_F, std_T."""

    std_F: float = num(0.5, ge=0.0, unit="N", magnitude="linear")
    std_T: float = num(0.25, ge=0.0, unit="N m", magnitude="linear")
    cutoff_hz: float = num(5.0, gt=0.0, unit="Hz")
    order: int = num(4, ge=1, le=10, integer=True)
    ranges: dict = ranges(std_F=[2.0, 8.0], std_T=[0.5, 2.0], cutoff_hz=[1.0, 10.0])

    def stochastic(self):
        return self.std_F > 0 or self.std_T > 0

    def check(self, dt: float, duration: float):
        """(key, what is allowed) when the cutoff (or the top of its range) is not below the
        half-step grid's Nyquist rate."""
        nyquist = 1.0 / dt
        if self.cutoff_hz >= nyquist:
            return "cutoff_hz", f"must be < {nyquist:g} Hz (the Nyquist rate of the dt/2 grid)"
        if max(self.ranges.get("cutoff_hz", [0.0])) >= nyquist:
            return "ranges", f"cutoff_hz must stay < {nyquist:g} Hz (the Nyquist rate of the dt/2 grid)"
        return None

    def apply(self, sc: Scenario, rng) -> None:
        # the white noise is drawn with a margin of 4 / cutoff_hz seconds on each side and the
        # filtered band cropped to the run: no edge transient of the zero-phase filter
        fs = 2.0 / sc.dt
        from scipy import signal  # here: its import is slow, and most runs draw no random noise

        sos = signal.butter(self.order, self.cutoff_hz, fs=fs, output="sos")
        margin = int(math.ceil(4.0 * fs / self.cutoff_hz))
        white = rng.standard_normal((sc.t_half.size + 2 * margin, 2))
        band = signal.sosfiltfilt(sos, white, axis=0)[margin:margin + sc.t_half.size]
        band /= np.maximum(band.std(axis=0), 1e-300)
        sc.d_ext += band * (self.std_F, self.std_T)
