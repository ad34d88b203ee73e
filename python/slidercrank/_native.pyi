# Type stubs of the Rust extension module slidercrank._native (crates/slidercrank-py).
# Checked against the built module by `python -m mypy.stubtest slidercrank._native` (make test).
# One section per binding file (mechanism.rs, simulation.rs, network.rs): keep them apart.

from collections.abc import Callable, Sequence
from typing import Any, NoReturn, Self, final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import disjoint_base

__version__: str
# PyO3 fills __all__ with everything the module registers; each section below adds its names
# (stubtest checks that the lists agree).
__all__ = ["__version__"]

# ---------------------------------------------------------------------------------------------
# mechanism.rs: the mechanism model
# ---------------------------------------------------------------------------------------------

__all__ += ["SliderCrank", "_slider_crank_from_params"]

@final
class SliderCrank:
    """The slider-crank mechanism in the paper's coordinates q = (theta1, theta2, theta3, a)."""

    def __new__(
        cls,
        *,
        m1: float | None = None,
        m2: float | None = None,
        m3: float | None = None,
        l1: float | None = None,
        l2: float | None = None,
        lc1: float | None = None,
        lc2: float | None = None,
        izz1: float | None = None,
        izz2: float | None = None,
        izz3: float | None = None,
        gravity: float | None = None,
    ) -> SliderCrank: ...
    def replace(
        self,
        *,
        m1: float | None = None,
        m2: float | None = None,
        m3: float | None = None,
        l1: float | None = None,
        l2: float | None = None,
        lc1: float | None = None,
        lc2: float | None = None,
        izz1: float | None = None,
        izz2: float | None = None,
        izz3: float | None = None,
        gravity: float | None = None,
    ) -> SliderCrank: ...
    def scaled_inertia(self, factor: float) -> SliderCrank: ...
    @property
    def m1(self) -> float: ...
    @property
    def m2(self) -> float: ...
    @property
    def m3(self) -> float: ...
    @property
    def l1(self) -> float: ...
    @property
    def l2(self) -> float: ...
    @property
    def lc1(self) -> float: ...
    @property
    def lc2(self) -> float: ...
    @property
    def izz1(self) -> float: ...
    @property
    def izz2(self) -> float: ...
    @property
    def izz3(self) -> float: ...
    @property
    def gravity(self) -> float: ...
    @property
    def stroke(self) -> float: ...
    def params(self) -> dict[str, float]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __hash__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, tuple[list[float]]]: ...
    def kinematics(self, theta1: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    def kinematics_second(self, theta1: float) -> NDArray[np.float64]: ...
    def slider_position(self, theta1: float) -> float: ...
    def theta_from_slider(self, a: float, upper: bool = True) -> float: ...
    def mass_matrix(self, q: ArrayLike) -> NDArray[np.float64]: ...
    def coriolis(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]: ...
    def gravity_vector(self, q: ArrayLike) -> NDArray[np.float64]: ...
    def potential_energy(self, q: ArrayLike) -> float: ...
    def constraints(self, q: ArrayLike) -> NDArray[np.float64]: ...
    def constraint_jacobian(self, q: ArrayLike) -> NDArray[np.float64]: ...
    def constraint_bias(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]: ...
    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, force: float
    ) -> NDArray[np.float64]: ...
    def energy(self, q: ArrayLike, qd: ArrayLike) -> float: ...
    def reduced(self, theta1: float) -> dict[str, float]: ...
    def reduced_acceleration(
        self, theta1: float, omega: float, force: float, tau: float = 0.0
    ) -> float: ...
    def as_iosys(self, name: str | None = None) -> Any: ...

def _slider_crank_from_params(values: list[float]) -> SliderCrank: ...

# ---------------------------------------------------------------------------------------------
# simulation.rs: open loop
# ---------------------------------------------------------------------------------------------

__all__ += ["default_initial_state", "open_loop"]

def open_loop(
    force: ArrayLike,
    dt: float,
    mech: SliderCrank | None = None,
    theta0: float | None = None,
    omega0: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    *,
    friction: float = 0.0,
    load_torque: ArrayLike | None = None,
    max_steps: int = 100000,
    coulomb: float = 0.0,
    coulomb_band: float | None = None,
    disturbance_force: ArrayLike | None = None,
) -> dict[str, Any]: ...
def default_initial_state(mech: SliderCrank | None = None) -> tuple[float, float]: ...

# ---------------------------------------------------------------------------------------------
# network.rs: the SRWNN
# ---------------------------------------------------------------------------------------------

