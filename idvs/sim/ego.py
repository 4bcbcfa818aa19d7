"""The ego vehicle: highway-env's kinematic bicycle model driven by CARLA-style throttle/brake/steer."""

from __future__ import annotations

import numpy as np
from highway_env.road.road import Road
from highway_env.vehicle.kinematics import Vehicle

from idvs.sim.config import DT
from idvs.sim.types import Control, EgoState


class EgoVehicle(Vehicle):
    """A Lincoln-MKZ-sized car on highway-env's bicycle model (`Vehicle.step`).

    Longitudinal: a = THROTTLE_ACC * throttle - BRAKE_DEC * brake - DRAG * v   [m/s2]
    Lateral: front-wheel angle delta = -steer * MAX_STEER (steer +1 = right = clockwise), rate-limited.
    Braking never reverses the car: the acceleration is clipped so that v(t + dt) >= 0.
    """

    LENGTH = 4.9  # [m]
    WIDTH = 2.1  # [m]
    THROTTLE_ACC = 3.5  # [m/s2] at full throttle
    BRAKE_DEC = 8.0  # [m/s2] at full brake
    DRAG = 0.03  # [1/s] rolling + air drag, linearised
    MAX_STEER = np.deg2rad(70.0)  # [rad] front-wheel angle at |steer| = 1, CARLA's Lincoln MKZ (InterFuser's gains)
    STEER_RATE = np.deg2rad(180.0)  # [rad/s] steering actuator rate limit
    MAX_SPEED = 20.0  # [m/s]
    MIN_SPEED = 0.0

    def __init__(self, road: Road, position: np.ndarray, heading: float, speed: float = 0.0) -> None:
        super().__init__(road, np.array(position, dtype=float), heading, speed)
        self.steer_angle = 0.0
        self.odometer = 0.0  # [m] distance driven

    def apply(self, control: Control, dt: float = DT) -> None:
        target = -float(control.steer) * self.MAX_STEER
        ds = np.clip(target - self.steer_angle, -self.STEER_RATE * dt, self.STEER_RATE * dt)
        self.steer_angle = float(self.steer_angle + ds)
        acc = self.THROTTLE_ACC * control.throttle - self.BRAKE_DEC * control.brake - self.DRAG * self.speed
        acc = max(acc, -self.speed / dt)  # stop, never reverse
        self.act({"steering": self.steer_angle, "acceleration": float(acc)})
        p0 = self.position.copy()
        self.step(dt)
        self.speed = float(np.clip(self.speed, 0.0, self.MAX_SPEED))
        self.odometer += float(np.linalg.norm(self.position - p0))

    def on_state_update(self) -> None:
        # highway-env would search every lane of the network here (O(lanes)); the world localises
        # the ego itself with a KD-tree, so nothing to do.
        pass

    def state(self, t: float) -> EgoState:
        return EgoState(float(self.position[0]), float(self.position[1]), float(self.heading), float(self.speed),
                        float(self.steer_angle), t)
