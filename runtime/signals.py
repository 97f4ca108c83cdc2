"""Signal conditioning of raw force and position samples (thesis §7.1).

From raw samples at the sensor rate ``fs`` (the graph's ``sensor.rate_hz``):

* the constraint and velocity models see force and position low-passed by a
  second-order Butterworth filter at ``fs / 8`` (125 Hz at 1 kHz) and decimated
  4:1 (250 Hz), which keeps the measurement noise white;
* velocity is the difference of decimated low-passed positions ``VELOCITY_SPAN``
  samples apart (32 ms at 250 Hz) over their time difference: consecutive ones
  would leave a 10 mm/s motion within three noise sigmas of rest with the
  bundled sensors, and friction compensation (eq. 8.29) needs the direction;
* the high-frequency signal is ``y_h = log |y_d|`` of the raw force difference
  ``y_d(n) = f(n) - f(n-1)`` per channel, averaged over blocks of 8 and taken
  at the same 250 Hz (every 4th raw sample, the block ending there).

:class:`Conditioner` processes a stream in chunks of any size (a single sample
included) and gives the same output whatever the chunking.  The noise levels of
the conditioned signals follow exactly from the filter
(:meth:`Conditioner.noise`): the observer's likelihoods use them.
"""

from __future__ import annotations

import math
import sys
from collections import deque
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from featuregraph.geometry.errors import ParameterValueError

__all__ = ["Conditioner", "ConditionedSamples", "DECIMATION", "CORNER_FRACTION",
           "HF_BLOCK", "LOG_FLOOR", "VELOCITY_SPAN", "SMALL_BLOCK", "SCIPY_BLOCK",
           "sosfilt_rows", "LOWPASS_SOS", "LOWPASS_ZI"]

#: Decimation of the constraint/velocity signals (4:1, §7.1).
DECIMATION = 4
#: Low-pass corner as a fraction of the raw rate (125 Hz at 1 kHz).
CORNER_FRACTION = 1.0 / 8.0
#: Decimated samples spanned by one velocity estimate.
VELOCITY_SPAN = 8
#: Raw samples averaged per high-frequency value.
HF_BLOCK = 8
#: ``|y_d|`` below this many force sigmas is clipped before the log (an exactly
#: repeated sample would give minus infinity).
LOG_FLOOR = 1e-3


#: The low-pass filter, ``scipy.signal.butter(2, CORNER_FRACTION * fs, fs=fs,
#: output="sos")``: the same for every rate ``fs`` (the corner is a fixed
#: fraction of it), written out so that an observer imports no scipy.signal
#: (350 ms); a test holds them to scipy's.
LOWPASS_SOS = np.array([[0.09763107293781749, 0.19526214587563498, 0.09763107293781749,
                         1.0, -0.9428090415820632, 0.3333333333333332]])
#: ``scipy.signal.sosfilt_zi(LOWPASS_SOS)``: the state of the filter at rest at 1.
LOWPASS_ZI = np.array([[0.9023689270621826, -0.23570226039551573]])

#: Blocks up to this many raw samples are filtered by :func:`sosfilt_rows` (scipy's
#: per-call overhead is ~0.15 ms; a streaming caller feeds one sample at a time).
SMALL_BLOCK = 32
#: Blocks below this many raw samples are filtered by :func:`sosfilt_rows` too
#: unless scipy.signal is already loaded: its import (0.55 s) costs more than
#: the Python loop's ~0.1 us a sample and channel (20 ms for such a block of
#: positions and forces) does on all but the longest files.
SCIPY_BLOCK = 65536