__all__ += [
    "SRWNN",
    "SRWNN_SUPPORTED_N_INPUTS",
    "SRWNN_SUPPORTED_N_WAVELONS",
    "hybrid_normalization",
    "hybrid_teacher_data",
    "train_srwnn",
]

SRWNN_SUPPORTED_N_INPUTS: str
SRWNN_SUPPORTED_N_WAVELONS: str

@final
class SRWNN:
    """Self-recurrent wavelet neural network (f64); flat weights [a_k, m_jk, d_jk, theta_jk, w_j]."""

    def __new__(
        cls,
        n_inputs: int,
        n_wavelons: int,
        *,
        seed: int = 0,
        weights: ArrayLike | None = None,
        d_min: float = 0.001,
        sensitivity_limit: float = 100000000.0,
    ) -> SRWNN: ...
    @staticmethod
    def paper() -> SRWNN: ...
    @staticmethod
    def tuned() -> SRWNN: ...
    def to_bytes(self, dtype: str = "f64") -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes | bytearray | memoryview) -> SRWNN: ...
    def to_rust(self, name: str, dtype: str = "f64") -> str: ...
    @property
    def input_spec(self) -> dict[str, Any] | None: ...
    def with_input_spec(
        self,
        features: list[str] | None,
        offset: list[float] | None,
        scale: list[float] | None,
        output_scale: float | None,
    ) -> SRWNN: ...
    @property
    def n_inputs(self) -> int: ...
    @property
    def n_wavelons(self) -> int: ...
    @property
    def n_weights(self) -> int: ...
    @property
    def d_min(self) -> float: ...
    @property
    def sensitivity_limit(self) -> float: ...
    @property
    def weights(self) -> NDArray[np.float64]: ...
    @weights.setter
    def weights(self, value: ArrayLike) -> None: ...
    @property
    def memory(self) -> NDArray[np.float64]: ...
    @property
    def sensitivities(self) -> NDArray[np.float64]: ...
    @property
    def sensitivity_clips(self) -> int: ...
    def set_state(self, memory: ArrayLike, sensitivities: ArrayLike) -> None: ...
    def reset(self) -> None: ...
    def run(self, x: ArrayLike) -> NDArray[np.float64]: ...
    def gradient(
        self, x_n: ArrayLike, mode: str = "exact"
    ) -> tuple[float, NDArray[np.float64]]: ...
    def evaluate(self, x: Any, y_target: Any) -> float: ...
    def copy(self) -> SRWNN: ...
    def __copy__(self) -> SRWNN: ...
    def __deepcopy__(self, _memo: Any) -> SRWNN: ...

def train_srwnn(
    net: SRWNN,
    x: Any,
    y_target: Any,
    *,
    epochs: int = 200,
    lr: float | dict[str, float] | None = None,
    mode: str = "exact",
    optimizer: str = "sgd",
    momentum: float = 0.9,
    beta1: float = 0.9,
    beta2: float = 0.999,
    eps: float = 1e-08,
    shuffle: bool = True,
    seed: int = 0,
    callback: Any | None = None,
) -> NDArray[np.float64]: ...
def hybrid_teacher_data(
    *,
    mech: SliderCrank | None = None,
    reference: Sine | PointToPoint | MultiSine | SampledReference | list[Any] | None = None,
    inputs: str = "tuned",
    runs: int = 8,
    t_final: float = 5.0,
    dt: float = 0.001,
    inertia_range: tuple[float, float] = ...,
    noise_std: ArrayLike | None = None,
    observer: bool = True,
    theta0_offset: float = 0.1,
    omega0_offset: float = 0.5,
    kp: float = 400.0,
    kv: float = 40.0,
    delta: float = 0.02,
    force_limit: float = 200.0,
    seed: int = 0,
    record: bool = False,
    input_spec: dict[str, Any] | None = None,
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], dict[str, Any] | None
]: ...
def hybrid_normalization(
    mech: SliderCrank | None = None,
    *,
    omega: float = 2.5133,
    force_limit: float = 40.0,
    error_fraction: float = ...,
    error_rate: float = 10.0,
) -> dict[str, Any]: ...

# ---------------------------------------------------------------------------------------------
# closed_loop.rs: closed-loop runs
# ---------------------------------------------------------------------------------------------

__all__ += [
    "closed_loop_batch",
    "closed_loop_check",
    "closed_loop_defaults",
    "closed_loop_schema",
    "design_config",
]

