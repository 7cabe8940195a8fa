"""The hardware-in-the-loop plant in realtime (nodes/hil_plant.py with mode realtime): a
thread steps the PyBullet robot paced by the wall clock at real_time_factor f and never
waits for anyone; the CAN cycle (hardware_interface_node in mode realtime), its watchdog and
the emulated drives run on their own threads on the plant's time.

Time. The plant's time is the one clock of the rehearsal: `PlantPacer.clock_s` (the
interface clock the plant hands to the hardware node and the drives, s) advances by one
physics step each time the physics has stepped, at f x the wall clock while the machine
keeps up. The drives' heartbeats and dead-man timeouts, the CAN cycle's deadlines and its
stall watchdog, the hardware node's command and IMU timeouts and the stack's sim time
(/clock) all read it, so they agree on every duration whatever f is: at f = 0.2 a 1 kHz
cycle runs every 5 ms of wall time and a 20 ms drive timeout lasts 100 ms of wall time. A
plant that falls behind its pace by more than `MAX_LAG_S` of plant time lets its clock slip
(counted in `overruns`) rather than stepping in a burst; since every timer reads the plant's
clock, a slip delays them all alike and no component sees time that the physics did not
live through.

The emulated robot keeps its CAN cycle: the plant steps on from a reading of its clock only
once the CAN cycle has run at that reading and the host's receive threads have filed the
drives' answers to its SYNC (at most CYCLE_WAIT_S of wall time, then it steps
anyway and counts `cycle_waits_exceeded`; not at all once the cycle is dead). On a robot the
cycle thread has a core of its own and meets its 1 ms; on this shared machine the operating
system sometimes leaves a thread of this process unscheduled for 100-150 ms (load average
8-10, nice 10), which at f = 0.05 is several cycles of plant time and would trip the
watchdog (2 cycles) or the feedback-loss check (10 cycles) without anything being wrong with
the stack under test. So the CAN
cycle runs exactly once per physics step of plant time; the wall time the plant waited for
it is counted (`cycle_wait_ticks`, `cycle_wait_s`) and the stack (the control nodes, on
/clock, in their own processes) is never waited for. A cycle that dies still faults the
node (its watchdog counts plant time, which goes on after CYCLE_WAIT_S).

Start-up (preroll): for `preroll_cycles` CAN periods (longer while the drives are still
enabling) the clock runs with the physics frozen (the robot held at its start pose, at
rest); the plant feeds the hardware node the IMU orientation directly and requests enable
at `enable_at_cycle`. Physics time 0 is the first step after the drives are enabled;
`preroll_s` maps the interface clock to sim time (t_sim = clock - preroll_s). A FAULT, a
refusal, or no enable within ENABLE_WAIT_S of plant time ends the thread with the error in
`error` (the harness raises it).

After that, each physics step applies the torques the drives applied at their last SYNC,
then the IMU samples on its own schedule (sim.sensor_model: rate, phase offset, jitter,
latency, drops; published best effort as an IMU driver does), /clock goes out at
clock_rate_hz and ground truth at ground_truth_rate_hz. `stop_after_s` pauses the physics
and with it the plant's clock (so the drives, the cycle and the stack pause too).
"""
import threading
import time
from typing import List, Optional

from ..core.joint_command import JointCommand
from ..errors import HardwareError
from ..hardware.safety import RobotState
from ..sim.sensor_model import SensorStream, StreamSettings
from . import conversions as cv

#: the longest the plant may lag its pace (plant s) before its clock slips
MAX_LAG_S = 0.02
#: plant seconds after the preroll that the drives may still take to enable
ENABLE_WAIT_S = 1.0
#: the emulated drives look at their buses this many times per physics step (and at least
#: every DRIVE_POLL_MIN_S of wall time): a SYNC is answered well before the next cycle
DRIVE_POLLS_PER_STEP = 5
DRIVE_POLL_MIN_S = 0.0002
#: the longest (wall s) the plant waits at one reading of its clock for the CAN cycle
CYCLE_WAIT_S = 1.0


