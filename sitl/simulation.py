"""One simulated boat: plant, environment, servos and sensors advanced together on a fixed step.

This is what both the SITL process (``sitl/__main__.py``) and the in-process runner
(``tools/run.py``) step, so the two paths share the physics exactly.

Order inside one physics step of length ``dt`` starting at ``t``:

1. :meth:`Simulation.sample`: the environment is sampled at ``t`` and held over the step, and the
   sensors are polled at ``t`` (measurements whose release time has come);
2. (the caller hands those measurements on and may set new servo commands);
3. :meth:`Simulation.advance`: the servos move toward their commands over ``dt`` (first-order lag, rate and range limits);
4. the plant is integrated by RK4 from ``t`` to ``t + dt`` with the servo angles at the end of 3.
"""
from __future__ import annotations

import numpy as np

from sitl.actuators import rudder_servo, sail_servo
from sitl.boat import load_boat
from sitl.environment import Environment
from sitl.plant import YachtPlant
from sitl.sensors import SensorSuite


class Simulation:
    """A boat in its environment.

    Parameters
    ----------
    initial_state : sequence of 8 float
        [x, y, phi, psi, u, v, p, r] (m, m, rad, rad, m/s, m/s, rad/s, rad/s).
    home_lat_deg, home_lon_deg : float
        Origin of the local NED frame, deg.
    environment, sensors, actuators : dict
        Configuration sections (see docs/environment.md and the sensor and servo modules).
    seed : int
        Master seed; the environment and the sensors get independent child streams.
    physics_dt : float
        RK4 step, s (default 0.05 s as in Xiao & Jouffroy's demo).
    boat : BoatParams or str or None
        Boat parameters or a boat YAML file (default: the 12 m yacht).
    restoring : str or None
        Righting-moment model override ("ab" or "gm").
    """

    def __init__(self, initial_state, home_lat_deg, home_lon_deg, environment=None, sensors=None,
                 actuators=None, seed=1, physics_dt=0.05, boat=None, restoring=None):
        if physics_dt <= 0:
            raise ValueError("physics_dt must be positive")
        params = boat if (boat is not None and not isinstance(boat, str)) else load_boat(boat)
        self.params = params
        self.plant = YachtPlant(params, restoring)
        env_seq, sensor_seq = np.random.SeedSequence(int(seed)).spawn(2)
        self.environment = Environment(environment or {}, int(env_seq.generate_state(1)[0]))
        self.sensors = SensorSuite(sensors or {}, home_lat_deg, home_lon_deg,
                                   int(sensor_seq.generate_state(1)[0]))
        actuators = actuators or {}
        self.rudder = rudder_servo(actuators.get("rudder", {}))
        self.sail = sail_servo(actuators.get("sail", {}))
        self.dt = float(physics_dt)
        self.steps = 0
        self.state = [float(v) for v in initial_state]
        if len(self.state) != 8:
            raise ValueError("initial_state must have 8 components [x y phi psi u v p r]")
        self.env = self.environment.sample(0.0, self.state[0], self.state[1], self.state[3])
        self.apparent_wind = self.plant.apparent_wind(self.state, self.sail.angle, self.env)
        self._outputs = None
        self._outputs_at = (self.state, self.sail.angle, self.env, 0.0)

    @property
    def time_s(self) -> float:
        """Simulation time, s (an integer number of physics steps, so no drift)."""
        return self.steps * self.dt

    def command(self, rudder_rad: float, sheet_rad: float) -> None:
        """Set the servo commands (rudder angle and sheet = maximum sail angle, rad)."""
        self.rudder.command = rudder_rad
        self.sail.command = sheet_rad

    def sample(self) -> list:
        """Sample the environment and the sensors at the current time, without advancing.

        Returns the measurements released at this instant. Call :meth:`advance` afterwards; a
        lockstep SITL sends these, marks the frame's end, and waits for the command before it does.
        """
        t = self.time_s
        s = self.state
        sheet = self.sail.angle
        self.env = env = self.environment.sample(t, s[0], s[1], s[3])
        self.apparent_wind = wind = self.plant.apparent_wind(s, sheet, env)
        self._outputs = None
        self._outputs_at = (s, sheet, env, self.rudder.angle)
        return self.sensors.poll(t, s, env, wind)

    @property
    def outputs(self):
        """The plant's outputs (``sitl.plant.PlantOutputs``: apparent wind, foil angles, forces)
        at the last :meth:`sample`, computed on first use: the sensors and the feedback need only
        :attr:`apparent_wind`, the same first fields, which :meth:`sample` computes every step."""
        if self._outputs is None:
            state, sheet, env, rudder = self._outputs_at
            self._outputs = self.plant.outputs(state, sheet, env, rudder=rudder)
        return self._outputs

    def advance(self) -> None:
        """Move the servos and integrate the plant over one physics step (RK4), with the
        environment sampled by the last :meth:`sample`."""
        rudder = self.rudder.step(self.rudder.command, self.dt)
        sheet = self.sail.step(self.sail.command, self.dt)
        self.state = self.plant.step(self.state, rudder, sheet, self.env, self.dt)
        self.steps += 1

    def step(self) -> list:
        """:meth:`sample` then :meth:`advance`; returns the measurements sampled at the start."""
        measurements = self.sample()
        self.advance()
        return measurements
