"""The gait scheduler: (t, state estimate, command, ground) -> contact plan and footholds.

One component for the ROS gait_scheduler_node and the single-rigid-body simulator, and the
one contact and foothold model of the stack: the MPC takes its plan (contact sequence,
profiles) and its footholds (the lever arms of swinging legs), the legs follow the same plan
to the same footholds.

- Timing: core.gait_schedule (per-leg stance/swing on the gait's clock; a requested gait is
  taken over leg by leg at lift-off and touchdown, never dropping a stance leg or cutting a
  swing). Speed: the cycle is shortened (duty kept) when the foothold offset the stance
  needs, gain T_stance |v_d|, would pass the robot's foothold limit, so the stance stride
  stays within the legs' reach: T_stance = min(stance_s, limit / (gain |v_d|)), at least
  MIN_CYCLE_SCALE of the preset's.
- Footholds (core.footholds): each leg's shoulder where it will be at its next touchdown
  (now + time to touchdown x the commanded velocity, turned by the commanded yaw rate), moved
  by gain T_stance v_d + sqrt(z0 / g) (v - v_d), clipped to the robot's foothold limit, on
  the ground. The commanded velocity is turned into the world frame with the estimated
  heading (the scheduler has no integrated reference of its own).
"""
from dataclasses import dataclass

import numpy as np

from . import so3
from .contact_plan import NS_PER_S, ContactPlan
from .footholds import commanded_velocity_world, raibert_foothold, shoulders_body
from .gait import Gait, load_gait
from .gait_schedule import ContactSchedule
from .ground_plane import GroundPlane
from .reference import Command
from .robot import RobotModel
from ..errors import ConfigError

#: The shortest cycle the speed adaptation makes, as a fraction of the preset's.
MIN_CYCLE_SCALE = 0.3


@dataclass(frozen=True)
class SchedulerInputs:
    """The estimate (p_world, v_world (3,), R_world_body (3, 3)), the command (heading frame)
    and the ground under the robot."""

    p_world: np.ndarray
    v_world: np.ndarray
    R_world_body: np.ndarray
    command: Command
    ground: GroundPlane = GroundPlane()


@dataclass(frozen=True)
class SchedulerOutput:
    """plan: the contact plan from t; footholds_world (4, 3): each leg's next touchdown
    point on the ground (a stance leg: after its coming swing; a stand: under its shoulder);
    cycle_scale: the speed adaptation's factor on the preset's cycle (1: none)."""

    plan: ContactPlan
    footholds_world: np.ndarray
    cycle_scale: float