class PlantPacer:
    """The realtime thread of a HilPlantNode (attached to its hardware node)."""

    def __init__(self, plant) -> None:
        self.plant = plant
        p = plant.params
        self.factor = float(p['real_time_factor'])
        self.dt_s = float(p['physics_dt_s'])
        period = plant.steps_per_cycle
        self.enable_step = p['enable_at_cycle'] * period
        self.preroll_steps = p['preroll_cycles'] * period
        self.imu_steps = max(1, int(round(1.0 / (p['imu_rate_hz'] * self.dt_s))))
        self.clock_period_ns = cv.seconds_to_ns(1.0 / p['clock_rate_hz'])
        self.poll_s = max(DRIVE_POLL_MIN_S, self.dt_s / self.factor / DRIVE_POLLS_PER_STEP)
        imu_period = 1.0 / p['imu_rate_hz']
        self.imu = SensorStream(StreamSettings(
            p['imu_rate_hz'], p['imu_phase_offset'] * imu_period, p['sensor_jitter_s'],
            p['imu_latency_s'], p['sensor_drop_rate']), p['seed'] + 2)
        self.steps = 0                 # plant steps since its time 0 (preroll included)
        self.clock_s = 0.0             # the plant's time (s): steps x physics_dt_s
        self.started = False           # physics running (after the preroll)
        self.overruns = 0
        self.slipped_s = 0.0           # plant time the clock let slip (s)
        self.cycle_wait_ticks = 0      # readings at which the plant waited for the CAN cycle
        self.cycle_wait_s = 0.0        # wall time it waited (s)
        self.cycle_waits_exceeded = 0  # ... and gave up after CYCLE_WAIT_S
        self.wall_start: Optional[float] = None
        self.wall_stop: Optional[float] = None
        self.paused_wall_s = 0.0       # wall time spent paused at stop_after_s
        self.error: Optional[BaseException] = None
        self._next_clock_ns = 0
        self._waiting_since: Optional[float] = None
        self._advanced = threading.Condition()     # notified at each step of the clock
        self._outbox: List = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='hil_plant_realtime',
                                        daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # ---- the loop ------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as err:   # noqa: BLE001  (the harness raises it)
            self.error = err
            self.plant.get_logger().error(f'hil plant stopped: {err}')

    def _paused(self) -> bool:
        return self.started and self.plant._paused()

    def _loop(self) -> None:
        factor, dt = self.factor, self.dt_s
        max_catch_up = max(1, int(round(MAX_LAG_S / dt)))
        wall0, steps0 = time.monotonic(), 0
        self.wall_start = wall0
        while not self._stop.is_set():
            now = time.monotonic()
            if self._paused():
                self._flush(self.plant.t_ns)
                self._stop.wait(0.005)
                self.paused_wall_s += time.monotonic() - now
                wall0, steps0 = time.monotonic(), self.steps
                continue
            target = steps0 + int((now - wall0) * factor / dt)
            done, blocked = 0, False
            while self.steps < target and not self._paused():
                if done >= max_catch_up:      # cannot step this fast: let the clock slip
                    self.overruns += 1
                    self.slipped_s += (target - self.steps) * dt
                    wall0, steps0 = now, self.steps
                    break
                if not self._cycle_done():
                    blocked = True            # wait (below) for the cycle at this reading
                    break
                self._tick()
                done += 1
            sim_now_ns = cv.seconds_to_ns((steps0 + (time.monotonic() - wall0) * factor / dt
                                           - self.steps) * dt) + self.plant.t_ns
            self._flush(min(sim_now_ns, self.plant.t_ns + self.plant.dt_ns))
            next_ns = self.plant.t_ns + self.plant.dt_ns
            if self._outbox:
                next_ns = min(next_ns, self._outbox[0][0])
            self._wait(self.poll_s if blocked else
                       (next_ns - sim_now_ns) / (factor * cv.NS_PER_S))
        self.wall_stop = time.monotonic()

    def _cycle_done(self) -> bool:
        """Whether the plant may step on from this reading: the CAN cycle has run at it and
        the host's receive threads have filed the drives' answers to its SYNC (so the next
        cycle reads them, as it would on a bus where they arrive within microseconds); or
        the cycle is dead, or CYCLE_WAIT_S of wall time went by waiting (counted)."""
        hw = self.plant.hw_node.hardware
        ran = hw.last_cycle_s is not None and hw.last_cycle_s >= self.clock_s
        if ran:
            self.plant.hw_node.emulated.poll()          # the answers to this reading's SYNC
        # (wait_feedback(0): every drive's answer to the last cycle is filed, not yet read)
        if hw.cycle_fault or (ran and (not self.started or hw.wait_feedback(0.0))):
            if self._waiting_since is not None:
                self.cycle_wait_s += time.monotonic() - self._waiting_since
                self._waiting_since = None
            return True
        now = time.monotonic()
        if self._waiting_since is None:
            self._waiting_since = now
            self.cycle_wait_ticks += 1
        elif now - self._waiting_since > CYCLE_WAIT_S:
            self.cycle_waits_exceeded += 1
            self.cycle_wait_s += now - self._waiting_since
            self._waiting_since = None
            return True
        return False

    def _wait(self, wait_s: float) -> None:
        """Sleep up to wait_s (wall, at most 10 ms) while the drives answer what comes in
        (see DRIVE_POLLS_PER_STEP)."""
        deadline = time.monotonic() + min(wait_s, 0.01)
        drives = self.plant.hw_node.emulated
        while True:
            drives.poll()
            remaining = deadline - time.monotonic()
            if remaining <= 0.0 or self._stop.wait(min(remaining, self.poll_s)):
                return

    def _tick(self) -> None:
        """One physics period of plant time: the drives handle what they have received
        (at this time, before the physics moves on), then the preroll's step or the
        physics'. The physics step and the clock's advance happen between two CAN cycles
        (HardwareInterface.between_cycles): a SYNC that went out at clock t is answered
        with the joints at t, as a drive samples at the SYNC (otherwise a cycle running
        during a step would label the next step's joints t and the host's differentiated
        velocity would jump: 0, then twice the speed)."""
        hw = self.plant.hw_node.hardware
        if not self.started:
            self.plant.hw_node.emulated.poll()
            self._preroll_step()                # may enable: takes the lock itself
            self._advance_clock()
            return
        with hw.between_cycles():
            self.plant.hw_node.emulated.poll()
            self._physics_step()
            self._advance_clock()

    def _advance_clock(self) -> None:
        with self._advanced:
            self.steps += 1
            self.clock_s = self.steps * self.dt_s
            self._advanced.notify_all()

    def wait_clock(self, deadline_s: float, timeout_s: float) -> None:
        """Block until the plant's clock reaches deadline_s (s) or timeout_s (wall) passes
        (CycleRunner.clock_wait: the CAN cycle and its watchdog wake at the step)."""
        with self._advanced:
            self._advanced.wait_for(lambda: self.clock_s >= deadline_s or self._stop.is_set(),
                                    timeout_s)

    def _preroll_step(self) -> None:
        plant, k = self.plant, self.steps
        hw = plant.hw_node.hardware
        if k % self.imu_steps == 0:        # the IMU driver's orientation, the robot at rest
            plant.hw_node.on_imu(cv.imu_msg(0, plant.world.imu()))
        if k == self.enable_step:
            ok, message = hw.enable(self.clock_s)
            if not ok:
                raise HardwareError(f'hil_plant: the drives refused to enable: {message}')
        if k < self.preroll_steps:
            return
        state = hw.state
        if state is RobotState.ENABLED:
            plant.start_physics(self.clock_s)
            self.started = True
            self._publish_clock(force=True)
        elif state is not RobotState.ENABLING or \
                (k - self.preroll_steps) * self.dt_s > ENABLE_WAIT_S:
            raise HardwareError(f'hil_plant: drives not enabled after the preroll: '
                                f'{state.value} ({hw.safety.reason})')

    def _physics_step(self) -> None:
        plant = self.plant
        plant.physics_step(JointCommand(effort_nm=plant._tau.copy()))
        t_ns = plant.t_ns
        while self.imu.peek().stamp_ns <= t_ns:
            sample = self.imu.next()
            if sample.dropped:
                plant.count('dropped_samples')
                continue
            self._outbox.append((sample.publish_ns, cv.imu_bytes(sample.stamp_ns,
                                                                 plant.world.imu())))
            self._outbox.sort(key=lambda item: item[0])
        self._publish_clock()

    def _publish_clock(self, force: bool = False) -> None:
        t_ns = self.plant.t_ns
        if force or t_ns >= self._next_clock_ns:
            self.plant.pub_clock.publish(cv.clock_bytes(t_ns))
            self._next_clock_ns = (t_ns // self.clock_period_ns + 1) * self.clock_period_ns

    def _flush(self, now_ns: int) -> None:
        """Publish the queued IMU messages whose publication time (sim ns) has come."""
        outbox = self._outbox
        while outbox and outbox[0][0] <= now_ns:
            self.plant.pub_imu.publish(outbox.pop(0)[1])

    def figures(self) -> dict:
        """Pace of the run: plant s (preroll included), sim s, wall s running (pauses at
        stop_after_s left out), the achieved factor plant s / wall s, overruns and the plant
        time they let slip (s), the readings at which it waited for the CAN cycle, the wall
        time it waited (s) and how often it gave up after CYCLE_WAIT_S."""
        start = self.wall_start if self.wall_start is not None else time.monotonic()
        wall = (self.wall_stop or time.monotonic()) - start - self.paused_wall_s
        return {'requested_factor': self.factor, 'plant_s': self.clock_s,
                'sim_s': self.plant.t_ns / cv.NS_PER_S, 'wall_s': wall,
                'achieved_factor': self.clock_s / wall if wall > 0 else 0.0,
                'overruns': self.overruns, 'slipped_s': self.slipped_s,
                'cycle_wait_ticks': self.cycle_wait_ticks, 'cycle_wait_s': self.cycle_wait_s,
                'cycle_waits_exceeded': self.cycle_waits_exceeded}
