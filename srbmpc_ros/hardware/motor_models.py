"""Motor models behind the drive emulators (motor side: rad, rad/s, N m, s).

The emulators call `step(torque_nm, dt_s)` once per drive cycle and read `position_rad`,
`velocity_radps`. `ExternalMotor` lets an outside physics model (e.g. a PyBullet joint) own
the state: it reports the torque it was commanded and takes its state from a callback or a
setter.
"""
import threading
from typing import Callable, Optional, Tuple


class SimpleMotor:
    """Rigid rotor: J dw/dt = tau - b w (semi-implicit Euler). J kg m^2, b N m s/rad."""

    def __init__(self, inertia_kgm2: float = 0.002, friction_nms: float = 0.01,
                 position_rad: float = 0.0, velocity_radps: float = 0.0):
        self.inertia_kgm2, self.friction_nms = inertia_kgm2, friction_nms
        self.position_rad, self.velocity_radps = position_rad, velocity_radps
        self.commanded_torque_nm = 0.0

    def step(self, torque_nm: float, dt_s: float) -> None:
        self.commanded_torque_nm = torque_nm
        accel = (torque_nm - self.friction_nms * self.velocity_radps) / self.inertia_kgm2
        self.velocity_radps += accel * dt_s
        self.position_rad += self.velocity_radps * dt_s


class ExternalMotor:
    """State owned outside: `state_fn() -> (position_rad, velocity_radps)` or `set_state`.

    `commanded_torque_nm` is the latest torque the drive applied (motor side); `on_torque`
    (optional) is called with it each drive cycle, e.g. to apply it in a physics engine.
    """

    def __init__(self, state_fn: Optional[Callable[[], Tuple[float, float]]] = None,
                 on_torque: Optional[Callable[[float], None]] = None,
                 position_rad: float = 0.0, velocity_radps: float = 0.0):
        self._state_fn, self._on_torque = state_fn, on_torque
        self._lock = threading.Lock()
        self._position_rad, self._velocity_radps = position_rad, velocity_radps
        self.commanded_torque_nm = 0.0

    def set_state(self, position_rad: float, velocity_radps: float) -> None:
        with self._lock:
            self._position_rad, self._velocity_radps = position_rad, velocity_radps

    def _state(self) -> Tuple[float, float]:
        if self._state_fn is not None:
            return self._state_fn()
        with self._lock:
            return self._position_rad, self._velocity_radps

    @property
    def position_rad(self) -> float:
        return self._state()[0]

    @property
    def velocity_radps(self) -> float:
        return self._state()[1]

    def step(self, torque_nm: float, dt_s: float) -> None:
        self.commanded_torque_nm = torque_nm
        if self._on_torque is not None:
            self._on_torque(torque_nm)