def closed_loop_batch(scenarios: Sequence[Scenario | dict[str, Any]]) -> list[dict[str, Any]]: ...
def closed_loop_schema() -> dict[str, Any]: ...
def closed_loop_check(
    kind: str,
    settings: Any,
    *,
    preset: str | None = None,
    network: bytes | None = None,
) -> None: ...
def closed_loop_defaults() -> dict[str, Any]: ...
def design_config(
    settings: Any,
    *,
    network: bytes,
    nominal: SliderCrank,
    force_limit: float,
) -> dict[str, Any]: ...

# ---------------------------------------------------------------------------------------------
# scenario.rs: one run's settings, parsed once
# ---------------------------------------------------------------------------------------------

__all__ += ["Scenario"]

@disjoint_base
class Scenario:
    def __new__(cls, spec: dict[str, Any], keywords: dict[str, Any] | None = None) -> Self: ...
    def to_dict(self) -> dict[str, Any]: ...
    def _spec(self) -> dict[str, Any]: ...
    @property
    def label(self) -> str: ...
    @property
    def controller(self) -> str: ...
    @property
    def preset(self) -> str: ...
    @property
    def t_final(self) -> float: ...
    @property
    def dt(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...

# ---------------------------------------------------------------------------------------------
# batch.rs: batches of closed loops (threads, progress, Ctrl-C, per-scenario failures)
# ---------------------------------------------------------------------------------------------

__all__ += ["closed_loop_batch_check", "closed_loop_batch_memory", "closed_loop_batch_run"]

def closed_loop_batch_run(
    scenarios: Sequence[Scenario | dict[str, Any]],
    *,
    threads: int | None = None,
    progress: Callable[[int], object] | None = None,
    first_index: int = 0,
) -> list[dict[str, Any] | BaseException]: ...
def closed_loop_batch_memory(
    scenarios: Sequence[Scenario | dict[str, Any]],
    *,
    group: int | None = None,
    remote: bool = False,
) -> int: ...
def closed_loop_batch_check(
    scenarios: Sequence[Scenario | dict[str, Any]], first_index: int = 0
) -> None: ...

# ---------------------------------------------------------------------------------------------
# reference.rs: slider references
# ---------------------------------------------------------------------------------------------

__all__ += [
    "MultiSine",
    "PointToPoint",
    "SampledReference",
    "Sine",
    "_sampled_reference_from_grid",
]

@final
class Sine:
    """a_d(t) = offset + amplitude sin(omega t) (m; the default is the paper's)."""

    def __new__(
        cls, offset: float = 0.3, amplitude: float = 0.3, omega: float = 2.5133
    ) -> Sine: ...
    @property
    def offset(self) -> float: ...
    @property
    def amplitude(self) -> float: ...
    @property
    def omega(self) -> float: ...
    def sample(
        self, t: ArrayLike, mech: SliderCrank | None = None
    ) -> dict[str, NDArray[np.float64]]: ...
    def validate(self, mech: SliderCrank | None = None) -> None: ...
    def initial_state(self, mech: SliderCrank | None = None) -> tuple[float, float]: ...
    @property
    def peak_speed(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs__(self) -> tuple[float, float, float]: ...

@final
class PointToPoint:
    """Rest-to-rest minimum-jerk (quintic) move from start to end (m)."""

    def __new__(
        cls, *, start: float, end: float, t_start: float = 0.0, duration: float
    ) -> PointToPoint: ...
    @property
    def start(self) -> float: ...
    @property
    def end(self) -> float: ...
    @property
    def t_start(self) -> float: ...
    @property
    def duration(self) -> float: ...
    def sample(
        self, t: ArrayLike, mech: SliderCrank | None = None
    ) -> dict[str, NDArray[np.float64]]: ...
    def validate(self, mech: SliderCrank | None = None) -> None: ...
    def initial_state(self, mech: SliderCrank | None = None) -> tuple[float, float]: ...
    @property
    def peak_speed(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, float]]: ...

@final
class MultiSine:
    """a_d(t) = offset + sum_i amplitudes[i] sin(omegas[i] t + phases[i]) (m)."""

    def __new__(
        cls,
        *,
        offset: float,
        amplitudes: ArrayLike,
        omegas: ArrayLike,
        phases: ArrayLike | None = None,
    ) -> MultiSine: ...
    @property
    def offset(self) -> float: ...
    @property
    def amplitudes(self) -> list[float]: ...
    @property
    def omegas(self) -> list[float]: ...
    @property
    def phases(self) -> list[float]: ...
    def sample(
        self, t: ArrayLike, mech: SliderCrank | None = None
    ) -> dict[str, NDArray[np.float64]]: ...
    def validate(self, mech: SliderCrank | None = None) -> None: ...
    def initial_state(self, mech: SliderCrank | None = None) -> tuple[float, float]: ...
    @property
    def peak_speed(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, Any]]: ...

