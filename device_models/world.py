"""The emulated robot on its track: plant + sensors, one control period per ``actuate``.

``World(scenario, track, offset_mm, rng)`` composes the motors, battery, chassis,
encoders, IMU and reflectance bar (contract in ``docs/architecture.md``). ``sense()``
refills the one ``SensorFrame`` from the current state; ``actuate(cmd)`` integrates
one period ``1/control_rate_hz``; ``truth`` is refreshed by both. Everything random
comes from the ``numpy.random.Generator`` given here: the per-run draws (sensor gain
and offset spread) at construction, then standard normals in blocks of
``NOISE_BLOCK_STEPS`` steps, so the same seed gives the same stream.

The hot path. ``sense()`` and ``actuate()`` run once per control step in a loop that
must stay within a few µs of CPython (``docs/device-models.md``, Performance), so they
are the *fused* form of the component models: ``actuate`` does the work of
``Battery.update``, ``Motor.torque`` (×2), ``Chassis.step`` (with both drives) and
``Encoder.update`` (×2) in one function on local floats, reading and writing the same
state the components hold; ``sense`` does ``ReflectanceArray.read`` and ``Imu.sample``
the same way, with the bar's track query fused (``TrackCursor.nearest_bar``). The
components stay the reference models, unit-tested on their own;
``tests/test_device_world.py::test_fused_world_matches_the_components`` checks, bit for
bit, that the fused steps give what composing the components gives. Change a model in
both places.
"""

from __future__ import annotations

import math
from math import cos, floor, sin

import numpy as np

from device_models.chassis import _SEPARATION_NM, Chassis, _box
from device_models.encoder import ENCODER_MASK, Encoder, aliased_increment
from device_models.frames import (
    ADC_MAX, ADC_VREF_V, DUTY_MAX, I16_MAX, I16_MIN, TIMESTAMP_MODULUS, ActuatorFrame, SensorFrame,
)
from device_models.imu import NOISE_COLUMNS, Imu
from device_models.motor import Battery, Motor, MotorConstants
from device_models.reflectance import ReflectanceArray
from hil.scenario import Scenario

NOISE_BLOCK_STEPS = 4096
SURFACES = (None, "background")


class Truth:
    """Ground truth at the last ``sense()``/``actuate()`` (SI; lateral + = left of the line direction)."""

    __slots__ = (
        "t_s", "x", "y", "theta", "v", "omega", "slip_lateral", "sliding",
        "wheel_angle_left", "wheel_angle_right", "motor_angle_left", "motor_angle_right",
        "slip_left", "slip_right", "current_left_a", "current_right_a", "vbat_v",
        "sensor_lateral_m", "sensor_s_m", "bar_lateral_m", "s_m",
    )

    def __init__(self, n_sensors: int) -> None:
        self.t_s = 0.0
        self.x = self.y = self.theta = 0.0      # axle midpoint (m), heading (rad, CCW from +x, not wrapped)
        self.v = self.omega = 0.0               # forward speed (m/s), yaw rate (rad/s)
        self.slip_lateral = 0.0                 # sideways speed v_y (m/s, + = left)
        self.sliding = False                    # lateral friction saturated this period
        self.wheel_angle_left = self.wheel_angle_right = 0.0   # rad, + = forward
        self.motor_angle_left = self.motor_angle_right = 0.0   # rad referred to the wheel (encoder side)
        self.slip_left = self.slip_right = 0.0  # longitudinal slip, rim − ground speed (m/s)
        self.current_left_a = self.current_right_a = 0.0
        self.vbat_v = 0.0
        self.sensor_lateral_m = [math.inf] * n_sensors  # per sensor, to the nearest line piece
        self.sensor_s_m = [0.0] * n_sensors             # arc length of that nearest point
        self.bar_lateral_m = math.inf                   # bar centre
        self.s_m = 0.0                                  # arc length of the point nearest the bar centre


