"""The plant behind the sensors: duties in, the robot's motion out, one control period per step.

A plant has a ``state`` (:class:`PlantState`, what the sensors and the ground truth read),
``place(x, y, θ)`` (the robot carried to a pose, at rest; wheel angles and gear play run on)
and ``step(duty_left, duty_right, brake)`` (one period; duties already clamped to ±DUTY_MAX).
:class:`ComponentPlant` is the Python plant as calls into its components;
``fmu_plant.FmuPlant`` is an FMU behind the same contract. ``world.World`` puts the
sensors around either; ``world_fused.FusedWorld`` fuses the Python plant and the sensors.
"""

from __future__ import annotations

import math

from device_models.chassis import Chassis
from device_models.motor import Battery, Motor, MotorConstants
from device_models.params import PlantParams


def substeps(mc: MotorConstants, dt: float) -> int:
    """Substeps keeping the explicit back-EMF damping of a free rotor well-damped: ``h·k_t k_e/(R J_m) ≤ 0.5``."""
    rate = mc.k_t * mc.k_e / (mc.resistance_ohm * mc.inertia_kgm2)
    return max(1, math.ceil(dt * rate / 0.5))


class PlantState:
    """The plant's outputs after the last ``place``/``step`` (SI; body x forward, y left).

    A plain ``__dict__`` record (no slots): an FMU's outputs arrive as one ``vars(state).update``.
    """

    def __init__(self) -> None:
        self.x = self.y = self.theta = 0.0         # wheel-axis midpoint (m), heading (rad)
        self.v = self.omega = self.v_lat = 0.0     # forward speed, yaw rate, sideways speed
        self.sliding = False
        self.accel_x = self.accel_y = 0.0          # body-frame acceleration over the last period (m/s²)
        self.wheel_angle_left = self.wheel_angle_right = 0.0
        self.motor_angle_left = self.motor_angle_right = 0.0  # referred to the wheel: what the encoders count
        self.slip_left = self.slip_right = 0.0
        self.current_left_a = self.current_right_a = 0.0
        self.vbat_v = 0.0


class ComponentPlant:
    """Battery, two motors and the chassis, one call each per substep (``substeps`` per period)."""

    def __init__(self, plant: PlantParams, dt: float) -> None:
        self.dt = dt
        mc = MotorConstants(plant.motor)
        self.battery = Battery(plant.battery)
        self.motor_left, self.motor_right = Motor(mc), Motor(mc)
        self.chassis = Chassis(plant, mc)
        self.substeps = substeps(mc, self.dt)
        self.state = PlantState()

    def place(self, x: float, y: float, theta: float) -> None:
        self.chassis.place(x, y, theta)
        for m in (self.motor_left, self.motor_right):
            m.current_a = m.supply_current_a = 0.0
        self.battery.update(0.0)
        self._update_state()

    def step(self, duty_left: float, duty_right: float, brake: bool) -> None:
        ch, ml, mr, bat = self.chassis, self.motor_left, self.motor_right, self.battery
        left, right = ch.left, ch.right
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            vbat = bat.update(ml.supply_current_a + mr.supply_current_a)
            tl = ml.torque(duty_left, vbat, left.omega_motor, brake)
            tr = mr.torque(duty_right, vbat, right.omega_motor, brake)
            ch.step(tl, tr, h)
        self._update_state()

    def _update_state(self) -> None:
        ch, st = self.chassis, self.state
        left, right = ch.left, ch.right
        st.x, st.y, st.theta, st.v, st.omega, st.v_lat = ch.x, ch.y, ch.theta, ch.v, ch.omega, ch.v_lat
        st.sliding, st.accel_x, st.accel_y = ch.sliding, ch.accel_x, ch.accel_y
        st.wheel_angle_left, st.wheel_angle_right = left.angle_wheel, right.angle_wheel
        st.motor_angle_left, st.motor_angle_right = left.angle_wheel + left.gap, right.angle_wheel + right.gap
        st.slip_left, st.slip_right = ch.slip_left, ch.slip_right
        st.current_left_a, st.current_right_a = self.motor_left.current_a, self.motor_right.current_a
        st.vbat_v = self.battery.voltage_v