@final
class SampledReference:
    """Slider positions a (m) on a uniform time grid t (s), quintic Hermite interpolation."""

    def __new__(cls, t: ArrayLike, a: ArrayLike) -> SampledReference: ...
    @property
    def t(self) -> list[float]: ...
    @property
    def a(self) -> list[float]: ...
    def sample(
        self, t: ArrayLike, mech: SliderCrank | None = None
    ) -> dict[str, NDArray[np.float64]]: ...
    def validate(self, mech: SliderCrank | None = None) -> None: ...
    def initial_state(self, mech: SliderCrank | None = None) -> tuple[float, float]: ...
    @property
    def peak_speed(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __reduce__(self) -> tuple[Any, tuple[float, float, list[float]]]: ...

def _sampled_reference_from_grid(t0: float, dt: float, a: list[float]) -> SampledReference: ...

# ---------------------------------------------------------------------------------------------
# controller.rs: a controller and the plant, stepped one sample at a time
# ---------------------------------------------------------------------------------------------

__all__ += ["Controller", "ControllerStep", "Plant"]

@final
class ControllerStep:
    """One sample of a Controller: the force, its parts, the fault, the observer's estimate."""

    @property
    def t(self) -> float: ...
    @property
    def force(self) -> float: ...
    @property
    def u_smc(self) -> float: ...
    @property
    def u_nn(self) -> float: ...
    @property
    def e4(self) -> float: ...
    @property
    def s4(self) -> float: ...
    @property
    def weight_norm(self) -> float: ...
    @property
    def saturated(self) -> bool: ...
    @property
    def fault(self) -> int: ...
    @property
    def fault_name(self) -> str: ...
    @property
    def q_hat(self) -> NDArray[np.float64]: ...
    @property
    def qd_hat(self) -> NDArray[np.float64]: ...

@disjoint_base
class Controller:
    """The native controller behind slidercrank.Controller (the spec already parsed)."""

    def __new__(
        cls,
        kind: str,
        preset: str,
        overrides: dict[str, float | bool | str],
        network: bytes | None = None,
        dt: float | None = None,
        nominal: SliderCrank | None = None,
        force_limit: float | None = None,
    ) -> Self: ...
    def step(
        self,
        measurement: ArrayLike,
        reference_sample: Sine | PointToPoint | MultiSine | SampledReference | ArrayLike,
        t: float | None = None,
        *,
        qd: ArrayLike | None = None,
        commit: bool = True,
    ) -> ControllerStep: ...
    def reset(self, q0: ArrayLike | None = None, qd0: ArrayLike | None = None) -> None: ...
    def network(self) -> SRWNN | None: ...
    @property
    def dt(self) -> float: ...
    @property
    def kind(self) -> str: ...
    @property
    def preset(self) -> str: ...
    @property
    def overrides(self) -> dict[str, float]: ...
    @property
    def force_limit(self) -> float | None: ...
    @property
    def nominal(self) -> SliderCrank: ...
    @property
    def samples(self) -> int: ...
    def __reduce__(self) -> NoReturn: ...

@final
class Plant:
    """The true plant of a closed loop stepped one controller sample at a time."""

    def __new__(
        cls,
        plant: SliderCrank | None = None,
        dt: float | None = None,
        *,
        reference: Sine | PointToPoint | MultiSine | SampledReference | None = None,
        theta0: float | None = None,
        omega0: float | None = None,
        friction: float = 0.0,
        coulomb: float = 0.0,
        coulomb_band: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> Plant: ...
    def step(
        self, force: float, load_torque: float = 0.0, disturbance_force: float = 0.0
    ) -> None: ...
    @property
    def q(self) -> NDArray[np.float64]: ...
    @property
    def qd(self) -> NDArray[np.float64]: ...
    @property
    def t(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def samples(self) -> int: ...
    @property
    def plant(self) -> SliderCrank: ...

# pil.rs: processor in the loop (the controller on a target, the plant here)
# ---------------------------------------------------------------------------------------------

__all__ += ["TargetError", "pil_firmware_hash", "pil_run"]

class TargetError(RuntimeError):
    """A processor-in-the-loop target failed: the link, the handshake or the replies."""

def pil_run(
    scenario_dict: dict[str, Any],
    link: str,
    *,
    elf: str | None = None,
    socket: str | None = None,
    fd: int | None = None,
) -> tuple[dict[str, Any], list[int]]: ...
def pil_firmware_hash() -> int: ...
