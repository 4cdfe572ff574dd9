"""ESIM-style event simulator with optional v2e sensor effects. Streaming and stateful.

Each pixel keeps a reference log intensity ``ref``. Between two samples the log intensity is taken
as linear in time; every crossing of the lattice ``ref +- k*C`` gives one event, stamped where the
linear segment crosses that level (ESIM). Options:

* ``sigma``: per-pixel threshold mismatch, drawn once (std, in log units);
* ``jitter``: per-event threshold noise (relative std, clipped at 4 sigma), drawn afresh for every
  crossing;
* ``refractory_us``: an event within this time of the pixel's last event is dropped, but the
  reference still advances (so the pixel does not fire a burst afterwards);
* ``lowpass_hz``: v2e's intensity-dependent first-order photoreceptor filter (the cutoff scales
  with the pixel's linear intensity, so dark pixels lag);
* ``leak_rate_hz``: the reference leaks down by ``rate * C`` per second, giving ON leak events;
* ``shot_noise_hz``: Poisson noise events per pixel, random polarity, not touching the reference.

Random draws come from a counter-based hash of (seed, pixel, update, crossing), so results do not
depend on the number of threads or on how a sequence is split into calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numba
import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream


@dataclass(frozen=True)
class SimulatorConfig:
    pos_threshold: float = 0.2
    neg_threshold: float = 0.2
    sigma: float = 0.0
    jitter: float = 0.0
    refractory_us: int = 0
    log_eps: float = 1e-3
    lowpass_hz: float = 0.0
    leak_rate_hz: float = 0.0
    shot_noise_hz: float = 0.0
    min_threshold: float = 0.01

    def validate(self) -> "SimulatorConfig":
        # "not (x > 0)" rather than "x <= 0": NaN fails every comparison and must be refused too.
        for name in ("pos_threshold", "neg_threshold", "log_eps", "min_threshold"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise EventDCError(f"{name} must be a finite number > 0, got {getattr(self, name)}")
        for name in ("sigma", "jitter", "refractory_us", "lowpass_hz", "leak_rate_hz", "shot_noise_hz"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise EventDCError(f"{name} must be a finite number >= 0, got {getattr(self, name)}")
        return self


# Documented in docs/events.md. "clean" is a good modern sensor, "noisy" a DAVIS346 at dusk.
PRESETS: dict[str, SimulatorConfig] = {
    "ideal": SimulatorConfig(),
    "clean": SimulatorConfig(sigma=0.03, refractory_us=100),
    "noisy": SimulatorConfig(sigma=0.05, jitter=0.05, refractory_us=500, lowpass_hz=300.0,
                             leak_rate_hz=0.1, shot_noise_hz=1.0),
}


def simulator_config(preset: str | None = "ideal", **overrides) -> SimulatorConfig:
    """A preset with some fields replaced (``None`` overrides are ignored)."""
    if preset is not None and preset not in PRESETS:
        raise EventDCError(f"unknown simulator preset {preset!r} (choose from {', '.join(PRESETS)})")
    base = PRESETS[preset or "ideal"]
    return replace(base, **{k: v for k, v in overrides.items() if v is not None}).validate()


# -- random numbers: splitmix64 of a counter ---------------------------------------------------
@numba.njit(cache=True, inline="always")
def _hash_uniform(seed, a, b, c):
    z = (seed * np.uint64(0x9E3779B97F4A7C15) + np.uint64(a) * np.uint64(0xBF58476D1CE4E5B9)
         + np.uint64(b) * np.uint64(0x94D049BB133111EB) + np.uint64(c) * np.uint64(0x2545F4914F6CDD1D))
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (np.float64(z >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True, inline="always")
def _hash_normal(seed, a, b, c):
    u1 = _hash_uniform(seed, a, b, 2 * c)
    u2 = _hash_uniform(seed, a, b, 2 * c + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


# -- the per-pixel rule, shared by the counting and the writing pass ----------------------------
@numba.njit(cache=True, inline="always")
def _may_cross(d, c_pos, c_neg, jitter, min_c):
    # Cheap test that skips the crossing loop for the (vast) majority of quiet pixels.
    # Jitter draws are clipped to +-4 sigma, so this bound is exact.
    if jitter > 0:
        scale = max(0.0, 1.0 - 4.0 * jitter)
        return d >= max(min_c, c_pos * scale) or d <= -max(min_c, c_neg * scale)
    return d >= c_pos or d <= -c_neg


@numba.njit(cache=True, inline="always")
def _pixel(i, l_prev, l_new, ref, cp, cn, last_t, t_prev, dt, refractory, jitter, min_c,
           seed, step, write, out_x, out_y, out_t, out_p, k, width):
    n = 0
    crossing = 0
    r = ref[i]
    lt = last_t[i]
    slope = l_new - l_prev
    while True:
        c_pos, c_neg = cp[i], cn[i]
        if jitter > 0:
            g = min(4.0, max(-4.0, _hash_normal(seed, i, step, crossing)))
            c_pos = max(min_c, c_pos * (1.0 + jitter * g))
            c_neg = max(min_c, c_neg * (1.0 + jitter * g))
        d = l_new - r
        if d >= c_pos:
            r += c_pos
            pol = 1
        elif d <= -c_neg:
            r -= c_neg
            pol = -1
        else:
            break
        crossing += 1
        frac = (r - l_prev) / slope if slope != 0 else 1.0
        frac = min(1.0, max(0.0, frac))
        te = t_prev + np.int64(round(frac * dt))
        if refractory > 0 and lt >= 0 and te - lt < refractory:
            continue  # dropped, yet the reference has advanced
        if write:
            out_x[k + n] = i % width
            out_y[k + n] = i // width
            out_t[k + n] = te
            out_p[k + n] = pol
        lt = te
        n += 1
    if write:
        ref[i] = r
        last_t[i] = lt
    return n


@numba.njit(cache=True, nogil=True, parallel=True)
def _count_pass(log_frame, lin_frame, l_prev, l_new, counts, ref, cp, cn, last_t, t_prev, dt,
                refractory, jitter, min_c, lowpass_hz, leak_rate, shot_hz, seed, step, width):
    # log_frame: this sample's log intensity; lin_frame: its linear intensity (read only by the
    # low-pass filter). Both flat float32, computed vectorised by the caller.
    dts = dt * 1e-6
    dummy_i = np.zeros(0, np.uint16)
    dummy_t = np.zeros(0, np.int64)
    dummy_p = np.zeros(0, np.int8)
    for i in numba.prange(log_frame.size):
        target = np.float64(log_frame[i])
        if lowpass_hz > 0:  # v2e: cutoff proportional to intensity, clipped to a plain copy
            eps = min(1.0, 2.0 * math.pi * lowpass_hz * dts * (lin_frame[i] + 0.1) / 1.1)
            target = l_prev[i] + eps * (target - l_prev[i])
        l_new[i] = target
        if leak_rate > 0:
            ref[i] -= leak_rate * dts * cp[i]
        n = 0
        if _may_cross(target - ref[i], cp[i], cn[i], jitter, min_c):
            n = _pixel(i, l_prev[i], target, ref, cp, cn, last_t, t_prev, dt, refractory, jitter,
                       min_c, seed, step, False, dummy_i, dummy_i, dummy_t, dummy_p, 0, width)
        if shot_hz > 0 and _hash_uniform(seed, i, step, 1 << 40) < shot_hz * dts:
            n += 1
        counts[i] = n


@numba.njit(cache=True, nogil=True)
def _offsets(counts):
    offsets = np.empty(counts.size + 1, np.int64)
    offsets[0] = 0
    for i in range(counts.size):
        offsets[i + 1] = offsets[i] + counts[i]
    return offsets


@numba.njit(cache=True, nogil=True, parallel=True)
def _write_pass(offsets, l_prev, l_new, ref, cp, cn, last_t, t_prev, dt, refractory, jitter, min_c,
                seed, step, width, xs, ys, ts, ps):
    for i in numba.prange(l_new.size):
        k = offsets[i]
        n = 0
        if _may_cross(l_new[i] - ref[i], cp[i], cn[i], jitter, min_c):
            n = _pixel(i, l_prev[i], l_new[i], ref, cp, cn, last_t, t_prev, dt, refractory, jitter,
                       min_c, seed, step, True, xs, ys, ts, ps, k, width)
        if k + n < offsets[i + 1]:  # the shot-noise event
            u = _hash_uniform(seed, i, step, (1 << 40) + 1)
            xs[k + n] = i % width
            ys[k + n] = i // width
            ts[k + n] = t_prev + 1 + np.int64(u * (dt - 1)) if dt > 1 else t_prev + dt
            ps[k + n] = 1 if _hash_uniform(seed, i, step, (1 << 40) + 2) < 0.5 else -1
        l_prev[i] = l_new[i]


class EventSimulator:
    """Streaming simulator: feed frames in time order; each call returns the events since the last.

    Frames are linear intensity in [0, 1] (H x W float), or log intensity with ``log_input=True``.
    The first frame only initialises the reference levels.
    """

    def __init__(self, height: int, width: int, config: SimulatorConfig | str = "ideal", seed: int = 0,
                 log_input: bool = False):
        self.height, self.width = int(height), int(width)
        self.config = (simulator_config(config) if isinstance(config, str) else config).validate()
        self.seed = np.uint64(seed)
        self.log_input = log_input
        rng = np.random.default_rng(seed)
        c = self.config
        shape = self.height * self.width
        self._cp = np.maximum(c.min_threshold, c.pos_threshold + c.sigma * rng.standard_normal(shape))
        self._cn = np.maximum(c.min_threshold, c.neg_threshold + c.sigma * rng.standard_normal(shape))
        self._ref = np.zeros(shape, np.float64)
        self._l_prev = np.zeros(shape, np.float64)
        self._last_t = np.full(shape, -1, np.int64)
        self._l_new = np.zeros(shape, np.float64)  # scratch buffers, reused every step
        self._counts = np.zeros(shape, np.int64)
        self._t_prev: int | None = None
        self._step = 0

    @property
    def time_us(self) -> int | None:
        return self._t_prev

    def _check_frame(self, frame) -> np.ndarray:
        frame = np.asarray(frame)
        if frame.shape != (self.height, self.width):
            raise EventDCError(f"frame must be {self.height}x{self.width}, got shape {frame.shape}")
        frame = np.ascontiguousarray(frame, dtype=np.float32)
        if not np.isfinite(frame).all():
            raise EventDCError("frame contains NaN or inf")
        if not self.log_input and (frame.min() < 0 or frame.max() > 1.0 + 1e-6):
            raise EventDCError(f"linear intensity must lie in [0, 1], got [{frame.min():.3g}, {frame.max():.3g}]"
                               " (pass log_input=True for log frames)")
        return frame

    def _log(self, frame: np.ndarray) -> np.ndarray:
        flat = frame.ravel()
        return flat if self.log_input else np.log(flat + np.float32(self.config.log_eps))

    def _linear(self, frame: np.ndarray) -> np.ndarray:
        if self.config.lowpass_hz <= 0:
            return np.zeros(0, np.float32)
        flat = frame.ravel()
        return np.exp(flat) - np.float32(self.config.log_eps) if self.log_input else flat

    def reset(self, frame, t_us: int) -> None:
        """Start (or restart) at ``frame``: the references are set to its log intensity."""
        log = self._log(self._check_frame(frame))
        self._ref[:] = log
        self._l_prev[:] = log
        self._last_t[:] = -1
        self._t_prev = int(t_us)

    def step(self, frame, t_us: int) -> EventStream:
        """Events in (t_prev, t_us] from the previous sample to ``frame``."""
        frame = self._check_frame(frame)
        t_us = int(t_us)
        if self._t_prev is None:
            self.reset(frame, t_us)
            return EventStream.empty(self.width, self.height)
        if t_us <= self._t_prev:
            raise EventDCError(f"frame timestamps must increase ({self._t_prev} -> {t_us} us)")
        c = self.config
        self._step += 1
        dt = t_us - self._t_prev
        step = np.uint64(self._step)
        _count_pass(self._log(frame), self._linear(frame), self._l_prev, self._l_new, self._counts,
                    self._ref, self._cp, self._cn, self._last_t, self._t_prev, dt, int(c.refractory_us),
                    float(c.jitter), float(c.min_threshold), float(c.lowpass_hz), float(c.leak_rate_hz),
                    float(c.shot_noise_hz), self.seed, step, self.width)
        offsets = _offsets(self._counts)
        total = int(offsets[-1])
        x, y = np.empty(total, np.uint16), np.empty(total, np.uint16)
        t, p = np.empty(total, np.int64), np.empty(total, np.int8)
        _write_pass(offsets, self._l_prev, self._l_new, self._ref, self._cp, self._cn, self._last_t,
                    self._t_prev, dt, int(c.refractory_us), float(c.jitter), float(c.min_threshold),
                    self.seed, step, self.width, x, y, t, p)
        self._t_prev = t_us
        order = np.argsort(t, kind="stable")
        return EventStream(x[order], y[order], t[order], p[order], self.width, self.height)

    def simulate(self, frames, timestamps_us) -> EventStream:
        """Run over a whole sequence (T x H x W frames, T timestamps) and return all events."""
        from eventdc.events.stream import concatenate

        frames = np.asarray(frames)
        timestamps_us = np.asarray(timestamps_us, dtype=np.int64)
        if frames.ndim != 3 or len(frames) != len(timestamps_us):
            raise EventDCError(f"need T x H x W frames and T timestamps, got {frames.shape} and {len(timestamps_us)}")
        out = [self.step(f, t) for f, t in zip(frames, timestamps_us)]
        return concatenate(out) if out else EventStream.empty(self.width, self.height)
