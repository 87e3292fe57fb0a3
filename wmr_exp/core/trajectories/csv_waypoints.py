"""Reference from a CSV file of timed waypoints, smoothed by quintic splines.

The file needs a header with a time column (``t`` by default) and columns
``x`` and ``y`` (s, m, m), at least 6 rows, strictly increasing times and
finite values. It is read in one bounded pass: at most ``MAX_BYTES`` bytes,
``MAX_ROWS`` rows and ``MAX_FIELD`` characters a field (the spline fit grows
faster than linearly: 1e5 rows take ~3 s), and an error quotes at most
``MAX_QUOTE`` characters of the file. ``x(t)`` and ``y(t)`` are each fitted with a quintic
smoothing spline (``scipy.interpolate.splrep``, ``k = 5``: C^4 with simple
knots), whose derivatives up to the third order are taken analytically
(``BSpline.derivative``) and fed to :func:`~.base.reference_from_planar`,
giving the eq. (5) reference.

Heading: ``atan2(y', x')`` is unwrapped once, at construction, on a grid ten
times finer than the waypoints; its linear interpolation is the heading
guide, so ``theta_r`` is continuous and a function of ``t`` alone.

Outside ``[t_0, t_end]`` the reference is extended by the solution of eq. (5)
with ``v_r`` and ``omega_r`` frozen at their end values (an arc or a line, see
:func:`~.base.constant_twist`): the posture, ``v_r`` and ``omega_r`` stay
continuous and (5) keeps holding, while ``v_r', v_r'', omega_r'`` are 0 there.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np

from .base import Reference, Trajectory, as_time_array, constant_twist, reference_from_planar, require_finite

MIN_ROWS = 6  # a quintic spline needs more than k = 5 points
DEFAULT_RMS_RESIDUAL = 5e-4  # m; default smoothing allows ~0.5 mm RMS deviation
GRID_REFINEMENT = 10  # heading-guide samples per waypoint interval
MIN_SPEED = 1e-6  # m/s, absolute floor for v_r on the sampled range
MIN_SPEED_FRACTION = 1e-3  # v_r must also exceed this fraction of its median
MAX_BYTES = 16 * 2**20  # a waypoint file's size
MAX_ROWS = 100_000  # data rows
MAX_FIELD = 256  # characters of one field
MAX_QUOTE = 40  # characters of the file an error message quotes
NUMBER = re.compile(r"\s*[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?\s*")  # decimal notation only: no 1_0, inf, nan


class CsvWaypoints(Trajectory):
    """Smoothed waypoint reference read from a CSV file.

    Parameters
    ----------
    path : str or Path
        CSV file with a header naming ``time_column``, ``x`` and ``y``.
    smoothing : float, optional
        Smoothing factor ``s`` of ``splrep`` for each coordinate: the
        allowed sum of squared residuals, m^2, finite and >= 0 (0
        interpolates). Default ``n * (0.5 mm)^2`` for ``n`` rows.
    time_column : str
        Name of the time column, s.

    Raises
    ------
    ValueError
        If the file is missing or malformed (one-line message naming the
        file), or if the smoothed speed gets to 0 (waypoints standing still).
    """

    def __init__(self, path, smoothing=None, time_column="t"):
        self.path = Path(path)
        t, x, y = _read_waypoints(self.path, time_column)
        if smoothing is None:
            smoothing = len(t) * DEFAULT_RMS_RESIDUAL**2
        smoothing = require_finite("CsvWaypoints", "smoothing", smoothing)
        if smoothing < 0.0:
            raise ValueError(f"CsvWaypoints: smoothing must be a finite number >= 0, got {smoothing!r}")
        self.smoothing = smoothing
        self.t_start, self.t_end = float(t[0]), float(t[-1])

        from scipy.interpolate import BSpline, splrep  # here: a slow import only a CSV reference needs

        self._x = [BSpline(*splrep(t, x, k=5, s=smoothing))]
        self._y = [BSpline(*splrep(t, y, k=5, s=smoothing))]
        for _ in range(3):  # analytic derivatives: [f, f', f'', f''']
            self._x.append(self._x[-1].derivative())
            self._y.append(self._y[-1].derivative())

        self._grid = np.linspace(self.t_start, self.t_end, GRID_REFINEMENT * (len(t) - 1) + 1)
        dx, dy = self._x[1](self._grid), self._y[1](self._grid)
        speed = np.hypot(dx, dy)
        floor = max(MIN_SPEED, MIN_SPEED_FRACTION * float(np.median(speed)))
        if speed.min() <= floor:
            t_slow = self._grid[np.argmin(speed)]
            raise ValueError(
                f"CsvWaypoints: {self.path}: smoothed speed falls to {speed.min():.3g} m/s "
                f"at t = {t_slow:.6g} s (must stay > {floor:.3g} m/s; do the waypoints stand still?)"
            )
        self._heading = np.unwrap(np.arctan2(dy, dx))
        with np.errstate(all="ignore"):
            ref = self.evaluate(self._grid)
        bad = ~np.all(np.isfinite([ref.x_r, ref.y_r, ref.theta_r, ref.v_r, ref.dv_r, ref.ddv_r, ref.omega_r,
                                   ref.domega_r]), axis=0)
        if bad.any():
            raise ValueError(f"CsvWaypoints: {self.path}: the smoothed reference is not finite at t = "
                             f"{self._grid[np.argmax(bad)]:.6g} s (waypoints too large or times too close?)")

    def evaluate(self, t: np.ndarray) -> Reference:
        """Evaluate the smoothed reference at times ``t`` (s); see the module docstring."""
        t = as_time_array(t)
        t_in = np.clip(t, self.t_start, self.t_end)
        x, dx, ddx, dddx = (spline(t_in) for spline in self._x)
        y, dy, ddy, dddy = (spline(t_in) for spline in self._y)
        guide = np.interp(t_in, self._grid, self._heading)
        inside = reference_from_planar(t_in, x, y, dx, dy, ddx, ddy, dddx, dddy, guide)

        # Frozen-velocity extension of (5) from the clamped time; inside the
        # range t - t_in = 0, so it returns the spline posture unchanged.
        ref = constant_twist(t - t_in, inside.x_r, inside.y_r, inside.theta_r, inside.v_r, inside.omega_r)
        in_range = t == t_in
        return Reference(
            t=t,
            x_r=ref.x_r,
            y_r=ref.y_r,
            theta_r=ref.theta_r,
            v_r=ref.v_r,
            dv_r=np.where(in_range, inside.dv_r, 0.0),
            ddv_r=np.where(in_range, inside.ddv_r, 0.0),
            omega_r=ref.omega_r,
            domega_r=np.where(in_range, inside.domega_r, 0.0),
        )


def _quote(text: str) -> str:
    """``repr`` of at most MAX_QUOTE characters of ``text``."""
    return repr(text[:MAX_QUOTE]) + ("…" if len(text) > MAX_QUOTE else "")


def _read_text(path: Path, fail) -> str:
    """The file's text, read once and at most MAX_BYTES (a device or a growing file cannot hang it)."""
    with path.open("rb") as handle:
        data = handle.read(MAX_BYTES + 1)
    if len(data) > MAX_BYTES:
        fail(f"larger than {MAX_BYTES // 2**20} MiB (at most {MAX_ROWS} rows of t,x,y are read)")
    if b"\x00" in data:
        fail("not a text file (it holds NUL bytes)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        fail(f"not UTF-8 text (byte {exc.start})")


def _read_waypoints(path: Path, time_column: str):
    """Read and validate the ``t, x, y`` columns of a waypoint CSV."""

    def fail(problem: str):
        raise ValueError(f"CsvWaypoints: {path}: {problem}")

    if not path.is_file():
        fail("file not found")
    reader = csv.reader(io.StringIO(_read_text(path, fail), newline=""))
    names = (time_column, "x", "y")
    header, columns, data = None, {}, []
    try:
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            long = next((cell for cell in row if len(cell) > MAX_FIELD), None)
            if long is not None:
                fail(f"line {reader.line_num}: a field of {len(long)} characters (at most {MAX_FIELD}): {_quote(long)}")
            if header is None:
                header = [name.strip() for name in row]
                for name in names:
                    if name not in header:
                        fail(f"column {name!r} missing (header: {_quote(', '.join(header))})")
                    columns[name] = header.index(name)
                continue
            if len(data) >= MAX_ROWS:
                fail(f"more than {MAX_ROWS} data rows (at most {MAX_ROWS})")
            if len(row) != len(header):
                fail(f"line {reader.line_num} has {len(row)} fields, the header has {len(header)}")
            values = []
            for name in names:
                cell = row[columns[name]]
                if not NUMBER.fullmatch(cell):
                    what = "not finite" if cell.strip().lower().lstrip("+-") in ("nan", "inf", "infinity") else \
                        "not a number in decimal notation"
                    fail(f"line {reader.line_num}: {name} = {_quote(cell)} is {what}")
                values.append(float(cell))
            data.append(values)
    except csv.Error as exc:
        if "field larger than field limit" in str(exc):
            fail(f"line {reader.line_num}: a field of over {csv.field_size_limit()} characters (at most {MAX_FIELD})")
        fail(f"line {reader.line_num}: not a CSV file ({_quote(str(exc))})")
    if header is None:
        fail("file is empty (a header with columns t, x, y is required)")
    if len(data) < MIN_ROWS:
        fail(f"{len(data)} data rows, at least {MIN_ROWS} are needed")
    data = np.asarray(data, dtype=float)
    bad = ~np.isfinite(data)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        fail(f"data row {i + 1}: {names[j]} = {data[i, j]} is not finite")

    t, x, y = data.T
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0))
        fail(f"{time_column} not strictly increasing at data row {i + 2} ({t[i + 1]:.6g} after {t[i]:.6g})")
    return t, x, y
