"""Differential-drive chassis on two tyres, each wheel driven through a gear with backlash.

Semi-implicit (velocity-level) Euler with friction as bounded impulses, so stick,
slip and their transitions are stable at any step (Moreau time stepping):

1. each drive (motor + wheel when the gear is engaged, the wheel alone when it is in
   its play) takes a trial step under its motor torque and its Coulomb friction;
2. the two tyre impulses that make both wheels roll on the ground are solved against
   the chassis inertia and clamped to ``μ_long·N·dt`` (N = m g / 2): a clamped wheel
   spins or locks, and the odometry goes wrong;
3. the lateral impulse that cancels the sideslip is clamped to ``μ_lat·m·g·dt``:
   a turn demanding ``v·ω > μ_lat·g`` slides outward;
4. angles and the pose are integrated with the new velocities.

Frames: body x forward, y left; the centre of mass is on the wheel axis midway
between the wheels, the bar's skid is frictionless. ``docs/device-models.md`` has
the equations.
"""

from __future__ import annotations

import math
from math import cos, sin

from device_models.motor import MotorConstants
from device_models.params import PlantParams

G = 9.80665  # standard gravity, m/s²
SEPARATION_NM = 1e-9  # gear flanks part when the transmitted torque reverses past this


class Drive:
    """One wheel and its motor, coupled through a gear with a dead band of ``backlash``.

    ``gap = φ_motor − φ_wheel`` (wheel-side radians) lives in ±backlash/2. In the play
    the motor turns on its rotor inertia and friction alone and the wheel only feels
    the ground; when the gap closes the two merge (inelastic, momentum kept) and stay
    engaged while the gear torque presses the flank that touches (``engaged`` = ±1).
    """

    __slots__ = (
        "radius_m", "_jm", "_jw", "_tau_c", "_half_play", "_md_engaged", "_md_free",
        "omega_motor", "omega_wheel", "angle_wheel", "gap", "engaged", "rim_mass", "rim_trial", "_alpha",
    )

    def __init__(self, radius_m: float, motor: MotorConstants, wheel_inertia_kgm2: float, backlash_rad: float):
        self.radius_m = radius_m
        self._jm = motor.inertia_kgm2
        self._jw = wheel_inertia_kgm2
        self._tau_c = motor.friction_nm
        self._half_play = 0.5 * backlash_rad
        self._md_engaged = (self._jm + self._jw) / radius_m**2  # inertia seen at the rim (kg)
        self._md_free = self._jw / radius_m**2
        self.omega_motor = 0.0   # rad/s, motor shaft speed referred to the wheel (÷ gear ratio)
        self.omega_wheel = 0.0   # rad/s
        self.angle_wheel = 0.0   # rad
        self.gap = 0.0           # rad, play centred at rest
        self.engaged = 0 if backlash_rad > 0.0 else 1
        self._alpha = 0.0        # rad/s², wheel acceleration over the last step
        self.rim_mass = self._md_free
        self.rim_trial = 0.0

    # the constants, read-only (the fused World reads them once)
    @property
    def motor_inertia_kgm2(self) -> float:
        """Rotor inertia referred to the wheel, J_m."""
        return self._jm

    @property
    def wheel_inertia_kgm2(self) -> float:
        return self._jw

    @property
    def friction_nm(self) -> float:
        """The motor's Coulomb friction at the wheel, τ_c."""
        return self._tau_c

    @property
    def half_play_rad(self) -> float:
        """Half the gear backlash: the gap's bound."""
        return self._half_play

    @property
    def rim_mass_engaged_kg(self) -> float:
        """Motor and wheel inertia seen at the rim, (J_m + J_w)/r²."""
        return self._md_engaged

    @property
    def rim_mass_free_kg(self) -> float:
        """The wheel's inertia alone seen at the rim, J_w/r² (gear in its play)."""
        return self._md_free

    @property
    def angle_motor(self) -> float:
        """Motor shaft angle referred to the wheel (rad): what the encoder measures."""
        return self.angle_wheel + self.gap

    def trial(self, tau: float, dt: float) -> None:
        """Rim speed (m/s) after one step of motor torque and friction, before the tyre acts.

        In the play the motor takes its step alone; if that closes the gap the gear
        engages now (``_engage``) and the tyre solve sees the merged drive.
        """
        r = self.radius_m
        if self.engaged and self._half_play > 0.0:
            # the flanks part when the gear torque would pull: τ_g = τ − τ_f − J_m·α (α of the last step)
            w = self.omega_wheel
            tau_f = self._tau_c if w > 0.0 else (-self._tau_c if w < 0.0 else max(-self._tau_c, min(self._tau_c, tau)))
            if (tau - tau_f - self._jm * self._alpha) * self.engaged < -SEPARATION_NM:
                self.engaged = 0
        if self.engaged:
            md = self._md_engaged
            w = self.omega_wheel * r + dt * tau / (r * md)
            fr = dt * self._tau_c / (r * md)  # Coulomb friction as a bounded velocity change
            w = w - fr if w > fr else (w + fr if w < -fr else 0.0)
        else:
            jm = self._jm
            wm = self.omega_motor + dt * tau / jm
            fr = dt * self._tau_c / jm
            self.omega_motor = wm = wm - fr if wm > fr else (wm + fr if wm < -fr else 0.0)
            gap = self.gap + dt * (wm - self.omega_wheel)
            if gap >= self._half_play or gap <= -self._half_play:
                self._engage(gap)
                md = self._md_engaged
            else:
                md = self._md_free
            w = self.omega_wheel * r
        self.rim_mass = md
        self.rim_trial = w

    def finish(self, rim_speed: float, dt: float) -> None:
        """Take the rim speed after the tyre impulse; advance the gear play and the angles."""
        ww_old = self.omega_wheel
        ww = rim_speed / self.radius_m
        self.omega_wheel = ww
        if self.engaged:
            self.omega_motor = ww
        else:
            gap = self.gap + dt * (self.omega_motor - ww)
            if gap >= self._half_play or gap <= -self._half_play:
                self._engage(gap)
            else:
                self.gap = gap
        self._alpha = (self.omega_wheel - ww_old) / dt
        self.angle_wheel += dt * self.omega_wheel

    def _engage(self, gap: float) -> None:
        """The play is taken up: clamp the gap, merge motor and wheel (inelastic, momentum kept)."""
        self.engaged = 1 if gap > 0.0 else -1
        self.gap = self._half_play * self.engaged
        jm, jw = self._jm, self._jw
        self.omega_motor = self.omega_wheel = (jm * self.omega_motor + jw * self.omega_wheel) / (jm + jw)


