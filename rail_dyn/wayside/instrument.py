"""The wayside sensors' instrument chain, streaming (parameters and equations in
``model/instruments.py``): clean sample blocks in, measured ones out, block after block with
the filters' and noise generators' state carried, so that the result does not depend on how
a run is cut into blocks (a paced node and ``rail-dyn run`` give the same bytes).

The anti-aliasing filter needs the signal faster than it is acquired: the services record
the sensors every ``record_every`` steps (``oversample`` x the acquisition rate) and
:meth:`SiteInstruments.measure` keeps the acquisition samples (steps that are multiples of
the output interval). The filter is a linear-phase FIR (Kaiser window, flat to
``alias_free_fraction`` of the acquisition rate, >= 60 dB down from ``stopband_fraction``),
as a delta-sigma converter's digital filter is; like one it delays the signal by its group
delay (``delay_s``; 1.8 ms at the default 10 kHz): the stamps are the acquisition times.
"""

from __future__ import annotations

import math
import zlib
from typing import Optional

import numpy as np
from scipy import signal

from ..model.errors import ScenarioError
from ..model.instruments import InstrumentParams

__all__ = ["Channel", "SiteInstruments", "record_every", "flicker_bank", "site_instruments"]

#: the 1/f noise's lowest corner, Hz: a run of minutes (a 100-car train passes in a minute)
FLICKER_LOW_HZ = 0.01


def record_every(every: int, oversample: int) -> int:
    """Steps between the samples the filter sees: ``every / q`` with q the smallest divisor
    of ``every`` that is >= ``oversample`` (the outputs then are every q-th sample)."""
    if every < 2:
        raise ScenarioError(f"instruments.oversample: the outputs are every step (every = "
                            f"{every}); allowed with instruments: an output rate below 1/(2 dt), "
                            f"so that the anti-aliasing filter sees faster samples")
    if oversample > every:  # one sample a step at most: it would run at `every` x silently
        raise ScenarioError(f"instruments.oversample: got {oversample}; allowed: <= {every} "
                            f"at this output rate (the outputs are every {every} steps of dt, "
                            f"and the filter sees at most one sample a step)")
    for q in range(min(oversample, every), every + 1):
        if every % q == 0:
            return every // q
    return 1


def flicker_bank(white_rms: float, corner_hz: float, fs: float) -> list[tuple[float, float]]:
    """(a, innovation std) of first-order filters whose outputs sum to 1/f noise with the
    one-sided density S(f) = S_w f_c / f, S_w = white_rms^2 / (fs / 2): Lorentzians with
    corners two a decade from FLICKER_LOW_HZ to fs / 10, each of variance S_w f_c ln(r)
    (sum over corners f_k of 2 C / (pi f_k) / (1 + (f/f_k)^2) -> C / (f ln r), r the ratio
    of neighbouring corners)."""
    if corner_hz <= 0 or white_rms <= 0:
        return []
    r = math.sqrt(10.0)
    s_w = white_rms**2 / (fs / 2)
    var = s_w * corner_hz * math.log(r)
    out = []
    f_k = FLICKER_LOW_HZ
    while f_k <= fs / 10:
        a = math.exp(-2 * math.pi * f_k / fs)
        out.append((a, math.sqrt(var * (1 - a * a))))
        f_k *= r
    return out


