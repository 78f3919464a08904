"""The site's instrument chain: what a real wayside sensor adds to the physics'
clean signal. Off by default (``instruments.enabled``); the truth topics never pass through it.

Two instrument classes, one for each measured quantity, with defaults from a cited class:

* **force** (crib shear circuits, rail-seat load cells): full strain-gauge bridges read by a
  24-bit simultaneous-sampling bridge module of the NI 9237 class (one delta-sigma ADC per
  channel, data rates 2-50 kS/s, a digital filter alias-free below 0.45 of the data rate:
  NI 9237 Operating Instructions and Specifications, "Alias-Free Bandwidth");
* **acceleration** (the rail accelerometers): IEPE piezoelectric accelerometers read by a
  24-bit IEPE module of the NI 9234 class (same filter; AC coupled, so no DC offset).

Displacements and velocities have no instrument in this model and stay clean.

Each channel: measured = Q(LPF(clip(g x + b)) + n), g and b a gauge's calibration gain and
offset (drawn once from the seeded scatter), clip the input range, LPF the anti-aliasing
filter applied to the signal sampled ``oversample`` times faster than the acquisition rate
and then decimated, n white plus 1/f noise at the acquisition rate, Q the ADC's quantiser
(``wayside/instrument.py`` does it, streaming).
"""

from __future__ import annotations

from dataclasses import dataclass

from .schema import param

__all__ = ["BridgeChannel", "AccelerometerChannel", "InstrumentParams"]


@dataclass(frozen=True)
class BridgeChannel:
    full_scale_n: float = param(
        600e3, gt=0, unit="N", doc="input range +-full scale: a load beyond it clips",
        source="assumption: 1.5x the FRA's 400 kN condemning level, so that every alarm level "
        "is inside the range (wayside-detector notes)")
    adc_bits: int = param(24, ge=8, le=32, unit="-", doc="ADC resolution over +-full scale",
                          source="assumption: the NI 9237 class, a 24-bit delta-sigma ADC "
                          "a channel")
    noise_rms_n: float = param(
        300.0, ge=0, unit="N", doc="white noise RMS over the acquisition band",
        source="assumption: 5e-4 of full scale, a strain-gauge bridge's noise at 10 kS/s on a "
        "24-bit bridge module (NI 9237 class), dominated by the gauges and cabling")
    flicker_corner_hz: float = param(
        10.0, ge=0, unit="Hz", doc="1/f noise corner: below it 1/f noise exceeds the white "
        "(its spectral density equals the white's at the corner); 0: none",
        source="assumption: a bridge amplifier's 1/f corner is typically 1-10 Hz")
    gain_scatter: float = param(
        0.01, ge=0, le=0.5, unit="-", doc="standard deviation of a gauge's calibration gain "
        "error (fraction)", source="assumption: +-1 % gauge-factor tolerance of foil strain "
        "gauges; a static calibration (AAR S-6101, wayside-detector notes) leaves about this")
    offset_scatter_n: float = param(
        500.0, ge=0, unit="N", doc="standard deviation of a gauge's zero offset",
        source="assumption: bridge zero drift between calibrations, 1e-3 of full scale")

    def chain(self) -> tuple:
        return (self.full_scale_n, self.adc_bits, self.noise_rms_n, self.flicker_corner_hz,
                self.gain_scatter, self.offset_scatter_n)


@dataclass(frozen=True)
class AccelerometerChannel:
    full_scale_m_s2: float = param(
        4903.325, gt=0, unit="m/s^2", doc="input range +-full scale (500 g): beyond it clips",
        source="assumption: a +-500 g IEPE accelerometer, a usual range for rail-mounted "
        "shock and vibration sensors")
    adc_bits: int = param(24, ge=8, le=32, unit="-", doc="ADC resolution over +-full scale",
                          source="assumption: the NI 9234 class, a 24-bit delta-sigma ADC "
                          "a channel")
    noise_rms_m_s2: float = param(
        0.5, ge=0, unit="m/s^2", doc="white noise RMS over the acquisition band",
        source="assumption: broadband resolution of a 10 mV/g IEPE accelerometer, about "
        "0.05 g RMS")
    flicker_corner_hz: float = param(
        1.0, ge=0, unit="Hz", doc="1/f noise corner (see force); 0: none",
        source="assumption: IEPE electronics, 1/f below about 1 Hz")
    gain_scatter: float = param(
        0.02, ge=0, le=0.5, unit="-", doc="standard deviation of a sensor's sensitivity error",
        source="assumption: calibrated sensitivity within a few % (IEPE datasheets give +-5 % "
        "uncalibrated)")
    offset_scatter_m_s2: float = param(
        0.0, ge=0, unit="m/s^2", doc="standard deviation of a zero offset",
        source="assumption: IEPE sensors are AC coupled, no DC offset")

    def chain(self) -> tuple:
        return (self.full_scale_m_s2, self.adc_bits, self.noise_rms_m_s2,
                self.flicker_corner_hz, self.gain_scatter, self.offset_scatter_m_s2)


@dataclass(frozen=True)
class InstrumentParams:
    enabled: bool = param(False, doc="pass the wayside sensors' force and acceleration "
                          "channels through the instrument chain (the truth stays clean)",
                          source="assumption: off, the model's own signals unless asked")
    seed: int = param(0, ge=0, unit="-", doc="seed of the calibration draws and the noise "
                      "(each channel its own stream, from the seed and its name)",
                      source="assumption: any; a campaign sweeps it")
    alias_free_fraction: float = param(
        0.45, gt=0, lt=0.5, unit="-", doc="anti-aliasing filter's pass band edge, a fraction "
        "of the acquisition rate",
        source="assumption: the NI 9237 / 9234 class, alias-free to 0.45 fs")
    stopband_fraction: float = param(
        0.55, gt=0.5, le=1.0, unit="-", doc="the filter's stop band edge (fraction of the "
        "acquisition rate); what lies above it is attenuated by >= 60 dB",
        source="assumption: the NI 9237 / 9234 class, stop band from 0.55 fs; 60 dB (the "
        "modules give about 100 dB)")
    oversample: int = param(
        4, ge=2, le=32, unit="-", doc="simulation samples an acquisition sample that the "
        "anti-aliasing filter sees (at least; the nearest divisor of the steps an output)",
        source="assumption, measured on wayside_wheel_flat, noise off: the flat's detected "
        "peak 307.5 kN at 6x (the default's divisor of 18 steps), within 0.15 % of 3x, 9x "
        "and every step; "
        "2x reads 0.7 % lower (content above 1.55 fs folds into the band)")
    force: BridgeChannel = param(default_factory=BridgeChannel, doc="strain-gauge channels")
    acceleration: AccelerometerChannel = param(default_factory=AccelerometerChannel,
                                               doc="accelerometer channels")
