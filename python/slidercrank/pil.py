"""Processor in the loop: the controller runs on a target, the plant here.

``sc.simulate(..., target=sc.Target.qemu())`` runs the firmware's ``pil`` binary (the tuned
f32 observer + hybrid, ``firmware/src/bin/pil.rs``) on QEMU's MPS2-AN386 board (Cortex-M4F)
while the Rust closed-loop runner integrates the plant; ``Target.serial(port, baudrate)``
does the same with a board on a serial port, and ``Target.host()`` runs the same f32
controller in this process (the run a target's must equal bit for bit). Host and target
exchange one framed request and reply per sample (``docs/pil.md``); the handshake compares
the target's configuration hash with the one the scenario's controller has, so a firmware
built from another configuration is refused before any sample.

Everything else of the run is the simulator's: references, disturbances, noise, sensor
faults, ``delay``, ``simulate_many``. The result is a :class:`PilResult`, a
:class:`~slidercrank.SimulationResult` with :attr:`PilResult.step_cost`, the target's cost
of every step. The target does not report its observer's estimates: ``q_hat`` and ``qd_hat``
are NaN (and so are the metrics of the observer's error).

>>> import slidercrank as sc
>>> res = sc.simulate("hybrid", t_final=0.2, target=sc.Target.host())
>>> res.completed, res.step_cost.unit
(True, '')
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from slidercrank import _native

# FloatArray, SRWNN: the annotations of PilResult's inherited fields are resolved in this
# module (pdoc evaluates them here).
from slidercrank.network import SRWNN  # noqa: F401
from slidercrank.simulate import FloatArray, Scenario, SimulationResult, _result  # noqa: F401

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "ELF_ENV",
    "QEMU",
    "QEMU_INSTRUCTIONS_PER_TICK",
    "PilResult",
    "StepCost",
    "Target",
    "TargetError",
    "default_elf",
    "qemu_serial",
]

#: The QEMU system emulator the targets need.
QEMU = "qemu-system-arm"
#: The environment variable that names the firmware's ``pil`` ELF.
ELF_ENV = "SLIDERCRANK_PIL_ELF"
#: Instructions per SysTick tick under QEMU with ``-icount shift=0`` (one instruction per
#: nanosecond of virtual time, the MPS2 boards' 25 MHz clock).
QEMU_INSTRUCTIONS_PER_TICK = 40
#: The failure of a target: the link, the handshake (another protocol version or controller
#: configuration), the replies.
TargetError = _native.TargetError

# Where `make firmware` (firmware/check.sh) keeps the built binary, from the repository root.
_CHECKED_ELF = Path("firmware/target/thumbv7em-none-eabihf/checked/pil")
_HOW_TO_BUILD = (
    "build it with `make firmware` (firmware/check.sh; it installs QEMU and the ARM tools "
    f"where it can and keeps the binary at {_CHECKED_ELF}), then pass elf= or set {ELF_ENV}"
)
# The QEMU command line of the board (the pty variant replaces the chardev).
_BOARD = (
    "-machine", "mps2-an386", "-cpu", "cortex-m4", "-display", "none", "-monitor", "none",
    "-icount", "shift=0", "-semihosting-config", "enable=on,target=native",
)  # fmt: skip


def default_elf() -> Path | None:
    """The firmware's ``pil`` binary: ``$SLIDERCRANK_PIL_ELF``, else the one ``make firmware``
    keeps in the source tree of this package (``None`` when neither exists)."""
    env = os.environ.get(ELF_ENV)
    if env:
        return Path(env)
    p = Path(__file__).resolve().parents[2] / _CHECKED_ELF
    return p if p.is_file() else None


def _need_qemu() -> None:
    if shutil.which(QEMU) is None:
        raise FileNotFoundError(
            f"{QEMU} is not on the PATH: install QEMU's ARM system emulator (Debian/Ubuntu: "
            "apt-get install qemu-system-arm; `make firmware` installs it when run as root)"
        )


def _elf(elf: str | os.PathLike[str] | None) -> Path:
    if elf is not None and not isinstance(elf, (str, os.PathLike)):
        raise TypeError(f"elf must be a path or None, got {type(elf).__name__}")
    p = default_elf() if elf is None else Path(elf)
    if p is None:
        raise FileNotFoundError(f"the firmware's pil binary was not found: {_HOW_TO_BUILD}")
    if not p.is_file():
        raise FileNotFoundError(f"elf {str(p)!r} is not a file: {_HOW_TO_BUILD}")
    return p


@dataclass(frozen=True)
class Target:
    """Where the controller of a processor-in-the-loop run runs. Make one with
    :meth:`qemu`, :meth:`serial` or :meth:`host`.

    ``kind`` is ``"qemu"``, ``"serial"`` or ``"host"``; ``elf`` the firmware binary (QEMU);
    ``port``, ``baudrate`` and ``timeout`` (s, the longest wait for a reply byte) the serial
    port; a step's cost is reported in SysTick ticks, ``per_tick`` units of ``unit`` each.
    """

    kind: str
    elf: Path | None = None
    port: str | None = None
    baudrate: int = 115200
    timeout: float = 2.0
    unit: str = ""
    per_tick: int = 1

    @classmethod
    def qemu(cls, elf: str | os.PathLike[str] | None = None) -> Target:
        """The firmware's ``pil`` binary under QEMU (MPS2-AN386, Cortex-M4F; UART0 on a Unix
        socket; one QEMU process per run). ``elf``: the binary (default
        :func:`default_elf`). Raises ``FileNotFoundError`` (saying how to get it) when QEMU
        or the binary is missing. Step costs are instructions, to within 40 (one SysTick
        tick)."""
        _need_qemu()
        return cls("qemu", elf=_elf(elf), unit="instructions", per_tick=QEMU_INSTRUCTIONS_PER_TICK)

    @classmethod
    def serial(
        cls,
        port: str,
        baudrate: int = 115200,
        *,
        timeout: float = 2.0,
        unit: str = "cycles",
        per_tick: int = 1,
    ) -> Target:
        """A board on the serial port ``port`` (``/dev/ttyACM0``, a pty, ...), opened with
        pyserial in raw mode (8N1, no flow control) at ``baudrate``; a reply byte not there
        within ``timeout`` s fails the run with :class:`TargetError`. The board's SysTick runs
        on the core clock, so a tick is a cycle (``unit``, ``per_tick``: how to read a tick
        on another clock). Needs pyserial (``pip install 'slidercrank[pil]'``)."""
        if not isinstance(port, (str, os.PathLike)):
            raise TypeError(f"port must be a path, got {type(port).__name__}")
        if isinstance(baudrate, bool) or not isinstance(baudrate, int):
            raise TypeError(f"baudrate must be an integer, got {type(baudrate).__name__}")
        if baudrate <= 0:
            raise ValueError(f"baudrate must be > 0, got {baudrate}")
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)):
            raise TypeError(f"timeout must be a number, got {type(timeout).__name__}")
        if not 0.1 <= timeout <= 25.5:
            raise ValueError(f"timeout must be in [0.1, 25.5] s, got {timeout}")
        if isinstance(per_tick, bool) or not isinstance(per_tick, int) or per_tick <= 0:
            raise ValueError(f"per_tick must be a positive integer, got {per_tick!r}")
        return cls(
            "serial",
            port=os.fspath(port),
            baudrate=baudrate,
            timeout=float(timeout),
            unit=str(unit),
            per_tick=per_tick,
        )

    @classmethod
    def host(cls) -> Target:
        """The firmware's f32 controller in this process, through the same runner: the host's
        f32 run that a target's run equals bit for bit (step costs are not measured: 0)."""
        return cls("host")


