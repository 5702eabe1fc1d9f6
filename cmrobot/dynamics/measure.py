"""A camera-tracked marker turned into the end point's residual vibration (the paper's
Section VI experiment: high-speed camera, red marker at A13, Y and Z responses).

Input: a CSV with a time column [s] (or a frame index and the frame rate) and the
marker's pixel coordinates. Steps, each recorded in the result:

1. **Scale**: metres per pixel, given, or from two image points a known distance apart.
2. **World axes**: the image must look at the arm plane (YOZ at theta1 = 0); each world
   axis is plus or minus an image axis, default ``y=x, z=-y`` (image x to the right =
   world +y, image y downwards = world -z).
3. **Rest position**: the mean over the first ``rest_s`` seconds (before the excitation;
   checked to be at rest: RMS deviation below 5 % of the swing).
4. **Detrend**: ``linear`` subtracts the line through the mean of the first and of the
   last ``rest_s`` seconds (a drifting camera); it needs the record to end at rest (the
   last window's RMS deviation at most twice the first's, i.e. noise, plus 0.5 % of the
   swing).
   ``offset`` subtracts the rest position only. ``auto`` (default): linear when the
   record ends at rest, else offset.
5. **Low-pass**: zero-phase Butterworth (order 4) at ``lowpass_hz``; ``"auto"`` =
   5 x the dominant frequency of the record (keeps the response, drops the pixel noise),
   below the Nyquist frequency.
6. **Start** of the residual vibration: :func:`cmrobot.dynamics.signals.residual_start_s`
   (the first major extremum of the dominant axis), unless given.
7. **Metrics**: :func:`cmrobot.fem.residual_vibration` of y and z from the start (the
   same metrics as the model; the model's window starts when its load ends, which lies
   before the first major extremum by a fraction of a period: the attenuation times
   differ by that much, the amplitudes and periods do not).

:meth:`MeasuredResponse.reference` is the filtered response from the start, resampled so
that t = 0 is the start exactly: a calibration reference with ``clock="residual"``.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from cmrobot import fem
from cmrobot.dynamics.reference import Reference
from cmrobot.dynamics.signals import lowpass, residual_start_s
from cmrobot.errors import InputError, translate_fem_errors

__all__ = ["DETRENDS", "MarkerTrack", "MeasuredResponse", "load_marker_csv", "measure_track", "scale_from_points"]

DETRENDS = ("auto", "linear", "offset")
#: The record starts at rest: RMS deviation of the first window below this fraction of the swing.
REST_FRACTION = 0.05
#: It ends at rest when the last window's RMS deviation is at most twice the first's (the
#: noise) plus this fraction of the swing.
END_REST_FRACTION = 0.005
#: ``lowpass_hz="auto"``: this many times the record's dominant frequency.
AUTO_CUTOFF_FACTOR = 5.0
MIN_TRACK_SAMPLES = 16


@dataclass(frozen=True)
class MarkerTrack:
    """Pixel track of the marker.

    Attributes:
        t_s: Sample times [s], uniform, starting at 0.
        x_px, y_px: Image coordinates [px] (x to the right, y downwards).
        source: File name.
    """

    t_s: np.ndarray = field(repr=False)
    x_px: np.ndarray = field(repr=False)
    y_px: np.ndarray = field(repr=False)
    source: str = ""

    @property
    def dt_s(self) -> float:
        """Sampling interval [s]."""
        return float((self.t_s[-1] - self.t_s[0]) / (self.t_s.size - 1))


def _column(rows, name: str, path, found) -> np.ndarray:
    values = np.empty(len(rows))
    for i, row in enumerate(rows):
        text = row.get(name)
        try:
            values[i] = float(text)
        except (TypeError, ValueError):
            raise InputError(f"track {str(path)!r} row {i + 2}: {name} = {text!r} is missing or not a number "
                             "(a frame where tracking was lost? drop or interpolate it)") from None
        if not np.isfinite(values[i]):
            raise InputError(f"track {str(path)!r} row {i + 2}: {name} is {text!r} (NaN/inf: tracking lost?); "
                             "drop or interpolate that frame")
    return values


def load_marker_csv(path, *, fps: float | None = None, time_column: str = "t_s", frame_column: str = "frame",
                    x_column: str = "x_px", y_column: str = "y_px") -> MarkerTrack:
    """Read a marker track CSV.

    Time comes from ``time_column`` [s], or, when ``fps`` is given, from ``frame_column``
    (frame index) / ``fps`` [frames per second].

    Raises:
        InputError: unreadable file, missing (unknown) columns (lists those found), NaN or
            non-numeric values (names the row), time missing, not strictly increasing or
            not uniform (a dropped frame), fewer than 16 samples, a bad ``fps``.
    """
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            rows = list(reader)
            found = list(reader.fieldnames or [])
    except OSError as exc:
        raise InputError(f"cannot read track {str(path)!r}: {exc.strerror}") from exc
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"track {str(path)!r} is not a CSV text file ({exc})") from exc
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps = {fps!r} must be finite and > 0 (frames per second)")
    if not found:
        raise InputError(f"track {str(path)!r} is empty; it needs a header line ({time_column},{x_column},{y_column}, "
                         f"or {frame_column},{x_column},{y_column} with fps) and at least {MIN_TRACK_SAMPLES} samples")
    clock = frame_column if fps is not None else time_column
    missing = [c for c in (clock, x_column, y_column) if c not in found]
    if missing:
        hint = ("give the frame index column and --fps" if fps is None and time_column in missing else "name the columns")
        raise InputError(f"track {str(path)!r} has no column {', '.join(repr(m) for m in missing)}; found {found}: {hint}")
    if len(rows) < MIN_TRACK_SAMPLES:
        raise InputError(f"track {str(path)!r} has {len(rows)} samples; need at least {MIN_TRACK_SAMPLES}")
    clock_values = _column(rows, clock, path, found)
    t = clock_values / fps if fps is not None else clock_values
    steps = np.diff(t)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        raise InputError(f"track {str(path)!r}: {clock} is not strictly increasing at row {bad + 3} "
                         f"({clock_values[bad + 1]!r} after {clock_values[bad]!r}); sort the track or drop duplicates")
    if np.abs(steps - np.median(steps)).max() > 1e-3 * np.median(steps):
        bad = int(np.argmax(np.abs(steps - np.median(steps)) > 1e-3 * np.median(steps)))
        raise InputError(f"track {str(path)!r}: samples are not uniform ({clock} jumps from {clock_values[bad]!r} to "
                         f"{clock_values[bad + 1]!r} at row {bad + 3}; a dropped frame?); resample the track uniformly")
    return MarkerTrack(t - t[0], _column(rows, x_column, path, found), _column(rows, y_column, path, found), str(path))


def scale_from_points(p1_px, p2_px, distance_m: float) -> float:
    """Metres per pixel from two image points ``(x, y)`` [px] a known ``distance_m`` [m] apart.

    Raises:
        InputError: coincident points, a distance not > 0, non-finite values.
    """
    p1, p2 = np.asarray(p1_px, float), np.asarray(p2_px, float)
    if p1.shape != (2,) or p2.shape != (2,) or not (np.all(np.isfinite(p1)) and np.all(np.isfinite(p2))):
        raise InputError(f"calibration points {p1_px!r}, {p2_px!r} must each be two finite pixel coordinates (x, y)")
    pixels = float(np.linalg.norm(p2 - p1))
    if pixels == 0.0:
        raise InputError(f"calibration points {p1.tolist()} and {p2.tolist()} coincide: the scale would be infinite; "
                         "pick two points far apart")
    if not (np.isfinite(distance_m) and distance_m > 0):
        raise InputError(f"calibration distance {distance_m!r} m must be finite and > 0")
    return distance_m / pixels


def _parse_axes(text: str) -> dict:
    """``"y=x,z=-y"`` -> {"y": (+1, "x"), "z": (-1, "y")}."""
    out = {}
    for part in str(text).split(","):
        match = re.fullmatch(r"\s*([yz])\s*=\s*([+-]?)\s*([xy])\s*", part)
        if match is None:
            raise InputError(f"image axes {text!r} must read like y=x,z=-y (world y and z as +- image x or y)")
        out[match[1]] = (-1.0 if match[2] == "-" else 1.0, match[3])
    if set(out) != {"y", "z"} or out["y"][1] == out["z"][1]:
        raise InputError(f"image axes {text!r} must give world y and z, from different image axes (e.g. y=x,z=-y)")
    return out


@dataclass(frozen=True)
class MeasuredResponse:
    """A marker track converted to A13's displacement and its residual-vibration metrics.

    Attributes:
        t_s: Times [s] from the record's start.
        y_m, z_m: Filtered displacement about the rest position [m].
        unfiltered_y_m, unfiltered_z_m: The same before the low-pass [m].
        start_s: Start of the residual vibration [s] (see the module docstring).
        start_axis: Axis the start was found on (``"y"``/``"z"``; ``"given"`` if given).
        metrics: ``{"y": fem.ResidualVibration, "z": ...}`` from ``start_s``.
        m_per_px: Scale [m/px].
        axes: Image-to-world axes, e.g. ``"y=x,z=-y"``.
        rest_px: Rest position of the marker (x, y) [px].
        rest_s: Length of the rest windows [s].
        detrend: The detrend applied (``"linear"`` or ``"offset"``).
        lowpass_hz: Low-pass cutoff [Hz] (None: not filtered).
        noise_m: RMS of the filtered displacement over the leading rest window (y, z) [m].
        source: The track's file.
        warnings: Things to look at (e.g. an attenuation threshold within the noise).
    """

    t_s: np.ndarray = field(repr=False)
    y_m: np.ndarray = field(repr=False)
    z_m: np.ndarray = field(repr=False)
    unfiltered_y_m: np.ndarray = field(repr=False)
    unfiltered_z_m: np.ndarray = field(repr=False)
    start_s: float
    start_axis: str
    metrics: dict
    m_per_px: float
    axes: str
    rest_px: tuple
    rest_s: float
    detrend: str
    lowpass_hz: float | None
    noise_m: tuple
    source: str = ""
    warnings: tuple = ()

    @property
    def dt_s(self) -> float:
        """Sampling interval [s]."""
        return float((self.t_s[-1] - self.t_s[0]) / (self.t_s.size - 1))

    def reference(self) -> Reference:
        """The filtered response from the start, t = 0 at the start exactly (``clock="residual"``);
        resampled by a cubic spline at ``start_s + k dt`` (the filtered signal is smooth)."""
        n = int(np.floor((self.t_s[-1] - self.start_s) / self.dt_s)) + 1
        times = self.start_s + self.dt_s * np.arange(n)
        times = times[times <= self.t_s[-1]]
        return Reference(times - self.start_s, CubicSpline(self.t_s, self.y_m)(times), CubicSpline(self.t_s, self.z_m)(times),
                         clock="residual", source=self.source)

    def metrics_dict(self) -> dict:
        """JSON-ready metrics per axis (SI; NaN as None)."""
        return {axis: {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in m.__dict__.items()}
                for axis, m in self.metrics.items()}

    def to_dict(self) -> dict:
        """JSON-ready summary (everything but the arrays)."""
        return {"source": self.source, "samples": int(self.t_s.size), "dt_s": self.dt_s, "duration_s": float(self.t_s[-1]),
                "m_per_px": self.m_per_px, "axes": self.axes, "rest_px": list(self.rest_px), "rest_s": self.rest_s,
                "detrend": self.detrend, "lowpass_hz": self.lowpass_hz, "noise_m": {"y": self.noise_m[0], "z": self.noise_m[1]},
                "start_s": self.start_s, "start_axis": self.start_axis,
                "start_definition": "first local extremum of the dominant axis reaching half its max |x| in height and prominence",
                "metrics": self.metrics_dict(), "warnings": list(self.warnings)}


def _rms_deviation(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean((x - x.mean()) ** 2)))


@translate_fem_errors
def measure_track(track: MarkerTrack, *, m_per_px: float, axes: str = "y=x,z=-y", rest_s: float = 0.1, detrend: str = "auto",
                  lowpass_hz: float | str | None = "auto", start_s: float | None = None,
                  threshold_ratio: float = 0.05, threshold_m: float | None = None) -> MeasuredResponse:
    """Convert ``track`` to A13's displacement and measure its residual vibration.

    Args:
        track: The pixel track.
        m_per_px: Scale [m/px] (e.g. :func:`scale_from_points`).
        axes: World y and z as image axes (module docstring, step 2).
        rest_s: Length of the rest windows at the start (and end) of the record [s].
        detrend: ``"auto"``, ``"linear"`` or ``"offset"`` (step 4).
        lowpass_hz: Cutoff [Hz], ``"auto"`` or None (no filter).
        start_s: Start of the residual vibration [s]; None: found (step 6).
        threshold_ratio: Attenuation threshold, fraction of the max amplitude.
        threshold_m: Absolute attenuation threshold [m] instead (e.g. 1e-4 = 0.1 mm).

    The attenuation time follows :func:`fem.settling_time`'s rule: a record that ends
    before the vibration has stayed within the threshold for two dominant periods is
    "not settled within the record" (and says so in ``warnings``).

    Raises:
        InputError: a zero / negative / non-finite scale, bad axes or detrend, a rest
            window too short or not at rest, a cutoff at or above Nyquist, too few samples
            for the band, no residual vibration found, a start outside the record.
    """
    if not (np.isfinite(m_per_px) and m_per_px > 0):
        raise InputError(f"scale m_per_px = {m_per_px!r} must be finite and > 0 (give mm per pixel or two calibration points)")
    mapping = _parse_axes(axes)
    if detrend not in DETRENDS:
        raise InputError(f"detrend {detrend!r} must be one of {', '.join(DETRENDS)}")
    t, dt = track.t_s, track.dt_s
    n_rest = _rest_samples(t, dt, rest_s)
    world, rest_px = _world_displacement(track, mapping, m_per_px, n_rest, rest_s)
    raw, applied = _detrended(t, world, n_rest, rest_s, detrend)
    filtered, cutoff = _filtered(t, dt, raw, lowpass_hz)
    if start_s is None:
        start, start_axis = residual_start_s(t, filtered["y"], filtered["z"])
    else:
        if not (np.isfinite(start_s) and 0 <= start_s < t[-1] - 4 * dt):
            raise InputError(f"start_s = {start_s!r} s must lie in the record [0, {t[-1] - 4 * dt:g}] s")
        start, start_axis = float(start_s), "given"
    metrics = {axis: fem.residual_vibration(t, filtered[axis], start_s=start, threshold_ratio=threshold_ratio, threshold_m=threshold_m)
               for axis in ("y", "z")}
    noise = tuple(float(np.sqrt(np.mean(filtered[a][:n_rest] ** 2))) for a in ("y", "z"))
    warnings = _measure_warnings(t, metrics, noise)
    return MeasuredResponse(t, filtered["y"], filtered["z"], raw["y"], raw["z"], float(start), start_axis, metrics,
                            float(m_per_px), ",".join(f"{a}={'-' if s < 0 else ''}{i}" for a, (s, i) in sorted(mapping.items())),
                            rest_px, float(rest_s), applied, None if cutoff is None else float(cutoff), noise,
                            track.source, tuple(warnings))


def _rest_samples(t: np.ndarray, dt: float, rest_s: float) -> int:
    """Samples of the rest window ``rest_s`` [s] (at least 3, less than half the record)."""
    n_rest = int(round(rest_s / dt)) if np.isfinite(rest_s) and rest_s > 0 else 0
    if n_rest < 3 or 2 * n_rest >= t.size:
        raise InputError(f"rest_s = {rest_s!r} s holds {n_rest} samples of {dt:g} s; give a rest window of at least 3 samples "
                         f"and less than half the record ({t[-1]:g} s)")
    return n_rest


def _world_displacement(track: MarkerTrack, mapping: dict, m_per_px: float, n_rest: int, rest_s: float) -> tuple[dict, tuple]:
    """``({"y", "z"}: position [m], rest position [px])`` of the track, checked to move and to start at rest."""
    pixels = {"x": np.asarray(track.x_px, float), "y": np.asarray(track.y_px, float)}
    rest_px = (float(pixels["x"][:n_rest].mean()), float(pixels["y"][:n_rest].mean()))
    world = {axis: sign * m_per_px * pixels[image] for axis, (sign, image) in mapping.items()}
    swing = max(float(np.ptp(world["y"])), float(np.ptp(world["z"])))
    if swing == 0.0:
        raise InputError(f"track {track.source!r} never moves: no vibration to measure")
    for axis, x in world.items():
        if _rms_deviation(x[:n_rest]) > REST_FRACTION * swing:
            raise InputError(f"the first {rest_s:g} s of the track are not at rest ({axis} moves by more than "
                             f"{REST_FRACTION:.0%} of the swing): give a shorter rest_s, before the excitation")
    return world, rest_px


def _detrended(t: np.ndarray, world: dict, n_rest: int, rest_s: float, detrend: str) -> tuple[dict, str]:
    """``(displacement [m] per axis, the detrend applied)``: the rest offset removed, and the
    line through both rest windows when the record ends at rest (step 4)."""
    swing = max(float(np.ptp(world["y"])), float(np.ptp(world["z"])))
    ends_at_rest = all(_rms_deviation(x[-n_rest:]) <= 2 * _rms_deviation(x[:n_rest]) + END_REST_FRACTION * swing
                       for x in world.values())
    if detrend == "linear" and not ends_at_rest:
        raise InputError(f"detrend=linear needs the last {rest_s:g} s at rest too, and the record still vibrates there; "
                         "record longer or use detrend=offset")
    applied = "linear" if detrend == "linear" or (detrend == "auto" and ends_at_rest) else "offset"
    lead_t, trail_t = t[:n_rest].mean(), t[-n_rest:].mean()
    raw = {}
    for axis, x in world.items():
        lead = x[:n_rest].mean()
        if applied == "linear":
            slope = (x[-n_rest:].mean() - lead) / (trail_t - lead_t)
            raw[axis] = x - (lead + slope * (t - lead_t))
        else:
            raw[axis] = x - lead
    return raw, applied


def _filtered(t: np.ndarray, dt: float, raw: dict, lowpass_hz) -> tuple[dict, float | None]:
    """``(low-passed displacement per axis, the cutoff [Hz] or None)`` (``"auto"``: from the dominant frequency)."""
    cutoff = lowpass_hz
    if isinstance(cutoff, str):
        if cutoff != "auto":
            raise InputError(f"lowpass_hz {lowpass_hz!r} must be a number [Hz], 'auto' or None")
        dominant = max(raw, key=lambda a: float(np.max(np.abs(raw[a]))))
        f_dom = fem.residual_vibration(t, raw[dominant]).dominant_frequency_hz
        cutoff = min(AUTO_CUTOFF_FACTOR * f_dom, 0.8 * 0.5 / dt)
    if cutoff is None:
        return dict(raw), None
    return {axis: lowpass(x, dt_s=dt, cutoff_hz=float(cutoff), order=4) for axis, x in raw.items()}, cutoff


def _measure_warnings(t: np.ndarray, metrics: dict, noise: tuple) -> list[str]:
    """A noise-limited threshold, a record that ends before the vibration settled."""
    warnings = []
    for axis, noise_m in zip(("y", "z"), noise):
        m = metrics[axis]
        if m.threshold_m < 3.0 * noise_m:
            warnings.append(f"{axis}: the attenuation threshold ({m.threshold_m * 1e3:.3g} mm) is within 3 x the noise "
                            f"({noise_m * 1e3:.3g} mm RMS): its attenuation time is noise-limited")
        if not m.settled and m.max_amplitude_m > m.threshold_m:
            warnings.append(f"{axis}: not settled within the record (it ends at {t[-1]:g} s with a residual of "
                            f"{m.residual_amplitude_m * 1e3:.3g} mm against a threshold of {m.threshold_m * 1e3:.3g} mm, "
                            f"or less than {m.min_periods_after:g} periods after the last excursion): record longer")
    return warnings
