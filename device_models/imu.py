"""IMU: L3GD20 gyro and LSM303C accelerometer + magnetometer, raw i16 in the body frame.

Body frame x forward, y left, z up; the IMU sits at the centre of mass (the wheel-axis
midpoint) with its axes aligned to the body.

- Gyro (L3GD20, ±250 °/s, 8.75 m°/s per digit): ``ω·(1 + scale_error) + bias + noise``,
  white noise of density ``n`` (°/s/√Hz) sampled at the control rate, so
  ``σ = n·√(f_s/2)``; the same zero-rate bias on every axis.
- Accelerometer (LSM303C, ±2 g, 0.061 mg per digit): the specific force, body-frame
  acceleration of the centre of mass (``a_y = v̇_y + ω v_x``, the centripetal term)
  minus gravity, so a robot at rest reads +1 g on z.
- Magnetometer (LSM303C, 0.58 mgauss = 0.058 µT per digit): the constant geomagnetic
  field of the world frame rotated into the body frame, plus white noise.

All outputs round to the nearest digit and saturate at the i16 register range.
Channels whose true value is constant in the plane (gyro x/y, accel z, mag z) come
pre-rounded from the noise block; the others add the true signal each step.
"""

from __future__ import annotations

import math
from math import floor

from device_models.frames import ACCEL_G_PER_DIGIT, GYRO_DPS_PER_DIGIT, I16_MAX, I16_MIN, MAG_UT_PER_DIGIT
from device_models.params import NoiseParams

G0 = 9.80665  # m/s² per g
NOISE_COLUMNS = 9  # gyro xyz, accel xyz, mag xyz: one standard normal each per sample


class Imu:
    """Converts the true planar body motion into the nine raw registers."""

    __slots__ = ("_gyro_gain", "_acc_gain", "_mag_x", "_mag_y", "float_channels", "int_channels")

    def __init__(self, noise: NoiseParams, earth_field_t: tuple[float, float, float], sample_rate_hz: float) -> None:
        self._gyro_gain = math.degrees(1.0) * (1.0 + noise.gyro_scale_error) / GYRO_DPS_PER_DIGIT  # digit per rad/s
        self._acc_gain = 1.0 / (G0 * ACCEL_G_PER_DIGIT)  # digit per m/s²
        bias = math.degrees(noise.gyro_bias_rad_s) / GYRO_DPS_PER_DIGIT
        g_sig = math.degrees(noise.gyro_noise_rad_s_per_rthz) * math.sqrt(sample_rate_hz / 2.0) / GYRO_DPS_PER_DIGIT
        a_sig = noise.accel_noise_m_s2 / G0 / ACCEL_G_PER_DIGIT
        m_sig = noise.mag_noise_t * 1e6 / MAG_UT_PER_DIGIT
        bx, by, bz = (b * 1e6 / MAG_UT_PER_DIGIT for b in earth_field_t)
        self._mag_x, self._mag_y = bx, by
        # (noise column, base, σ): gyro z, accel x, accel y, mag x, mag y carry a signal
        self.float_channels = [(2, bias, g_sig), (3, 0.0, a_sig), (4, 0.0, a_sig), (6, 0.0, m_sig), (7, 0.0, m_sig)]
        # (noise column, base, σ, lo, hi): gyro x, gyro y, accel z (+1 g), mag z are constant + noise
        self.int_channels = [(0, bias, g_sig, I16_MIN, I16_MAX), (1, bias, g_sig, I16_MIN, I16_MAX),
                             (5, 1.0 / ACCEL_G_PER_DIGIT, a_sig, I16_MIN, I16_MAX), (8, bz, m_sig, I16_MIN, I16_MAX)]

    # the constants, read-only (the fused World reads them once)
    @property
    def gyro_gain(self) -> float:
        """Gyro z digits per rad/s of yaw rate (with the scale error)."""
        return self._gyro_gain

    @property
    def accel_gain(self) -> float:
        """Accelerometer digits per m/s²."""
        return self._acc_gain

    @property
    def mag_field_xy(self) -> tuple[float, float]:
        """The geomagnetic field's x and y in the world frame, magnetometer digits."""
        return self._mag_x, self._mag_y

    def sample(self, omega: float, accel_x: float, accel_y: float, cos_th: float, sin_th: float,
               fpre: list, fk: int, ipre: list, ik: int, gyro: list, accel: list, mag: list) -> None:
        """Fill the raw lists from the yaw rate (rad/s), body accelerations (m/s²) and heading (cos, sin).

        ``fpre[fk:fk+5]`` / ``ipre[ik:ik+4]`` are this step's noisy bases of ``float_channels`` / ``int_channels``.
        """
        gyro[0], gyro[1], accel[2], mag[2] = ipre[ik], ipre[ik + 1], ipre[ik + 2], ipre[ik + 3]
        v = self._gyro_gain * omega + fpre[fk]
        gyro[2] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        g = self._acc_gain
        v = g * accel_x + fpre[fk + 1]
        accel[0] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        v = g * accel_y + fpre[fk + 2]
        accel[1] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        bx, by = self._mag_x, self._mag_y  # world field → body: rotate by −θ
        v = bx * cos_th + by * sin_th + fpre[fk + 3]
        mag[0] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        v = by * cos_th - bx * sin_th + fpre[fk + 4]
        mag[1] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