@dataclass(frozen=True, eq=False)
class StepCost:
    """The target's cost of every controller step of a run, measured in the loop.

    ``ticks`` are SysTick ticks per sample; ``counts = ticks * per_tick`` in ``unit``
    (``"instructions"`` under QEMU, to within one tick; ``"cycles"`` on a board).
    """

    ticks: NDArray[np.int64]
    unit: str
    per_tick: int

    @property
    def counts(self) -> NDArray[np.int64]:
        """The cost of each step, in :attr:`unit`."""
        return self.ticks * self.per_tick

    @property
    def min(self) -> int:
        """The cheapest step."""
        return int(self.counts.min()) if self.ticks.size else 0

    @property
    def median(self) -> float:
        """The median step."""
        return float(np.median(self.counts)) if self.ticks.size else 0.0

    @property
    def max(self) -> int:
        """The dearest step."""
        return int(self.counts.max()) if self.ticks.size else 0

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StepCost):
            return NotImplemented
        return (
            np.array_equal(self.ticks, other.ticks)
            and self.unit == other.unit
            and self.per_tick == other.per_tick
        )

    __hash__ = None  # type: ignore[assignment]

    def __str__(self) -> str:
        return (
            f"{self.ticks.size} steps: min {self.min}, median {self.median:g}, max {self.max} "
            f"{self.unit} (one tick = {self.per_tick})"
        )