class World:
    """One robot on one track for one offset and one random stream."""

    def __init__(self, scenario: Scenario, track, offset_mm: float, rng: np.random.Generator) -> None:
        plant, robot = scenario.plant, scenario.robot
        self.dt = 1.0 / scenario.run.control_rate_hz
        self.offset_m = offset_mm / 1000.0
        self.motor_constants = mc = MotorConstants(plant.motor)
        self.battery = Battery(plant.battery)
        self.motor_left, self.motor_right = Motor(mc), Motor(mc)
        self.chassis = Chassis(plant, robot, mc)
        self.substeps = _substeps(mc, self.dt)
        rate = scenario.faults.encoder_max_count_rate_hz
        self.encoder_left = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.encoder_right = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.imu = Imu(scenario.noise, plant.earth_field_ut, scenario.run.control_rate_hz)
        self.bar = ReflectanceArray(scenario.sensors, robot, scenario.noise.adc_noise_counts, track.line_width_m,
                                    scenario.track.line_color, offset_mm, rng, scenario.faults.dead_sensor)
        n = self.bar.n
        self._nearest_bar = track.cursor().nearest_bar
        self._noise = _NoiseBlocks(rng, self.bar, self.imu, scenario.noise.adc_noise_counts)
        self._vbat_gain = ADC_MAX / (plant.battery.adc_divider * ADC_VREF_V)
        self._steps = 0
        self._background = False
        self.frame = SensorFrame(n)
        self.truth = Truth(n)
        self._constants()
        x, y, theta = track.start_pose()  # the bar centre on the track's first point
        self.reset(x - self.offset_m * math.cos(theta), y - self.offset_m * math.sin(theta), theta)

    def _constants(self) -> None:
        """Per-run constants of the fused steps, gathered once from the components."""
        bar, imu, mc, ch = self.bar, self.imu, self.motor_constants, self.chassis
        self._sense_k = (bar.lateral_offsets_m, bar.reach_m, bar._table, bar._inv_step, bar._delta,
                         imu._gyro_gain, imu._acc_gain, imu._mag_x, imu._mag_y, self._vbat_gain)
        left, right = ch.left, ch.right
        self._drive_k = tuple((d.radius_m, d._jm, d._jw, d._tau_c, d._half_play, d._md_engaged, d._md_free)
                              for d in (left, right))
        self._act_k = (mc.resistance_ohm, mc.k_e, mc.k_t, mc.current_limit_a, self.battery._voc, self.battery._rint,
                       ch.base_m, ch._p, ch._q, ch._cap_long, ch._cap_lat_acc,
                       self.encoder_left._counts_per_rad, self.encoder_left._samples,
                       self.encoder_right._counts_per_rad, self.encoder_right._samples)

    # ------------------------------------------------------------------ contract
    def reset(self, x: float, y: float, theta: float) -> None:
        """Place the robot (wheel-axis midpoint, heading) at rest. The clock, counters, angles
        and gear play run on: the MCU is not rebooted when the robot is carried."""
        self.chassis.place(x, y, theta)
        for m in (self.motor_left, self.motor_right):
            m.current_a = m.supply_current_a = 0.0
        self.battery.update(0.0)
        self._update_truth()

    @property
    def surface_override(self) -> str | None:
        """``"background"``: every sensor sees bare background (the calibration sheet); ``None``: the track."""
        return "background" if self._background else None

    @surface_override.setter
    def surface_override(self, value: str | None) -> None:
        if value not in SURFACES:
            raise ValueError(f"surface_override must be one of {SURFACES}, not {value!r}")
        self._background = value is not None

    def sense(self) -> SensorFrame:
        """The frame the MCU reads now (the same object every call, refilled).

        Fused ``ReflectanceArray.read`` and ``Imu.sample`` (see the module docstring)."""
        nb = self._noise
        j = nb.step
        if j == NOISE_BLOCK_STEPS:
            nb.refill()
            j = 0
        nb.step = j + 1
        offsets, reach, table, inv, delta, g_gyro, g_acc, bx, by, g_vbat = self._sense_k
        ch, frame, truth = self.chassis, self.frame, self.truth
        th = ch.theta
        c = cos(th)
        s = sin(th)
        off = self.offset_m
        xb = ch.x + off * c
        yb = ch.y + off * s
        lateral = truth.sensor_lateral_m
        truth.bar_lateral_m, truth.s_m = self._nearest_bar(xb, yb, c, s, offsets, lateral, truth.sensor_s_m)
        # reflectance: bare background everywhere, then the sensors the line reaches
        adc = frame.adc
        adc[:] = nb.adc_i[j]
        if not self._background:
            base = nb.adc_f[j]
            i = 0
            for a in lateral:
                if -reach < a < reach:
                    u = base[i] + delta[i] * table[floor((a if a > 0.0 else -a) * inv)]
                    adc[i] = 0 if u <= 0.0 else (ADC_MAX if u >= ADC_MAX else floor(u + 0.5))
                i += 1
        # IMU: gyro x, y, accel z, mag z come rounded; the others add the true signal
        gz, ax, ay, mx, my, nv = nb.imu_f[j]
        gyro, accel, mag = frame.gyro, frame.accel, frame.mag
        gyro[0], gyro[1], accel[2], mag[2] = nb.imu_i[j]
        v = g_gyro * ch.omega + gz
        gyro[2] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        v = g_acc * ch.accel_x + ax
        accel[0] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        v = g_acc * ch.accel_y + ay
        accel[1] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        v = bx * c + by * s + mx  # world field → body: rotate by −θ
        mag[0] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        v = by * c - bx * s + my
        mag[1] = I16_MAX if v >= I16_MAX else (I16_MIN if v <= I16_MIN else floor(v + 0.5))
        u = self.battery.voltage_v * g_vbat + nv
        frame.vbat_adc = 0 if u <= 0.0 else (ADC_MAX if u >= ADC_MAX else floor(u + 0.5))
        frame.enc_left = self.encoder_left.value
        frame.enc_right = self.encoder_right.value
        truth.t_s = t = self._steps * self.dt
        frame.t_us = floor(t * 1e6 + 0.5) % TIMESTAMP_MODULUS
        return frame

    def actuate(self, cmd: ActuatorFrame) -> None:
        """Apply a command for one control period (duties clamped to ±DUTY_MAX).

        ``faults.actuation_latency_steps`` is applied by the runner, not here. Fused
        ``Battery.update``, ``Motor.torque``, ``Chassis.step`` and ``Encoder.update``
        (see the module docstring): the same operations in the same order."""
        duty_l, duty_r, brake = cmd.duty_left, cmd.duty_right, cmd.brake
        duty_l = DUTY_MAX if duty_l > DUTY_MAX else (-DUTY_MAX if duty_l < -DUTY_MAX else duty_l)
        duty_r = DUTY_MAX if duty_r > DUTY_MAX else (-DUTY_MAX if duty_r < -DUTY_MAX else duty_r)
        (r_ohm, k_e, k_t, i_lim, voc, rint, base, p, q, cap_long, cap_lat,
         cpr_l, samples_l, cpr_r, samples_r) = self._act_k
        (r_l, jm_l, jw_l, tc_l, hp_l, mde_l, mdf_l), (r_r, jm_r, jw_r, tc_r, hp_r, mde_r, mdf_r) = self._drive_k
        ch, ml, mr, bat, truth = self.chassis, self.motor_left, self.motor_right, self.battery, self.truth
        left, right = ch.left, ch.right
        # the state, as locals
        x, y, theta, v, vy, w = ch.x, ch.y, ch.theta, ch.v, ch.v_lat, ch.omega
        wm_l, ww_l, ang_l, gap_l, eng_l, al_l = (left.omega_motor, left.omega_wheel, left.angle_wheel, left.gap,
                                                 left.engaged, left._alpha)
        wm_r, ww_r, ang_r, gap_r, eng_r, al_r = (right.omega_motor, right.omega_wheel, right.angle_wheel, right.gap,
                                                 right.engaged, right._alpha)
        sup_l, sup_r = ml.supply_current_a, mr.supply_current_a
        n = self.substeps
        dt = self.dt / n
        for _ in range(n):
            # battery (Battery.update), from the last substep's supply currents
            vbat = voc - rint * (sup_l + sup_r)
            vbat = vbat if vbat > 0.0 else 0.0
            # motors (Motor.torque)
            if duty_l:
                d = duty_l / DUTY_MAX
                i = (d * vbat - k_e * wm_l) / r_ohm
                i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                cur_l, sup_l, tau_l = i, d * i, k_t * i
            elif brake:  # terminals shorted
                i = -k_e * wm_l / r_ohm
                i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                cur_l, sup_l, tau_l = i, 0.0, k_t * i
            else:  # coast: the bridge is open
                cur_l = sup_l = tau_l = 0.0
            if duty_r:
                d = duty_r / DUTY_MAX
                i = (d * vbat - k_e * wm_r) / r_ohm
                i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                cur_r, sup_r, tau_r = i, d * i, k_t * i
            elif brake:  # terminals shorted
                i = -k_e * wm_r / r_ohm
                i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                cur_r, sup_r, tau_r = i, 0.0, k_t * i
            else:  # coast: the bridge is open
                cur_r = sup_r = tau_r = 0.0
            # drive trials (Drive.trial): rim speed after motor torque and friction
            if eng_l and hp_l > 0.0:
                tf = tc_l if ww_l > 0.0 else (-tc_l if ww_l < 0.0 else max(-tc_l, min(tc_l, tau_l)))
                if (tau_l - tf - jm_l * al_l) * eng_l < -_SEPARATION_NM:
                    eng_l = 0
            if eng_l:
                md_l = mde_l
                rt_l = ww_l * r_l + dt * tau_l / (r_l * md_l)
                fr = dt * tc_l / (r_l * md_l)
                rt_l = rt_l - fr if rt_l > fr else (rt_l + fr if rt_l < -fr else 0.0)
            else:
                wm = wm_l + dt * tau_l / jm_l
                fr = dt * tc_l / jm_l
                wm_l = wm = wm - fr if wm > fr else (wm + fr if wm < -fr else 0.0)
                g = gap_l + dt * (wm - ww_l)
                if g >= hp_l or g <= -hp_l:  # Drive._engage
                    eng_l = 1 if g > 0.0 else -1
                    gap_l = hp_l * eng_l
                    wm_l = ww_l = (jm_l * wm_l + jw_l * ww_l) / (jm_l + jw_l)
                    md_l = mde_l
                else:
                    md_l = mdf_l
                rt_l = ww_l * r_l
            if eng_r and hp_r > 0.0:
                tf = tc_r if ww_r > 0.0 else (-tc_r if ww_r < 0.0 else max(-tc_r, min(tc_r, tau_r)))
                if (tau_r - tf - jm_r * al_r) * eng_r < -_SEPARATION_NM:
                    eng_r = 0
            if eng_r:
                md_r = mde_r
                rt_r = ww_r * r_r + dt * tau_r / (r_r * md_r)
                fr = dt * tc_r / (r_r * md_r)
                rt_r = rt_r - fr if rt_r > fr else (rt_r + fr if rt_r < -fr else 0.0)
            else:
                wm = wm_r + dt * tau_r / jm_r
                fr = dt * tc_r / jm_r
                wm_r = wm = wm - fr if wm > fr else (wm + fr if wm < -fr else 0.0)
                g = gap_r + dt * (wm - ww_r)
                if g >= hp_r or g <= -hp_r:
                    eng_r = 1 if g > 0.0 else -1
                    gap_r = hp_r * eng_r
                    wm_r = ww_r = (jm_r * wm_r + jw_r * ww_r) / (jm_r + jw_r)
                    md_r = mde_r
                else:
                    md_r = mdf_r
                rt_r = ww_r * r_r
            # tyres (Chassis.step): rolling impulses within μ_long N dt, then the lateral one
            v0, vy0, w0 = v, vy, w
            hb = 0.5 * base
            dv = dt * w0 * vy0
            ul, ur = v0 - w0 * hb + dv, v0 + w0 * hb + dv
            il, ir = 1.0 / md_l, 1.0 / md_r
            sl, sr = rt_l - ul, rt_r - ur
            all_, arr = p + il, p + ir
            det = all_ * arr - q * q
            pl, pr = (arr * sl - q * sr) / det, (all_ * sr - q * sl) / det
            cap = cap_long * dt
            if pl > cap or pl < -cap or pr > cap or pr < -cap:
                pl, pr = _box(pl, pr, sl, sr, all_, arr, q, cap)
            ul += p * pl + q * pr
            ur += q * pl + p * pr
            rim_l = rt_l - pl * il
            rim_r = rt_r - pr * ir
            v = 0.5 * (ul + ur)
            w = (ur - ul) / base
            vy = vy0 - dt * v * w
            lim = cap_lat * dt
            sliding = vy > lim or vy < -lim
            vy = vy - lim if vy > lim else (vy + lim if vy < -lim else 0.0)
            # drives finish (Drive.finish): wheel speed, gear play, angles
            old = ww_l
            ww_l = rim_l / r_l
            if eng_l:
                wm_l = ww_l
            else:
                g = gap_l + dt * (wm_l - ww_l)
                if g >= hp_l or g <= -hp_l:
                    eng_l = 1 if g > 0.0 else -1
                    gap_l = hp_l * eng_l
                    wm_l = ww_l = (jm_l * wm_l + jw_l * ww_l) / (jm_l + jw_l)
                else:
                    gap_l = g
            al_l = (ww_l - old) / dt
            ang_l += dt * ww_l
            old = ww_r
            ww_r = rim_r / r_r
            if eng_r:
                wm_r = ww_r
            else:
                g = gap_r + dt * (wm_r - ww_r)
                if g >= hp_r or g <= -hp_r:
                    eng_r = 1 if g > 0.0 else -1
                    gap_r = hp_r * eng_r
                    wm_r = ww_r = (jm_r * wm_r + jw_r * ww_r) / (jm_r + jw_r)
                else:
                    gap_r = g
            al_r = (ww_r - old) / dt
            ang_r += dt * ww_r
            slip_l = ww_l * r_l - ul
            slip_r = ww_r * r_r - ur
            acc_x = (v - v0) / dt - w * vy
            acc_y = (vy - vy0) / dt + w * v
            th = theta + 0.5 * dt * w  # midpoint heading
            c, s = cos(th), sin(th)
            x += dt * (v * c - vy * s)
            y += dt * (v * s + vy * c)
            theta += dt * w
        # the state back into the components
        bat.voltage_v = vbat
        ml.current_a, ml.supply_current_a, mr.current_a, mr.supply_current_a = cur_l, sup_l, cur_r, sup_r
        left.omega_motor, left.omega_wheel, left.angle_wheel, left.gap, left.engaged, left._alpha = (
            wm_l, ww_l, ang_l, gap_l, eng_l, al_l)
        right.omega_motor, right.omega_wheel, right.angle_wheel, right.gap, right.engaged, right._alpha = (
            wm_r, ww_r, ang_r, gap_r, eng_r, al_r)
        left.rim_mass, left.rim_trial, right.rim_mass, right.rim_trial = md_l, rt_l, md_r, rt_r
        ch.x, ch.y, ch.theta, ch.v, ch.v_lat, ch.omega = x, y, theta, v, vy, w
        ch.accel_x, ch.accel_y, ch.slip_left, ch.slip_right, ch.sliding = acc_x, acc_y, slip_l, slip_r, sliding
        # encoders (Encoder.update), on the motor angles
        mot_l, mot_r = ang_l + gap_l, ang_r + gap_r
        enc = self.encoder_left
        pos = mot_l * cpr_l
        d = pos - enc._last
        enc._last = pos
        if d > samples_l or d < -samples_l:
            enc.lost += round(d - aliased_increment(d, samples_l))
        enc.value = (floor(pos) - enc.lost) & ENCODER_MASK
        enc = self.encoder_right
        pos = mot_r * cpr_r
        d = pos - enc._last
        enc._last = pos
        if d > samples_r or d < -samples_r:
            enc.lost += round(d - aliased_increment(d, samples_r))
        enc.value = (floor(pos) - enc.lost) & ENCODER_MASK
        # truth (World._update_truth)
        self._steps = steps = self._steps + 1
        truth.t_s = steps * self.dt
        truth.x, truth.y, truth.theta, truth.v, truth.omega = x, y, theta, v, w
        truth.slip_lateral, truth.sliding = vy, sliding
        truth.wheel_angle_left, truth.wheel_angle_right = ang_l, ang_r
        truth.motor_angle_left, truth.motor_angle_right = mot_l, mot_r
        truth.slip_left, truth.slip_right = slip_l, slip_r
        truth.current_left_a, truth.current_right_a = cur_l, cur_r
        truth.vbat_v = vbat

    # ------------------------------------------------------------------ internals
    def _update_truth(self) -> None:
        ch, t = self.chassis, self.truth
        left, right = ch.left, ch.right
        t.t_s = self._steps * self.dt
        t.x, t.y, t.theta, t.v, t.omega = ch.x, ch.y, ch.theta, ch.v, ch.omega
        t.slip_lateral, t.sliding = ch.v_lat, ch.sliding
        t.wheel_angle_left, t.wheel_angle_right = left.angle_wheel, right.angle_wheel
        t.motor_angle_left, t.motor_angle_right = left.angle_wheel + left.gap, right.angle_wheel + right.gap
        t.slip_left, t.slip_right = ch.slip_left, ch.slip_right
        t.current_left_a, t.current_right_a = self.motor_left.current_a, self.motor_right.current_a
        t.vbat_v = self.battery.voltage_v