def sosfilt_rows(sos, X, zi):
    """``scipy.signal.sosfilt(sos, X, axis=0, zi=zi)`` for a few rows, in Python
    floats: the direct-form-II-transposed recursion of scipy's own loop, the same
    operations in the same order, so the same numbers, without scipy's per-call
    checks and reshapes.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy import signal
    >>> sos = signal.butter(2, 0.125, output="sos")
    >>> X = np.random.default_rng(0).standard_normal((5, 3))
    >>> zi = np.zeros((1, 2, 3))
    >>> y, z = sosfilt_rows(sos, X, zi)
    >>> y2, z2 = signal.sosfilt(sos, X, axis=0, zi=zi)
    >>> bool(np.array_equal(y, y2) and np.array_equal(z, z2))
    True
    """
    sections = [(b0, b1, b2, a1, a2) for b0, b1, b2, _, a1, a2 in np.asarray(sos).tolist()]
    X = np.asarray(X, float)
    columns = X.reshape(len(X), -1).T.tolist()
    state = np.asarray(zi, float).tolist()          # (sections, 2, channels)
    # channel by channel and section by section: each sample's operations are
    # those of scipy's loop, in its order (a section's state is its own)
    for j, col in enumerate(columns):
        for (b0, b1, b2, a1, a2), (zs0, zs1) in zip(sections, state):
            z0, z1 = zs0[j], zs1[j]
            for i, x in enumerate(col):
                y = b0 * x + z0
                z0 = b1 * x - a1 * y + z1
                z1 = b2 * x - a2 * y
                col[i] = y
            zs0[j], zs1[j] = z0, z1
    out = np.array(columns, float).T if columns else np.empty((len(X), 0))
    return out.reshape(X.shape), np.array(state, float)


@lru_cache(maxsize=None)
def _noise_gains():
    """The low-pass filter's noise gain and that of the difference of its
    outputs ``VELOCITY_SPAN`` decimated samples apart, from its impulse
    response: constants of the filter, computed once."""
    h = sosfilt_rows(LOWPASS_SOS, np.r_[1.0, np.zeros(4095)][:, None], np.zeros((1, 2, 1)))[0][:, 0]
    g = math.sqrt(float(np.sum(h * h)))
    lag = DECIMATION * VELOCITY_SPAN
    hd = h - np.r_[np.zeros(lag), h[:-lag]]
    return g, math.sqrt(float(np.sum(hd * hd)))


def _sosfilt_block(sos, X, zi):
    """scipy's C loop for a long block (a file's; a stream's samples come one
    by one through :func:`sosfilt_rows`)."""
    from scipy import signal
    return signal.sosfilt(sos, X, axis=0, zi=zi)


def _rows_mean(rows, channels):
    """One block's mean per channel over its non-NaN values (``rows``: lists),
    in Python floats in ``numpy.nanmean``'s order; all NaN where no value of
    the block is finite."""
    out = [math.nan] * channels
    if any(math.isfinite(v) for row in rows for v in row):
        for c in range(channels):
            total, count = 0.0, 0
            for row in rows:
                v = row[c]
                if v == v:
                    total += v
                    count += 1
            out[c] = total / count if count else math.nan
    return out


def _block_means(logs, ends):
    """Per end index ``e``, the mean over channels' non-NaN values of the rows
    ``logs[e - HF_BLOCK:e]`` (fewer at the start; NaN where a block has no
    finite value): ``numpy.nanmean``'s sums in its order, so its bits, in
    Python floats for a few blocks (a stream's) and in arrays for many."""
    if len(ends) <= 8:
        return np.array([_rows_mean(logs[max(0, e - HF_BLOCK):e].tolist(), logs.shape[1])
                         for e in ends.tolist()], float).reshape(len(ends), logs.shape[1])
    rows = ends[:, None] + np.arange(-HF_BLOCK, 0)[None, :]
    blocks = logs[np.maximum(rows, 0)]                  # (blocks, HF_BLOCK, channels)
    nan = np.isnan(blocks) | (rows < 0)[:, :, None]
    values = np.where(nan, 0.0, blocks)
    total = values[:, 0].copy()
    for i in range(1, HF_BLOCK):                        # row by row, as nanmean sums
        total += values[:, i]
    count = HF_BLOCK - nan.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = total / count
    out[~(np.isfinite(blocks) & ~nan).any(axis=(1, 2))] = np.nan     # no finite value
    return out


@dataclass
class ConditionedSamples:
    """Conditioned samples at the decimated rate.

    Attributes
    ----------
    t : (n,) array
        Time of each (the raw sample that completed it).
    position, force, velocity : (n, d) arrays
        Low-passed position and force, and velocity (NaN until a full span of
        samples has been seen).
    hf : (n, d) array
        The block-averaged log-energy per force channel.
    index : (n,) int array
        Raw sample index.

    Examples
    --------
    >>> import numpy as np
    >>> out = Conditioner(1000.0, 2, 0.02).process(np.arange(100) / 1000.0, np.zeros((100, 2)),
    ...                                            np.zeros((100, 2)))
    >>> out.t.shape, out.velocity.shape, out.hf.shape
    ((25,), (25, 2), (25, 2))
    """

    t: np.ndarray
    position: np.ndarray
    force: np.ndarray
    velocity: np.ndarray
    hf: np.ndarray
    index: np.ndarray

    def __len__(self):
        return len(self.t)


