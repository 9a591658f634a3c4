"""A force time series (from a CSV file), linear between samples and zero outside them."""

from pathlib import Path
from typing import Literal

import numpy as np

from ..core.kernel import shipped_wind_law
from .base import CompiledWind, _Strict


@shipped_wind_law
def tabulated_law(t, xi, dxi, params, data, force):
    """``data = [t (s), F_x, F_y, F_z (N)]`` rows (N, 4), times strictly increasing: linear in between."""
    n = data.shape[0]
    force[0] = force[1] = force[2] = 0.0
    if not data[0, 0] <= t <= data[n - 1, 0]:
        return 0
    if t == data[n - 1, 0]:
        for i in range(3):
            force[i] = data[n - 1, 1 + i]
        return 0
    lo, hi = 0, n - 1  # data[lo, 0] <= t < data[hi, 0]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if data[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    for i in range(3):
        slope = (data[hi, 1 + i] - data[lo, 1 + i]) / (data[hi, 0] - data[lo, 0])
        force[i] = slope * (t - data[lo, 0]) + data[lo, 1 + i]
    return 0


class TabulatedWind(CompiledWind):
    """A force time series (N, F_W), linear between samples and zero outside them.

    Parameters
    ----------
    t : array_like (N,)
        Strictly increasing, finite times (s), N >= 2.
    force : array_like (N, 3)
        Finite forces (N).
    """

    law = tabulated_law

    class Config(_Strict):
        """A force time series read from a CSV file with columns t, fx, fy, fz (s, N); zero outside it.
        A relative ``file`` is read from the scenario file's folder."""

        kind: Literal["csv"] = "csv"
        file: str

        def describe(self):
            from pathlib import Path

            return f"wind force from {Path(self.file).name}"

    @classmethod
    def from_config(cls, config, base_dir=None):
        path = Path(config.file)
        if not path.is_absolute() and base_dir is not None and not path.exists():
            path = Path(base_dir) / path
        return cls.from_csv(path)

    def __init__(self, t, force):
        self.t = np.asarray(t, dtype=float)
        self.values = np.asarray(force, dtype=float)
        if self.t.ndim != 1 or self.values.shape != (len(self.t), 3) or len(self.t) < 2:
            raise ValueError(f"wind: need N >= 2 times and an (N, 3) force table, got {self.t.shape} and {self.values.shape}")
        if not (np.all(np.isfinite(self.t)) and np.all(np.isfinite(self.values))):
            raise ValueError("wind: times and forces must be finite numbers")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("wind: times must increase strictly")
        super().__init__(data=np.column_stack([self.t, self.values]))

    @classmethod
    def from_csv(cls, path):
        """Read columns ``t, fx, fy, fz`` (s, N) from a CSV file with a header line."""
        import warnings

        from pathlib import Path

        if Path(path).exists() and not Path(path).is_file():  # a FIFO or a device blocks the read: refused
            raise ValueError(f"wind.file: {path} is not a regular file")
        try:
            with open(path, encoding="utf-8-sig") as fh:
                header = [name.strip().lower() for name in fh.readline().split(",")]
            if header != ["t", "fx", "fy", "fz"]:  # columns are read by position: their names must say so
                raise ValueError(f"its header is {','.join(header) or 'empty'}, expected t,fx,fy,fz")
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # an empty file is numpy's warning: here, a refusal
                data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, encoding="utf-8-sig")
        except (OSError, ValueError, UnicodeDecodeError, UserWarning) as exc:
            raise ValueError(f"wind.file: cannot read {path} as CSV columns t, fx, fy, fz ({exc})") from None
        if data.shape[1] != 4:
            raise ValueError(f"wind.file: {path} has {data.shape[1]} columns, expected 4 (t, fx, fy, fz)")
        try:
            return cls(data[:, 0], data[:, 1:])
        except ValueError as exc:
            raise ValueError(f"wind.file: {path}: {str(exc).removeprefix('wind: ')}") from None