class GaitScheduler:
    """reset(t_s, gait=None), request_gait(gait or name), update(t_s, inputs) -> output.

    plan_step_s / plan_horizon_s: the plan's sample step and length (s); min_stance_fraction
    and start_lead_s: see core.gait_schedule."""

    def __init__(self, robot: RobotModel, gait: Gait, plan_step_s: float = 0.01,
                 plan_horizon_s: float = 0.6, min_stance_fraction: float = 0.5,
                 start_lead_s: float = 0.1) -> None:
        if not 1e-4 <= plan_step_s <= 0.5 or plan_horizon_s < 2 * plan_step_s:
            raise ConfigError(f'plan step must be in [1e-4, 0.5] s and the plan at least two '
                              f'steps long, got step {plan_step_s!r}, horizon '
                              f'{plan_horizon_s!r}')
        self.robot = robot
        self.step_ns = int(round(plan_step_s * NS_PER_S))
        self.points = max(2, int(round(plan_horizon_s / plan_step_s)))
        self.schedule = ContactSchedule(gait, min_stance_fraction, start_lead_s)
        self._shoulders = shoulders_body(robot)
        self.reset(0.0, gait)

    @property
    def gait(self) -> Gait:
        """The gait the plan names (the last requested one, once taken over)."""
        return self.schedule.gait

    def reset(self, t_s: float, gait: Gait | None = None) -> None:
        """Start `gait` (or the current one) at t_s on its table of absolute time. A gait
        given here drops a pending request_gait; without one the request stays pending."""
        self.schedule.reset(int(round(t_s * NS_PER_S)), gait)
        if gait is not None or not hasattr(self, '_requested'):
            self._requested = None
        self._switch_ns = None

    def request_gait(self, gait) -> Gait:
        """Switch to `gait` (a Gait or a preset name): the next update picks the switch time
        (at once or at one of the legs' next events within a cycle, see
        core.gait_schedule.ContactSchedule.best_switch_ns); the plan names the new gait from
        then on. A new request replaces one not yet switched. An unknown name raises
        ConfigError with the known ones; returns the gait. A request for the gait running,
        same name and timing (Gait.same_as), is dropped; one with the same name and another
        timing (core.gait.timed_gait) switches like any other."""
        if isinstance(gait, str):
            gait = load_gait(gait)
        if not isinstance(gait, Gait):
            raise ConfigError(f'request_gait needs a Gait or a preset name, got {gait!r}')
        self._requested = gait
        self._switch_ns = None
        return gait

    def cycle_scale(self, gait: Gait, command: Command) -> float:
        """Factor on the gait's cycle keeping gain T_stance |v_d| within the foothold limit."""
        speed = float(np.hypot(command.vx, command.vy))
        need = gait.foothold_gain * gait.stance_s * speed
        if not gait.has_swing or need <= self.robot.foothold_limit_m:
            return 1.0
        return max(self.robot.foothold_limit_m / need, MIN_CYCLE_SCALE)

    def update(self, t_s: float, inputs: SchedulerInputs) -> SchedulerOutput:
        """The plan from t_s and the footholds. t_s must not go back."""
        t_ns = int(round(t_s * NS_PER_S))
        command = inputs.command.for_robot(self.robot)
        schedule = self.schedule
        if self._requested is not None and self._switch_ns is None:
            if self._requested.same_as(schedule.gait):
                self._requested = None
            else:
                schedule.advance(t_ns, schedule.scale)
                self._switch_ns = schedule.best_switch_ns(
                    t_ns, self._requested, self.cycle_scale(self._requested, command))
        if self._switch_ns is not None and t_ns >= self._switch_ns:
            schedule.advance(self._switch_ns, schedule.scale)
            schedule.switch(self._switch_ns, self._requested,
                            self.cycle_scale(self._requested, command))
            self._requested = self._switch_ns = None
        scale = self.cycle_scale(schedule.gait, command)
        schedule.advance(t_ns, scale)
        plan = schedule.plan(t_ns, self.step_ns, self.points)
        footholds = self.footholds(t_ns, inputs, command, scale)
        return SchedulerOutput(plan, footholds, scale)

    def footholds(self, t_ns: int, inputs: SchedulerInputs, command: Command,
                  scale: float) -> np.ndarray:
        """(4, 3) ground points of each leg's next touchdown (see the module docstring)."""
        gait = self.schedule.gait
        touchdown = self.schedule.next_touchdown_ns()
        lead_s = np.where(touchdown >= 0, (touchdown - t_ns) / NS_PER_S, 0.0)
        R = np.asarray(inputs.R_world_body, float)
        v_des = commanded_velocity_world(so3.yaw_of(R), command.vx, command.vy)
        arm = self._shoulders @ R.T                       # shoulders from the CoM, world
        turn = command.yaw_rate * lead_s                  # the heading turned by touchdown
        c, s = np.cos(turn), np.sin(turn)
        shoulders = np.asarray(inputs.p_world, float) + lead_s[:, None] * v_des + \
            np.column_stack([c * arm[:, 0] - s * arm[:, 1], s * arm[:, 0] + c * arm[:, 1],
                             arm[:, 2]])
        points = raibert_foothold(shoulders, np.asarray(inputs.v_world, float), v_des,
                                  gait.stance_s * scale, command.height_m,
                                  self.robot.gravity_mps2, gait.foothold_gain,
                                  self.robot.foothold_limit_m)
        points[:, 2] = inputs.ground.heights_at(points[:, :2])
        return points