class _NoiseBlocks:
    """Standard normals for ``NOISE_BLOCK_STEPS`` steps at a time, one column per noisy channel
    (bar sensors, IMU axes, battery ADC), turned into each channel's noisy base reading,
    one row (a list) per step: ``adc_f``/``adc_i`` the bar's background reading as a float
    (the line's contribution is added per step) and rounded and clipped; ``imu_f`` the
    float bases of the IMU's ``float_channels`` and the battery ADC; ``imu_i`` the IMU's
    ``int_channels`` (true value constant), rounded and clipped."""

    __slots__ = ("_rng", "_columns", "_fcol", "_fbase", "_fsig", "_icol", "_ibase", "_isig", "_lo", "_hi", "_n",
                 "adc_f", "adc_i", "imu_f", "imu_i", "step")

    def __init__(self, rng: np.random.Generator, bar: ReflectanceArray, imu: Imu, vbat_sigma: float) -> None:
        n = bar.n
        fch = bar.float_channels + [(c + n, b, sg) for c, b, sg in imu.float_channels]
        fch.append((n + NOISE_COLUMNS, 0.0, vbat_sigma))  # battery ADC: last float channel
        ich = bar.int_channels + [(c + n, b, sg, lo, hi) for c, b, sg, lo, hi in imu.int_channels]
        self._rng = rng
        self._n = n
        self._columns = n + NOISE_COLUMNS + 1
        self._fcol, self._fbase, self._fsig = (np.array(v) for v in zip(*fch))
        self._icol, self._ibase, self._isig, self._lo, self._hi = (np.array(v) for v in zip(*ich))
        self.adc_f: list[list[float]] = []
        self.adc_i: list[list[int]] = []
        self.imu_f: list[list[float]] = []
        self.imu_i: list[list[int]] = []
        self.step = NOISE_BLOCK_STEPS  # exhausted: the first sense() draws

    def refill(self) -> None:
        n = self._n
        z = self._rng.standard_normal((NOISE_BLOCK_STEPS, self._columns))
        f = self._fbase + self._fsig * z[:, self._fcol]
        ints = np.clip(np.floor(self._ibase + self._isig * z[:, self._icol] + 0.5), self._lo, self._hi)
        ints = ints.astype(np.int64)
        self.adc_f, self.imu_f = f[:, :n].tolist(), f[:, n:].tolist()
        self.adc_i, self.imu_i = ints[:, :n].tolist(), ints[:, n:].tolist()


def _substeps(mc: MotorConstants, dt: float) -> int:
    """Substeps keeping the explicit back-EMF damping of a free rotor well-damped: ``h·k_t k_e/(R J_m) ≤ 0.5``."""
    rate = mc.k_t * mc.k_e / (mc.resistance_ohm * mc.inertia_kgm2)
    return max(1, math.ceil(dt * rate / 0.5))