class Conditioner:
    """Streaming conditioner of raw ``(t, position, force)`` samples.

    Parameters
    ----------
    rate_hz : float
        Raw sensor rate.
    dims : int
        Position (= force) components.
    force_sigma : float
        The sensor's force noise (for the log floor).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(1000) / 1000.0
    >>> cond = Conditioner(1000.0, 2, 0.02)
    >>> out = cond.process(t, np.tile([0.0, 0.01], (1000, 1)), 0.02 * rng.standard_normal((1000, 2)))
    >>> cond.output_rate_hz, out.position.shape          # filtered and decimated 4:1
    (250.0, (250, 2))
    """

    def __init__(self, rate_hz, dims, force_sigma):
        rate_hz = float(rate_hz)
        if not rate_hz > 0:
            raise ParameterValueError("Conditioner: rate_hz must be positive")
        self.rate_hz = rate_hz
        self.dims = int(dims)
        self.force_sigma = float(force_sigma)
        self.sos = LOWPASS_SOS
        self._sections = [(b0, b1, b2, a1, a2) for b0, b1, b2, _, a1, a2 in
                          LOWPASS_SOS.tolist()]
        # the filters' states as nested lists (sections, 2, channels): a stream's
        # samples, one per call, are filtered in floats (process_one)
        self._zi_x = self._zi_f = None
        self._count = 0                         # raw samples seen
        #: the time of the last raw sample seen (None before the first)
        self.last_t = None
        self._last_f = None                     # previous raw force (for y_d): a list
        self._logs = deque(maxlen=HF_BLOCK - 1)  # the last HF_BLOCK - 1 log rows (lists)
        self._recent = deque(maxlen=VELOCITY_SPAN)  # last decimated (t, position)

    @property
    def samples_seen(self) -> int:
        """Raw samples processed so far."""
        return self._count

    @property
    def output_rate_hz(self) -> float:
        return self.rate_hz / DECIMATION

    def process(self, t, position, force) -> ConditionedSamples:
        """Feed raw samples (arrays of n rows, or one row); returns the decimated
        samples they complete (possibly none)."""
        t = np.atleast_1d(np.asarray(t, float))
        X = np.atleast_2d(np.asarray(position, float))
        Fr = np.atleast_2d(np.asarray(force, float))
        n = len(t)
        if not n:
            d = self.dims
            return ConditionedSamples(t, np.empty((0, d)), np.empty((0, d)),
                                      np.empty((0, d)), np.empty((0, d)),
                                      np.empty(0, dtype=np.int64))
        self.last_t = float(t[-1])
        if self._zi_x is None:
            self._start(X[0].tolist(), Fr[0].tolist())
        filt = sosfilt_rows if n <= SMALL_BLOCK or (
            n < SCIPY_BLOCK and "scipy.signal" not in sys.modules) else _sosfilt_block
        Xl, zx = filt(self.sos, X, np.array(self._zi_x, float))
        Fl, zf = filt(self.sos, Fr, np.array(self._zi_f, float))
        self._zi_x, self._zi_f = np.asarray(zx).tolist(), np.asarray(zf).tolist()
        # high frequency: log |f(n) - f(n-1)|, the first sample's difference is 0
        prev = np.vstack([np.asarray(self._last_f, float)[None, :], Fr[:-1]])
        yd = np.abs(Fr - prev)
        if self._count == 0:
            yd[0] = np.nan                      # no difference for the very first sample
        logs = self._log_energy(yd)
        self._last_f = Fr[-1].tolist()
        all_logs = np.vstack([np.array(list(self._logs), float).reshape(-1, self.dims), logs])
        idx = self._count + np.arange(n)
        # decimated outputs at raw indices 3, 7, 11, ... (the last of each group)
        sel = np.nonzero((idx + 1) % DECIMATION == 0)[0]
        base = len(self._logs)
        hf = _block_means(all_logs, base + sel + 1)
        self._logs.clear()
        self._logs.extend(all_logs[-(HF_BLOCK - 1):].tolist())
        self._count += n
        pos = Xl[sel]
        ts = t[sel]
        vel = np.empty_like(pos)
        for k in range(len(sel)):
            vel[k] = self._velocity(ts[k], pos[k])
        return ConditionedSamples(ts, pos, Fl[sel], vel, hf, idx[sel])

    def _velocity(self, t, pos):
        """The velocity at the decimated sample ``(t, pos)`` (NaN until a full
        span of samples, 0 where no time passed), which it then joins."""
        if len(self._recent) < VELOCITY_SPAN:
            vel = np.nan                        # not yet a full span: no velocity
        else:
            t0, x0 = self._recent[0]
            dt = t - t0
            vel = (pos - x0) / dt if dt > 0 else 0.0
        self._recent.append((t, pos))
        return vel

    def _start(self, x, f):
        """The filters' states at rest at the first sample (``x``, ``f``: lists)."""
        zi = LOWPASS_ZI.tolist()                # steady state at the start
        self._zi_x = [[[z * v for v in x] for z in sec] for sec in zi]
        self._zi_f = [[[z * v for v in f] for z in sec] for sec in zi]
        self._last_f = list(f)

    def _log_energy(self, yd):
        """``log max(|y_d|, floor)`` of an array of force differences (numpy's
        log, whatever the block: the same bits for a sample fed alone)."""
        with np.errstate(invalid="ignore"):
            return np.log(np.maximum(yd, LOG_FLOOR * self.force_sigma))

    def _filter_one(self, state, x):
        """One sample ``x`` (a list) through the low-pass filter whose state is
        ``state`` (changed in place): :func:`sosfilt_rows`' operations."""
        out = list(x)
        for (b0, b1, b2, a1, a2), (zs0, zs1) in zip(self._sections, state):
            for j, v in enumerate(out):
                y = b0 * v + zs0[j]
                zs0[j] = b1 * v - a1 * y + zs1[j]
                zs1[j] = b2 * v - a2 * y
                out[j] = y
        return out

    def process_one(self, t, x, f):
        """Feed one raw sample (``t`` a float, ``x`` and ``f`` lists of ``dims``
        floats, already checked); returns the conditioned sample it completes,
        ``(position, force, velocity, hf)`` arrays, or None.  The same numbers
        as :meth:`process` gives for the sample in any block.

        Examples
        --------
        >>> import numpy as np
        >>> a, b = Conditioner(1000.0, 2, 0.02), Conditioner(1000.0, 2, 0.02)
        >>> rng = np.random.default_rng(1)
        >>> X, F = rng.standard_normal((40, 2)), rng.standard_normal((40, 2))
        >>> block = a.process(np.arange(40) / 1000.0, X, F)
        >>> ones = [b.process_one(k / 1000.0, X[k].tolist(), F[k].tolist()) for k in range(40)]
        >>> ones = [o for o in ones if o is not None]
        >>> bool(np.array_equal(np.array([o[1] for o in ones]), block.force))
        True
        """
        if self._zi_x is None:
            self._start(x, f)
        self.last_t = t
        xl = self._filter_one(self._zi_x, x)
        fl = self._filter_one(self._zi_f, f)
        if self._count == 0:
            yd = [math.nan] * self.dims         # no difference for the very first sample
        else:
            yd = [abs(a - b) for a, b in zip(f, self._last_f)]
        self._last_f = list(f)
        rows = list(self._logs)
        rows.append(self._log_energy(np.array(yd)).tolist())
        self._logs.append(rows[-1])
        self._count += 1
        if self._count % DECIMATION:
            return None
        hf = _rows_mean(rows, self.dims)
        pos = np.array(xl)
        vel = np.broadcast_to(self._velocity(t, pos), (self.dims,)).astype(float)
        return pos, np.array(fl), vel, np.array(hf)

    def noise(self, position_sigma, force_sigma):
        """Standard deviations of the conditioned signals for white raw noise.

        Returns
        -------
        dict
            ``position`` and ``force`` (low-passed) and ``velocity`` (the
            difference of low-passed positions ``VELOCITY_SPAN`` decimated samples
            apart over their time), from the filter's impulse response.
        """
        g, gd = _noise_gains()
        gv = gd * self.output_rate_hz / VELOCITY_SPAN
        return {"position": position_sigma * g, "force": force_sigma * g,
                "velocity": position_sigma * gv}