class Chassis:
    """Planar rigid body (x, y, θ; v forward, v_y left, ω) on two driven wheels."""

    __slots__ = (
        "left", "right", "base_m", "_p", "_q", "_cap_long", "_cap_lat_acc",
        "x", "y", "theta", "v", "v_lat", "omega", "accel_x", "accel_y",
        "slip_left", "slip_right", "sliding",
    )

    def __init__(self, plant: PlantParams, motor: MotorConstants) -> None:
        backlash = plant.motor.backlash_rad
        self.left = Drive(plant.wheel_diameter_left_m / 2.0, motor, plant.wheel_inertia_kgm2, backlash)
        self.right = Drive(plant.wheel_diameter_right_m / 2.0, motor, plant.wheel_inertia_kgm2, backlash)
        b = plant.wheel_base_m
        m, jz = plant.mass_kg, plant.yaw_inertia_kgm2
        self.base_m = b
        # mass matrix in the wheel-contact speeds (u_L, u_R) = (v − ωb/2, v + ωb/2):
        # M = [[a, c], [c, a]], a = m/4 + J/b², c = m/4 − J/b²; its inverse is [[p, q], [q, p]]
        a, c = m / 4.0 + jz / b**2, m / 4.0 - jz / b**2
        self._p, self._q = a / (a * a - c * c), -c / (a * a - c * c)
        self._cap_long = plant.tyre.mu_longitudinal * m * G / 2.0  # N per wheel
        self._cap_lat_acc = plant.tyre.mu_lateral * G              # m/s²
        self.place(0.0, 0.0, 0.0)

    # the constants, read-only (the fused World reads them once)
    @property
    def inverse_mass(self) -> tuple[float, float]:
        """(p, q): the inverse mass matrix [[p, q], [q, p]] in the wheel-contact speeds."""
        return self._p, self._q

    @property
    def long_force_cap_n(self) -> float:
        """The largest longitudinal tyre force per wheel, μ_long·m·g/2."""
        return self._cap_long

    @property
    def lat_accel_cap_mps2(self) -> float:
        """The largest lateral acceleration the tyres hold, μ_lat·g."""
        return self._cap_lat_acc

    def place(self, x: float, y: float, theta: float) -> None:
        """Put the robot at a pose, at rest (wheel angles and gear play are kept)."""
        self.x, self.y, self.theta = x, y, theta
        self.v = self.v_lat = self.omega = 0.0
        self.accel_x = self.accel_y = 0.0
        self.slip_left = self.slip_right = 0.0
        self.sliding = False
        for drive in (self.left, self.right):
            drive.omega_motor = drive.omega_wheel = 0.0

    def step(self, tau_left: float, tau_right: float, dt: float) -> None:
        """Advance by ``dt`` under the two motor torques at the wheel shafts (N·m)."""
        left, right = self.left, self.right
        left.trial(tau_left, dt)
        right.trial(tau_right, dt)
        v0, vy0, w0 = self.v, self.v_lat, self.omega
        hb = 0.5 * self.base_m
        p, q = self._p, self._q
        # chassis trial: only the ω·v_y transport term acts on the contact speeds
        dv = dt * w0 * vy0
        ul, ur = v0 - w0 * hb + dv, v0 + w0 * hb + dv
        # tyre impulses P (on the chassis, −P on the rims) for rolling: (M⁻¹ + diag(1/m_d)) P = w* − u*
        il, ir = 1.0 / left.rim_mass, 1.0 / right.rim_mass
        sl, sr = left.rim_trial - ul, right.rim_trial - ur
        all_, arr = p + il, p + ir
        det = all_ * arr - q * q
        pl, pr = (arr * sl - q * sr) / det, (all_ * sr - q * sl) / det
        cap = self._cap_long * dt
        if pl > cap or pl < -cap or pr > cap or pr < -cap:
            pl, pr = box_impulses(pl, pr, sl, sr, all_, arr, q, cap)
        ul += p * pl + q * pr
        ur += q * pl + p * pr
        wl = left.rim_trial - pl * il
        wr = right.rim_trial - pr * ir
        v = 0.5 * (ul + ur)
        w = (ur - ul) / self.base_m
        # lateral: cancel the sideslip within μ_lat·g·dt
        vy = vy0 - dt * v * w
        lim = self._cap_lat_acc * dt
        self.sliding = vy > lim or vy < -lim
        vy = vy - lim if vy > lim else (vy + lim if vy < -lim else 0.0)
        left.finish(wl, dt)
        right.finish(wr, dt)
        self.slip_left = left.omega_wheel * left.radius_m - ul
        self.slip_right = right.omega_wheel * right.radius_m - ur
        self.accel_x = (v - v0) / dt - w * vy
        self.accel_y = (vy - vy0) / dt + w * v
        th = self.theta + 0.5 * dt * w  # midpoint heading
        c, s = cos(th), sin(th)
        self.x += dt * (v * c - vy * s)
        self.y += dt * (v * s + vy * c)
        self.theta += dt * w
        self.v, self.v_lat, self.omega = v, vy, w


def box_impulses(pl: float, pr: float, sl: float, sr: float, all_: float, arr: float, q: float, cap: float):
    """Active-set solution of the 2×2 rolling problem with |P| ≤ cap (a slipping tyre gives μN)."""
    out_l = pl > cap or pl < -cap
    out_r = pr > cap or pr < -cap
    if out_l and out_r:
        return math.copysign(cap, pl), math.copysign(cap, pr)
    if out_l:
        pl = math.copysign(cap, pl)
        pr = (sr - q * pl) / arr
        return pl, max(-cap, min(cap, pr))
    pr = math.copysign(cap, pr)
    pl = (sl - q * pr) / all_
    return max(-cap, min(cap, pl)), pr
