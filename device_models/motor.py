"""DC gearmotor, H-bridge driver and battery: duty → current → torque at the wheel shaft.

Constants come from the published figures at the rated voltage (``MotorParams``,
default Pololu 10:1 Micro Metal Gearmotor HPCB 6 V) and are referred to the gearbox
output (the wheel shaft), SI throughout; ``docs/device-models.md`` derives them.
The electrical time constant (L/R ≈ tens of µs) is far below the control period,
so the current is quasi-static: ``i = (V − k_e ω) / R``, clamped by the driver.
"""

from __future__ import annotations

import math

from device_models.errors import ModelError
from device_models.frames import DUTY_MAX
from device_models.params import BatteryParams, MotorParams


class MotorConstants:
    """Output-shaft constants derived from the rated figures.

    - ``R = V_rated / I_stall``                      (winding resistance, Ω)
    - ``k_e = (V_rated − R·I_free) / ω_free``        (back-EMF, V·s/rad at the wheel)
    - ``k_t = τ_stall / (I_stall − I_free)``         (torque per amp at the wheel)
    - ``τ_c = k_t·I_free``                           (Coulomb friction, N·m: the free-run load)
    - ``J_m = J_rotor·G²``                           (rotor inertia seen at the wheel, kg·m²)

    ``k_t < k_e`` in SI: the ratio is the gearbox efficiency the figures imply.
    """

    __slots__ = ("resistance_ohm", "k_e", "k_t", "friction_nm", "inertia_kgm2", "current_limit_a")

    def __init__(self, spec: MotorParams) -> None:
        if spec.free_current_a >= spec.stall_current_a:
            raise ModelError("motor free current must be below the stall current")
        omega_free = spec.free_speed_rad_s
        self.resistance_ohm = spec.rated_voltage_v / spec.stall_current_a
        self.k_e = (spec.rated_voltage_v - self.resistance_ohm * spec.free_current_a) / omega_free
        self.k_t = spec.stall_torque_nm / (spec.stall_current_a - spec.free_current_a)
        self.friction_nm = self.k_t * spec.free_current_a
        self.inertia_kgm2 = spec.rotor_inertia_kgm2 * spec.gear_ratio**2
        self.current_limit_a = spec.current_limit_a

    def steady_speed(self, voltage_v: float) -> float:
        """Unloaded steady wheel speed (rad/s) at a terminal voltage: ``k_t(V − k_e ω)/R = τ_c``."""
        v = abs(voltage_v) - self.resistance_ohm * self.friction_nm / self.k_t
        return math.copysign(max(v, 0.0) / self.k_e, voltage_v)


class Motor:
    """One motor behind one H-bridge half: ``torque()`` is called once per (sub)step.

    Duty ≠ 0: the PWM average ``V = duty/DUTY_MAX · V_bat`` (drive/brake PWM, continuous
    current). Duty = 0 with ``brake``: terminals shorted, ``V = 0``. Duty = 0 without:
    coast, the bridge is open and no current flows (|back-EMF| < V_bat at any reachable
    speed, so the freewheel diodes never conduct).
    """

    __slots__ = ("_r", "_ke", "_kt", "_ilim", "current_a", "supply_current_a")

    def __init__(self, constants: MotorConstants) -> None:
        self._r = constants.resistance_ohm
        self._ke = constants.k_e
        self._kt = constants.k_t
        self._ilim = constants.current_limit_a
        self.current_a = 0.0          # winding current (A), + drives forward
        self.supply_current_a = 0.0   # current drawn from the battery (A): duty·i

    def torque(self, duty: float, vbat: float, omega: float, brake: bool) -> float:
        """Electromagnetic torque at the wheel shaft (N·m) for a duty in ±DUTY_MAX and a shaft speed (rad/s)."""
        if duty == 0:
            if not brake:
                self.current_a = self.supply_current_a = 0.0
                return 0.0
            i = -self._ke * omega / self._r
            d = 0.0
        else:
            d = duty / DUTY_MAX
            i = (d * vbat - self._ke * omega) / self._r
        lim = self._ilim
        if i > lim:
            i = lim
        elif i < -lim:
            i = -lim
        self.current_a = i
        self.supply_current_a = d * i
        return self._kt * i


class Battery:
    """Open-circuit voltage behind an internal resistance: ``V = V_oc − R_int·I_supply``."""

    __slots__ = ("_voc", "_rint", "voltage_v")

    def __init__(self, spec: BatteryParams) -> None:
        self._voc = spec.voltage_v
        self._rint = spec.internal_resistance_ohm
        self.voltage_v = spec.voltage_v

    @property
    def open_circuit_v(self) -> float:
        return self._voc

    @property
    def internal_resistance_ohm(self) -> float:
        return self._rint

    def update(self, supply_current_a: float) -> float:
        """Terminal voltage for the current the bridges draw (A); never below zero."""
        v = self._voc - self._rint * supply_current_a
        self.voltage_v = v if v > 0.0 else 0.0
        return self.voltage_v
