"""IMU registers from known motion: bias at rest, centripetal acceleration, gravity, field rotation."""

import math

import numpy as np
import pytest

from device_models.frames import ACCEL_G_PER_DIGIT, GYRO_DPS_PER_DIGIT, MAG_UT_PER_DIGIT
from device_models.imu import G0, NOISE_COLUMNS, Imu
from hil.model_params import noise_params
from hil.scenario import NoiseSpec

FIELD = (19.9, 0.0, -45.7)
FIELD_T = (19.9e-6, 0.0, -45.7e-6)  # T


def bases(imu: Imu, z: np.ndarray):
    """The noisy bases ``world.NoiseBlocks`` would prepare for one step from standard normals ``z``."""
    f = [b + s * z[c] for c, b, s in imu.float_channels]
    i = [int(min(hi, max(lo, math.floor(b + s * z[c] + 0.5)))) for c, b, s, lo, hi in imu.int_channels]
    return f, i


def read(imu, omega=0.0, ax=0.0, ay=0.0, theta=0.0, z=None):
    z = np.zeros(NOISE_COLUMNS) if z is None else z
    f, i = bases(imu, z)
    gyro, accel, mag = [0] * 3, [0] * 3, [0] * 3
    imu.sample(omega, ax, ay, math.cos(theta), math.sin(theta), f, 0, i, 0, gyro, accel, mag)
    return gyro, accel, mag


def test_gyro_at_rest_reads_its_bias_on_average():
    spec = NoiseSpec(gyro_bias_dps=0.5)
    imu = Imu(noise_params(spec), FIELD_T, 1000.0)
    rng = np.random.default_rng(3)
    z = [read(imu, z=rng.standard_normal(NOISE_COLUMNS))[0][2] for _ in range(4000)]
    sigma = 0.03 * math.sqrt(500) / GYRO_DPS_PER_DIGIT  # noise density × √(f_s/2)
    assert np.mean(z) == pytest.approx(0.5 / GYRO_DPS_PER_DIGIT, abs=4 * sigma / math.sqrt(4000))
    assert np.std(z) == pytest.approx(sigma, rel=0.05)


def test_gyro_scale_and_saturation():
    imu = Imu(noise_params(NoiseSpec(gyro_bias_dps=0.0, gyro_scale_error=0.02)), FIELD_T, 1000.0)
    assert read(imu, omega=1.0)[0][2] == round(math.degrees(1.0) * 1.02 / GYRO_DPS_PER_DIGIT)
    assert read(imu, omega=10.0)[0][2] == 32767  # 573 °/s is beyond the register
    assert read(imu, omega=-10.0)[0][2] == -32768


def test_accelerometer_sees_centripetal_and_gravity():
    imu = Imu(noise_params(NoiseSpec()), FIELD_T, 1000.0)
    v, omega = 1.5, 3.0
    _, accel, _ = read(imu, ax=0.4, ay=v * omega)
    assert accel[1] == round(v * omega / G0 / ACCEL_G_PER_DIGIT)
    assert accel[0] == round(0.4 / G0 / ACCEL_G_PER_DIGIT)
    assert accel[2] == round(1.0 / ACCEL_G_PER_DIGIT)  # +1 g at rest on a level floor


def test_magnetometer_rotates_with_heading():
    imu = Imu(noise_params(NoiseSpec()), FIELD_T, 1000.0)
    scale = 1 / MAG_UT_PER_DIGIT
    assert read(imu, theta=0.0)[2] == [round(19.9 * scale), 0, round(-45.7 * scale)]
    _, _, mag = read(imu, theta=math.pi / 2)  # facing +y: the field (along +x) is to the right
    assert mag[0] == pytest.approx(0, abs=1) and mag[1] == pytest.approx(-19.9 * scale, abs=1)