class Channel:
    """One measured channel: calibration, input range, anti-aliasing, noise, ADC."""

    def __init__(self, name: str, chain: tuple, seed: int, fs: float, taps: np.ndarray):
        full_scale, bits, noise_rms, corner_hz, gain_sd, offset_sd = chain
        seq = np.random.SeedSequence([seed, zlib.crc32(name.encode())])
        cal, white, *pink = seq.spawn(2 + len(flicker_bank(noise_rms, corner_hz, fs)))
        rng = np.random.default_rng(cal)
        self.name = name
        self.gain = 1.0 + gain_sd * rng.standard_normal()
        self.offset = offset_sd * rng.standard_normal()
        self.full_scale = full_scale
        self.lsb = 2 * full_scale / 2**bits
        self.noise_rms = noise_rms
        self.taps = taps
        self._zi: Optional[np.ndarray] = None
        self._white = np.random.default_rng(white)
        self._pink = []
        for (a, sd), s in zip(flicker_bank(noise_rms, corner_hz, fs), pink):
            rng = np.random.default_rng(s)  # its first draw: the stationary start
            self._pink.append((a, sd, rng, rng.standard_normal() * sd / math.sqrt(1 - a * a)))

    def analog(self, x: np.ndarray) -> np.ndarray:
        """Calibrated, range-limited and anti-alias filtered: the fast samples ``x``."""
        y = np.clip(self.gain * x + self.offset, -self.full_scale, self.full_scale)
        if not y.size:
            return y
        if self._zi is None:  # as if the input had stood at its first value
            self._zi = signal.lfilter_zi(self.taps, 1.0) * y[0]
        y, self._zi = signal.lfilter(self.taps, 1.0, y, zi=self._zi)
        return y

    def digital(self, y: np.ndarray) -> np.ndarray:
        """Noise at the acquisition rate added, quantised to the ADC's codes."""
        n = y.size
        if not n:
            return y
        out = y + self.noise_rms * self._white.standard_normal(n)
        for i, (a, sd, rng, state) in enumerate(self._pink):
            w = sd * rng.standard_normal(n)
            p, _ = signal.lfilter([1.0], [1.0, -a], w, zi=[a * state])
            self._pink[i] = (a, sd, rng, float(p[-1]))
            out += p
        top = round(self.full_scale / self.lsb)  # 2^(bits - 1) codes each side
        return np.clip(np.round(out / self.lsb), -top, top - 1) * self.lsb


class SiteInstruments:
    """The instrument chain of every force and acceleration channel of a scenario's sensors,
    for a run whose outputs are every ``every`` steps of ``dt`` s."""

    def __init__(self, params: InstrumentParams, sensors, every: int, dt: float):
        self.params = params
        self.every = every
        self.record_every = record_every(every, params.oversample)
        q = every // self.record_every
        fs = 1.0 / (every * dt)
        fs_fast = q * fs
        width = (params.stopband_fraction - params.alias_free_fraction) * fs / (fs_fast / 2)
        n, beta = signal.kaiserord(60.0, width)
        n += 1 - n % 2  # odd: a whole-sample group delay
        cut = 0.5 * (params.alias_free_fraction + params.stopband_fraction) * fs
        self.taps = signal.firwin(n, cut, window=("kaiser", beta), fs=fs_fast)
        self.delay_s = (n - 1) / 2 / fs_fast
        self.acquisition_rate_hz = fs
        self.keys = {}
        for s in sensors:
            for quantity, spec in (("force", params.force),
                                   ("acceleration", params.acceleration)):
                if quantity == "force" and s.kind == "rail":
                    continue
                if quantity == "acceleration" and s.kind == "sleeper":
                    continue
                self.keys[f"sensor.{s.name}.{quantity}"] = spec.chain()
        self._channels: dict = {}

    def _channel(self, key: str, j: int) -> Channel:
        ch = self._channels.get((key, j))
        if ch is None:
            ch = self._channels[(key, j)] = Channel(f"{key}[{j}]", self.keys[key],
                                                    self.params.seed,
                                                    self.acquisition_rate_hz, self.taps)
        return ch

    def measure(self, block: dict) -> dict:
        """A block of fast samples (``step``, every ``record_every`` steps, and any other
        arrays with a leading sample axis) -> the acquisition samples (steps multiple of
        ``every``), the force and acceleration channels measured, the rest as they were.
        Blocks must follow each other without a gap."""
        if not block:
            return block
        steps = np.asarray(block["step"], dtype=np.int64)
        fast = steps % self.record_every == 0  # (a run's off-grid last sample is dropped)
        keep = (steps % self.every == 0)[fast]
        out = {}
        for k, v in block.items():
            v = np.asarray(v)[fast]
            if k not in self.keys:
                out[k] = v[keep]
                continue
            x = v.reshape(v.shape[0], int(np.prod(v.shape[1:]))).astype(float)
            chans = [self._channel(k, j) for j in range(x.shape[1])]
            cols = [ch.digital(ch.analog(x[:, j])[keep]) for j, ch in enumerate(chans)]
            out[k] = np.stack(cols, 1).reshape((int(keep.sum()),) + v.shape[1:])
        return out


def site_instruments(scenario, every: int) -> Optional[SiteInstruments]:
    """The scenario's instrument chain for outputs every ``every`` steps; None where it is
    off (``instruments.enabled``, the default) or there are no sensors."""
    if not scenario.instruments.enabled or not scenario.sensors:
        return None
    return SiteInstruments(scenario.instruments, scenario.sensors, every, scenario.dt)
