"""The fast path of ``world.World`` for the Python plant: the same World, fused.

``FusedWorld(params, track, offset_m, rng)`` has ``World``'s contract and arguments
(``docs/architecture.md``) without the pluggable plant. ``World`` calls the component
models (``Battery.update``, ``Motor.torque``, ``Chassis.step``, ``Encoder.update``,
``ReflectanceArray.read``, ``Imu.sample``) one by one: ``sense`` and ``actuate`` run
once per control step in a loop with a budget of a few µs of CPython each
(``docs/device-models.md``, Performance), so here the same operations, in the same
order, are written out on local floats in one generator, whose local variables also
hold the plant state (the components only give the constants, through their read-only
properties, and the initial state). ``tests/test_device_fused.py`` holds the two to
bit-identical frames and truth. Change a model in its component (and in ``World``)
first, then here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from math import cos, floor, sin
from typing import TYPE_CHECKING

import numpy as np

from device_models.chassis import SEPARATION_NM, Chassis, box_impulses
from device_models.encoder import ENCODER_MASK, Encoder, aliased_increment
from device_models.errors import ModelError
from device_models.frames import (
    ADC_MAX,
    ADC_VREF_V,
    DUTY_MAX,
    I16_MAX,
    I16_MIN,
    TIMESTAMP_MODULUS,
    ActuatorFrame,
    SensorFrame,
)
from device_models.imu import Imu
from device_models.motor import Battery, MotorConstants
from device_models.params import WorldParams
from device_models.plant import substeps
from device_models.reflectance import ReflectanceArray
from device_models.world import NOISE_BLOCK_STEPS, SURFACES, NoiseBlocks, Truth

if TYPE_CHECKING:
    from device_models.track import Track


class FusedWorld:
    """One robot on one track for one offset and one random stream (``world.World``, fused).

    ``sense``, ``actuate`` and ``reset`` are served by one generator (:meth:`_steps`) whose
    local variables hold the plant state and the per-run constants, so the hot path reads
    no attributes and unpacks nothing: ``sense()`` sends it ``None``, ``actuate(cmd)``
    the command. ``sense`` and ``actuate`` are the generator's own calls, bound once in
    ``__init__`` (no method of ours in between). If a call raises inside it, the World is
    spent (a fresh one is cheap).
    """

    sense: Callable[[], SensorFrame]
    """The frame the MCU reads now (the same object every call, refilled)."""
    actuate: Callable[[ActuatorFrame], None]
    """Apply a command for one control period (duties clamped to ±DUTY_MAX).
    ``faults.actuation_latency_steps`` is applied by the runner, not here."""

    def __init__(self, params: WorldParams, track: Track, offset_m: float, rng: np.random.Generator) -> None:
        plant, robot, faults = params.plant, params.robot, params.faults
        self.dt = params.dt_s
        self.offset_m = offset_m
        self.motor_constants = mc = MotorConstants(plant.motor)
        self.substeps = substeps(mc, self.dt)
        self.imu = Imu(params.noise, plant.earth_field_t, params.control_rate_hz)
        self.bar = ReflectanceArray(params.sensors, robot, params.noise.adc_noise_counts, track.line_width_m,
                                    params.line_color, offset_m, rng, faults.dead_sensor)
        self._background = False
        self.frame = SensorFrame(self.bar.n)
        self.truth = Truth(self.bar.n)
        rate = faults.encoder_max_count_rate_hz
        steps = self._steps(track.cursor(), NoiseBlocks(rng, self.bar, self.imu, params.noise.adc_noise_counts),
                            Battery(plant.battery), Chassis(plant, mc),
                            Encoder(robot.encoder_counts_per_rev, rate, self.dt),
                            Encoder(robot.encoder_counts_per_rev, rate, self.dt),
                            ADC_MAX / (plant.battery.adc_divider * ADC_VREF_V))
        next(steps)
        self._send = send = steps.send
        self.sense = partial(send, None)  # the hot path: the generator's send, no call of ours in between
        self.actuate = send
        x, y, theta = track.start_pose()  # the bar centre on the track's first point
        self.reset(x - self.offset_m * math.cos(theta), y - self.offset_m * math.sin(theta), theta)

    # ------------------------------------------------------------------ contract
    def reset(self, x: float, y: float, theta: float) -> None:
        """Place the robot (wheel-axis midpoint, heading) at rest. The clock, counters, angles
        and gear play run on: the MCU is not rebooted when the robot is carried."""
        self._send(("reset", float(x), float(y), float(theta)))

    @property
    def surface_override(self) -> str | None:
        """``"background"``: every sensor sees bare background (the calibration sheet); ``None``: the track."""
        return "background" if self._background else None

    @surface_override.setter
    def surface_override(self, value: str | None) -> None:
        if value not in SURFACES:
            raise ModelError(f"surface_override must be one of {SURFACES}, not {value!r}")
        self._background = value is not None
        self._send(("background", self._background))

    # ------------------------------------------------------------------ the fused steps
    def _steps(self, cursor, noise: NoiseBlocks, battery: Battery, chassis: Chassis, enc_left: Encoder,
               enc_right: Encoder, vbat_gain: float):
        """The generator behind ``sense``/``actuate``/``reset``: ``None`` → the frame, a command → one
        period, ``("reset", x, y, θ)`` / ``("background", flag)`` → done. The operations of
        ``World`` in the same order; its components give the constants and the initial state."""
        frame, truth = self.frame, self.truth
        adc, gyro, accel, mag = frame.adc, frame.gyro, frame.accel, frame.mag
        lateral, lateral_s = truth.sensor_lateral_m, truth.sensor_s_m
        nearest_bar = cursor.nearest_bar
        offset, dt_run = self.offset_m, self.dt
        bar, imu, mc = self.bar, self.imu, self.motor_constants
        offsets, reach, table, inv, delta = bar.lateral_offsets_m, bar.reach_m, bar.coverage, bar.inv_step, bar.contrast
        g_gyro, g_acc, (bx, by) = imu.gyro_gain, imu.accel_gain, imu.mag_field_xy
        r_ohm, k_e, k_t, i_lim, voc, rint = (mc.resistance_ohm, mc.k_e, mc.k_t, mc.current_limit_a,
                                             battery.open_circuit_v, battery.internal_resistance_ohm)
        base, (p, q) = chassis.base_m, chassis.inverse_mass
        substeps = range(self.substeps)
        dt = dt_run / self.substeps
        # Chassis.step's and Drive.trial's per-step constants, evaluated once (the same expressions)
        hb, cap, lim, hdt = 0.5 * base, chassis.long_force_cap_n * dt, chassis.lat_accel_cap_mps2 * dt, 0.5 * dt
        ncap, qq = -cap, q * q
        left, right = chassis.left, chassis.right
        r_l, jm_l, jw_l, hp_l, mde_l, mdf_l = (left.radius_m, left.motor_inertia_kgm2, left.wheel_inertia_kgm2,
                                               left.half_play_rad, left.rim_mass_engaged_kg, left.rim_mass_free_kg)
        r_r, jm_r, jw_r, hp_r, mde_r, mdf_r = (right.radius_m, right.motor_inertia_kgm2, right.wheel_inertia_kgm2,
                                               right.half_play_rad, right.rim_mass_engaged_kg, right.rim_mass_free_kg)
        tc_l, tc_r = left.friction_nm, right.friction_nm
        rme_l, rme_r = r_l * mde_l, r_r * mde_r
        fre_l, fre_r = dt * tc_l / rme_l, dt * tc_r / rme_r    # friction, engaged
        frf_l, frf_r = dt * tc_l / jm_l, dt * tc_r / jm_r      # friction, rotor alone
        ie_l, if_l, ie_r, if_r = 1.0 / mde_l, 1.0 / mdf_l, 1.0 / mde_r, 1.0 / mdf_r
        jmw_l, jmw_r = jm_l + jw_l, jm_r + jw_r
        cpr_l, samples_l = enc_left.counts_per_rad, enc_left.samples_per_step
        cpr_r, samples_r = enc_right.counts_per_rad, enc_right.samples_per_step
        # the state (Chassis.place(0, 0, 0), drives at rest with the play centred, counters at 0)
        x = y = theta = v = vy = w = acc_x = acc_y = 0.0
        wm_l = ww_l = ang_l = gap_l = al_l = wm_r = ww_r = ang_r = gap_r = al_r = 0.0
        eng_l, eng_r = float(left.engaged), float(right.engaged)  # ±1.0 / 0.0: float arithmetic throughout
        sup_l = sup_r = 0.0
        vbat = battery.voltage_v
        last_l = last_r = 0.0
        lost_l = lost_r = enc_l = enc_r = 0
        steps = 0.0  # periods since the start, counted in a float (exact up to 2**53)
        t_us = 0
        background = False
        # the registers' limits as floats: a float compared with a float is the interpreter's fast path
        adc_max, i16_max, i16_min = float(ADC_MAX), float(I16_MAX), float(I16_MIN)
        n_bar, fw, iw = bar.n, noise.float_width, noise.int_width
        fw_imu = fw - n_bar
        fk = fend = ik = 0  # this step's place in the noise block, its end
        fpre = ipre = []
        msg = yield
        while True:
            if msg is None:  # ------------------------------------------------ sense()
                if fk == fend:
                    noise.refill()
                    fpre, ipre, fk, ik, fend = noise.fpre, noise.ipre, 0, 0, fw * NOISE_BLOCK_STEPS
                ib = ik + n_bar
                c = cos(theta)
                s = sin(theta)
                truth.bar_lateral_m, truth.s_m, first, stop = nearest_bar(
                    x + offset * c, y + offset * s, c, s, offsets, lateral, lateral_s, reach)
                # reflectance (ReflectanceArray.read): bare background, then the sensors the line reaches
                adc[:] = ipre[ik:ib]
                if not background:
                    for j in range(first, stop):
                        a = lateral[j]
                        if -reach < a < reach:
                            u = fpre[fk + j] + delta[j] * table[floor((a if a > 0.0 else -a) * inv)]
                            adc[j] = 0 if u <= 0.0 else (ADC_MAX if u >= adc_max else floor(u + 0.5))
                # IMU (Imu.sample): gyro x, y, accel z, mag z come rounded; the others add the true signal
                ik += iw
                fk += fw
                gz, ax, ay, mx, my, nv = fpre[fk - fw_imu:fk]  # the IMU's float channels, the battery ADC
                gyro[0], gyro[1], accel[2], mag[2] = ipre[ib:ik]
                u = g_gyro * w + gz
                gyro[2] = I16_MAX if u >= i16_max else (I16_MIN if u <= i16_min else floor(u + 0.5))
                u = g_acc * acc_x + ax
                accel[0] = I16_MAX if u >= i16_max else (I16_MIN if u <= i16_min else floor(u + 0.5))
                u = g_acc * acc_y + ay
                accel[1] = I16_MAX if u >= i16_max else (I16_MIN if u <= i16_min else floor(u + 0.5))
                u = bx * c + by * s + mx  # world field → body: rotate by −θ
                mag[0] = I16_MAX if u >= i16_max else (I16_MIN if u <= i16_min else floor(u + 0.5))
                u = by * c - bx * s + my
                mag[1] = I16_MAX if u >= i16_max else (I16_MIN if u <= i16_min else floor(u + 0.5))
                u = vbat * vbat_gain + nv
                frame.vbat_adc = 0 if u <= 0.0 else (ADC_MAX if u >= adc_max else floor(u + 0.5))
                frame.enc_left = enc_l
                frame.enc_right = enc_r
                frame.t_us = t_us
                msg = yield frame
                continue
            if msg.__class__ is tuple:  # ------------------------------------------ control
                if msg[0] == "reset":  # Chassis.place, motors off, Battery.update(0)
                    _, x, y, theta = msg
                    v = vy = w = acc_x = acc_y = wm_l = ww_l = wm_r = ww_r = sup_l = sup_r = 0.0
                    vbat = voc - rint * 0.0
                    vbat = vbat if vbat > 0.0 else 0.0
                    truth.t_s = steps * dt_run
                    truth.x, truth.y, truth.theta, truth.v, truth.omega = x, y, theta, 0.0, 0.0
                    truth.slip_lateral, truth.sliding = 0.0, False
                    truth.wheel_angle_left, truth.wheel_angle_right = ang_l, ang_r
                    truth.motor_angle_left, truth.motor_angle_right = ang_l + gap_l, ang_r + gap_r
                    truth.slip_left = truth.slip_right = truth.current_left_a = truth.current_right_a = 0.0
                    truth.vbat_v = vbat
                else:
                    background = msg[1]
                msg = yield None
                continue
            # ------------------------------------------------------------------ actuate(cmd)
            duty_l, duty_r, brake = msg.duty_left, msg.duty_right, msg.brake
            duty_l = DUTY_MAX if duty_l > DUTY_MAX else (-DUTY_MAX if duty_l < -DUTY_MAX else duty_l)
            duty_r = DUTY_MAX if duty_r > DUTY_MAX else (-DUTY_MAX if duty_r < -DUTY_MAX else duty_r)
            for _ in substeps:
                # battery (Battery.update), from the last substep's supply currents (constant without R_int)
                if rint:
                    vbat = voc - rint * (sup_l + sup_r)
                    vbat = vbat if vbat > 0.0 else 0.0
                # motors (Motor.torque)
                if duty_l:
                    d = duty_l / DUTY_MAX
                    i = (d * vbat - k_e * wm_l) / r_ohm
                    cur_l = i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                    sup_l = d * i
                    tau_l = k_t * i
                elif brake:  # terminals shorted
                    i = -k_e * wm_l / r_ohm
                    cur_l = i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                    sup_l = 0.0
                    tau_l = k_t * i
                else:  # coast: the bridge is open
                    cur_l = sup_l = tau_l = 0.0
                if duty_r:
                    d = duty_r / DUTY_MAX
                    i = (d * vbat - k_e * wm_r) / r_ohm
                    cur_r = i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                    sup_r = d * i
                    tau_r = k_t * i
                elif brake:
                    i = -k_e * wm_r / r_ohm
                    cur_r = i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
                    sup_r = 0.0
                    tau_r = k_t * i
                else:
                    cur_r = sup_r = tau_r = 0.0
                # drive trials (Drive.trial): rim speed after the motor torque and friction
                if eng_l and hp_l > 0.0:
                    tf = tc_l if ww_l > 0.0 else (-tc_l if ww_l < 0.0 else max(-tc_l, min(tc_l, tau_l)))
                    if (tau_l - tf - jm_l * al_l) * eng_l < -SEPARATION_NM:
                        eng_l = 0.0
                if eng_l:
                    il, all_ = ie_l, p + ie_l
                    rt_l = ww_l * r_l + dt * tau_l / rme_l
                    rt_l = rt_l - fre_l if rt_l > fre_l else (rt_l + fre_l if rt_l < -fre_l else 0.0)
                else:
                    wm = wm_l + dt * tau_l / jm_l
                    wm_l = wm = wm - frf_l if wm > frf_l else (wm + frf_l if wm < -frf_l else 0.0)
                    g = gap_l + dt * (wm - ww_l)
                    if g >= hp_l or g <= -hp_l:  # Drive._engage
                        eng_l = 1.0 if g > 0.0 else -1.0
                        gap_l = hp_l * eng_l
                        wm_l = ww_l = (jm_l * wm_l + jw_l * ww_l) / jmw_l
                        il, all_ = ie_l, p + ie_l
                    else:
                        il, all_ = if_l, p + if_l
                    rt_l = ww_l * r_l
                if eng_r and hp_r > 0.0:
                    tf = tc_r if ww_r > 0.0 else (-tc_r if ww_r < 0.0 else max(-tc_r, min(tc_r, tau_r)))
                    if (tau_r - tf - jm_r * al_r) * eng_r < -SEPARATION_NM:
                        eng_r = 0.0
                if eng_r:
                    ir, arr = ie_r, p + ie_r
                    rt_r = ww_r * r_r + dt * tau_r / rme_r
                    rt_r = rt_r - fre_r if rt_r > fre_r else (rt_r + fre_r if rt_r < -fre_r else 0.0)
                else:
                    wm = wm_r + dt * tau_r / jm_r
                    wm_r = wm = wm - frf_r if wm > frf_r else (wm + frf_r if wm < -frf_r else 0.0)
                    g = gap_r + dt * (wm - ww_r)
                    if g >= hp_r or g <= -hp_r:
                        eng_r = 1.0 if g > 0.0 else -1.0
                        gap_r = hp_r * eng_r
                        wm_r = ww_r = (jm_r * wm_r + jw_r * ww_r) / jmw_r
                        ir, arr = ie_r, p + ie_r
                    else:
                        ir, arr = if_r, p + if_r
                    rt_r = ww_r * r_r
                # tyres (Chassis.step): the rolling impulses within μ_long N dt, then the lateral one
                v0, vy0 = v, vy
                dv = dt * w * vy
                ul = v - w * hb + dv
                ur = v + w * hb + dv
                sl = rt_l - ul
                sr = rt_r - ur
                det = all_ * arr - qq
                pl = (arr * sl - q * sr) / det
                pr = (all_ * sr - q * sl) / det
                if pl > cap or pl < ncap or pr > cap or pr < ncap:
                    pl, pr = box_impulses(pl, pr, sl, sr, all_, arr, q, cap)
                ul += p * pl + q * pr
                ur += q * pl + p * pr
                v = 0.5 * (ul + ur)
                w = (ur - ul) / base
                vy = vy0 - dt * v * w
                sliding = vy > lim or vy < -lim
                vy = vy - lim if vy > lim else (vy + lim if vy < -lim else 0.0)
                # the drives finish (Drive.finish): wheel speed, gear play, angles
                old = ww_l
                ww_l = (rt_l - pl * il) / r_l
                if eng_l:
                    wm_l = ww_l
                else:
                    g = gap_l + dt * (wm_l - ww_l)
                    if g >= hp_l or g <= -hp_l:
                        eng_l = 1.0 if g > 0.0 else -1.0
                        gap_l = hp_l * eng_l
                        wm_l = ww_l = (jm_l * wm_l + jw_l * ww_l) / jmw_l
                    else:
                        gap_l = g
                al_l = (ww_l - old) / dt
                ang_l += dt * ww_l
                old = ww_r
                ww_r = (rt_r - pr * ir) / r_r
                if eng_r:
                    wm_r = ww_r
                else:
                    g = gap_r + dt * (wm_r - ww_r)
                    if g >= hp_r or g <= -hp_r:
                        eng_r = 1.0 if g > 0.0 else -1.0
                        gap_r = hp_r * eng_r
                        wm_r = ww_r = (jm_r * wm_r + jw_r * ww_r) / jmw_r
                    else:
                        gap_r = g
                al_r = (ww_r - old) / dt
                ang_r += dt * ww_r
                acc_x = (v - v0) / dt - w * vy
                acc_y = (vy - vy0) / dt + w * v
                th = theta + hdt * w  # midpoint heading
                c = cos(th)
                s = sin(th)
                x += dt * (v * c - vy * s)
                y += dt * (v * s + vy * c)
                theta += dt * w
            # encoders (Encoder.update), on the motor angles
            mot_l = ang_l + gap_l
            mot_r = ang_r + gap_r
            pos = mot_l * cpr_l
            d = pos - last_l
            if d > samples_l or d < -samples_l:
                lost_l += round(d - aliased_increment(d, samples_l))
            last_l = pos
            enc_l = (floor(pos) - lost_l) & ENCODER_MASK
            pos = mot_r * cpr_r
            d = pos - last_r
            if d > samples_r or d < -samples_r:
                lost_r += round(d - aliased_increment(d, samples_r))
            last_r = pos
            enc_r = (floor(pos) - lost_r) & ENCODER_MASK
            steps += 1.0
            truth.t_s = t = steps * dt_run
            t_us = floor(t * 1e6 + 0.5) % TIMESTAMP_MODULUS
            truth.x = x
            truth.y = y
            truth.theta = theta
            truth.v = v
            truth.omega = w
            truth.slip_lateral = vy
            truth.sliding = sliding
            truth.wheel_angle_left = ang_l
            truth.wheel_angle_right = ang_r
            truth.motor_angle_left = mot_l
            truth.motor_angle_right = mot_r
            truth.slip_left = ww_l * r_l - ul
            truth.slip_right = ww_r * r_r - ur
            truth.current_left_a = cur_l
            truth.current_right_a = cur_r
            truth.vbat_v = vbat
            msg = yield None