@dataclass(eq=False, repr=False)
class PilResult(SimulationResult):
    """A :class:`~slidercrank.SimulationResult` of a processor-in-the-loop run, with the
    target's cost of every step (:attr:`step_cost`) and the target it ran on."""

    step_cost: StepCost | None = None
    target: Target | None = None

    def plot_step_cost(self, ax: Axes | None = None, bins: int = 50) -> Axes:
        """A histogram of :attr:`step_cost` (new figure when ``ax`` is None), with the min,
        median and max marked; returns the axes."""
        import matplotlib.pyplot as plt

        cost = self.step_cost
        if cost is None or cost.ticks.size == 0:
            raise ValueError("the run has no step cost to plot")
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.5))
        ax.hist(cost.counts, bins=bins, color="tab:blue")
        for x, what, style in ((cost.min, "min", ":"), (cost.median, "median", "-"),
                               (cost.max, "max", "--")):  # fmt: skip
            ax.axvline(x, color="k", ls=style, lw=1, label=f"{what} {x:g}")
        where = self.target.kind if self.target is not None else "target"
        ax.set_xlabel(f"controller step, {cost.unit} (one tick = {cost.per_tick})")
        ax.set_ylabel("samples")
        ax.set_title(f"Step cost on the {where} ({cost.ticks.size} samples)")
        ax.legend(fontsize="small")
        return ax


def _open_serial(target: Target) -> Any:
    """The port of ``target`` opened with pyserial in raw mode, a reply byte awaited at most
    ``timeout`` (the tty's VMIN = 0, VTIME = timeout, so a read from Rust returns empty)."""
    try:
        import serial
    except ImportError:
        raise ImportError("Target.serial needs pyserial: pip install 'slidercrank[pil]'") from None
    import termios

    port = serial.Serial(target.port, target.baudrate, timeout=target.timeout)
    fd = port.fileno()
    attrs = termios.tcgetattr(fd)
    attrs[6][termios.VMIN] = 0
    attrs[6][termios.VTIME] = max(1, min(255, round(target.timeout * 10)))
    termios.tcsetattr(fd, termios.TCSANOW, attrs)
    port.reset_input_buffer()
    return port


def run(target: Target, scenario: Scenario | Mapping[str, Any]) -> PilResult:
    """Runs ``scenario`` (a :class:`~slidercrank.Scenario`, or its native spec dict) with its
    controller on ``target``; :func:`slidercrank.simulate` with ``target=`` calls this."""
    if not isinstance(target, Target):
        raise TypeError(
            "target must be an sc.Target (Target.qemu(), Target.serial(port), Target.host()), "
            f"got {type(target).__name__}"
        )
    sc = scenario._spec() if isinstance(scenario, Scenario) else dict(scenario)
    if target.kind == "host":
        d, ticks = _native.pil_run(sc, "host")
    elif target.kind == "qemu":
        _need_qemu()
        elf = _elf(target.elf)
        with tempfile.TemporaryDirectory(prefix="slidercrank-pil-") as tmp:
            d, ticks = _native.pil_run(
                sc, "qemu", elf=str(elf), socket=str(Path(tmp) / "uart0.sock")
            )
    elif target.kind == "serial":
        port = _open_serial(target)
        try:
            d, ticks = _native.pil_run(sc, "fd", fd=port.fileno())
        finally:
            port.close()
    else:
        raise ValueError(f"target.kind must be 'qemu', 'serial' or 'host', got {target.kind!r}")
    base = _result(d)
    values = {f.name: getattr(base, f.name) for f in fields(base)}
    cost = StepCost(np.asarray(ticks, dtype=np.int64), target.unit, target.per_tick)
    return PilResult(**values, step_cost=cost, target=target)


@contextlib.contextmanager
def qemu_serial(
    elf: str | os.PathLike[str] | None = None, *, timeout: float = 10.0
) -> Iterator[Target]:
    """The firmware's ``pil`` binary under QEMU with its UART0 on a pseudo-terminal
    (``-serial pty``), as a :meth:`Target.serial`: the code path of a real board's serial
    port, without a board. QEMU runs until the ``with`` block ends.

    >>> import slidercrank as sc
    >>> with sc.pil.qemu_serial() as target:  # doctest: +SKIP
    ...     res = sc.simulate("hybrid", t_final=0.1, target=target)
    """
    _need_qemu()
    cmd = [QEMU, *_BOARD, "-serial", "pty", "-kernel", str(_elf(elf))]
    proc = subprocess.Popen(
        cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        path = None
        seen: list[str] = []
        deadline = time.monotonic() + 30.0
        assert proc.stdout is not None
        while path is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            seen.append(line.strip())
            m = re.search(r"char device redirected to (\S+)", line)
            if m:
                path = m.group(1)
        if path is None:
            raise TargetError(f"QEMU printed no pty path: {' | '.join(seen)}")
        yield Target.serial(
            path, 115200, timeout=timeout, unit="instructions", per_tick=QEMU_INSTRUCTIONS_PER_TICK
        )
    finally:
        proc.kill()
        proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()
