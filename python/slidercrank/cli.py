"""The ``slidercrank`` command line (also ``python -m slidercrank``).

Sub-commands:

* ``slidercrank demo [--out results]``: a short open-loop run of the plant; prints a summary
  and writes ``open_loop.png`` to the output folder.
* ``slidercrank reproduce [--preset tuned|paper|both] [--out results] [--t-final 10]``: the
  paper's numerical example (figures 4-7, metrics.csv and metrics.md with one row per
  (preset, plant, controller), targets), see :mod:`slidercrank.reproduce`.
* ``slidercrank train-hybrid --out PATH [--seed 20261216] [--epochs 40] ...``: trains the tuned
  hybrid's network on the reference family (:func:`slidercrank.training.train_hybrid`) and
  writes it as the Rust constant of ``crates/slidercrank-control/src/hybrid/tuned_weights.rs``
  (the generator of the shipped weights; recipe in ``docs/tuning.md``).
* ``slidercrank design mech.toml --out DIR [--budget N] [--quiet]``: designs, tunes with equal
  budget and compares every controller for the mechanism of the file; writes the network
  blobs, a Rust source, a C header, a report with figures (:mod:`slidercrank.design`).

* ``slidercrank pil [--elf PATH | --port PORT [--baudrate N]] [--t-final 1] [--delay 0]
  [--compare] [--plot PATH]``: processor in the loop, the firmware's controller under QEMU (or
  on a board's serial port) closing the loop with the simulated plant; prints the run's
  metrics and the cost of its steps (:mod:`slidercrank.pil`).

Each sub-command is one ``_add_<name>(subparsers)`` function that registers its parser and
sets ``func`` to the function that runs it (returning the exit status).
"""

from __future__ import annotations

import argparse
import inspect
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from slidercrank.mechanism import OpenLoopResult, SliderCrank, open_loop
from slidercrank.reproduce import PLANT_TEXT

__all__ = ["build_parser", "main", "run_demo"]

#: Angular frequency of the paper's slider reference a_d(t) = 0.3 sin(2.5133 t) + 0.3, rad/s.
PAPER_OMEGA = 2.5133


def run_demo(
    out_dir: Path,
    *,
    t_final: float = 10.0,
    dt: float = 1e-3,
    force_amplitude: float = 5.0,
    friction: float = 0.0,
    quiet: bool = False,
) -> OpenLoopResult:
    """The open-loop demo: the plant from the spec's initial state under a sinusoidal force.

    ``F1(t) = force_amplitude * sin(2.5133 t)``, held for ``dt`` each, for ``t_final``.
    Prints a summary (unless ``quiet``), writes ``open_loop.png`` to ``out_dir`` and returns
    the result.

    Parameters
    ----------
    out_dir : pathlib.Path
        Folder for ``open_loop.png`` (created if missing).
    t_final : float
        Duration, s (> 0).
    dt : float
        Sample time, s, in (0, t_final].
    force_amplitude : float
        Amplitude of the force, N.
    friction : float
        Viscous friction on the crank, N m s/rad (>= 0).
    quiet : bool
        Print nothing.

    Returns
    -------
    OpenLoopResult
        The run.

    Raises
    ------
    ValueError
        For a bad ``t_final``, ``dt`` or ``friction`` (named in the message).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from slidercrank.cli import run_demo
    >>> res = run_demo(Path(tempfile.mkdtemp()), t_final=0.1, quiet=True)
    >>> res.force.shape
    (100,)
    """
    if not (math.isfinite(t_final) and t_final > 0):
        raise ValueError(f"t_final must be positive, got {t_final}")
    if not (math.isfinite(dt) and 0 < dt <= t_final):
        raise ValueError(f"dt must be in (0, t_final], got {dt}")
    n = round(t_final / dt)
    t = np.arange(n) * dt
    force = force_amplitude * np.sin(PAPER_OMEGA * t)
    mech = SliderCrank()

    start = time.perf_counter()
    res = open_loop(force, dt, mech, friction=friction)
    elapsed = time.perf_counter() - start

    out_dir.mkdir(parents=True, exist_ok=True)
    png = out_dir / "open_loop.png"
    _plot_demo(res, png)

    if not quiet:
        turns = (res.theta[-1] - res.theta[0]) / (2.0 * math.pi)
        residual = float(np.max(np.abs(res.energy_residual)))
        lines = [
            f"slidercrank open-loop demo: {n} samples of {dt * 1e3:g} ms "
            f"(t = 0 .. {res.t[-1]:g} s), F1(t) = {force_amplitude:g} sin({PAPER_OMEGA} t) N, "
            f"friction {friction:g} N m s/rad",
            f"  mechanism       {mech!r}",
            f"  initial state   theta1 = {res.theta[0]:.6f} rad, omega = {res.omega[0]:.6f} rad/s"
            f"  (a = {res.a[0]:.6f} m, da/dt = {res.slider_velocity[0]:.6f} m/s)",
            f"  final state     theta1 = {res.theta[-1]:.6f} rad, omega = {res.omega[-1]:.6f} rad/s"
            f"  (a = {res.a[-1]:.6f} m)",
            f"  crank turns     {turns:+.3f} ({'clockwise' if turns < 0 else 'counter-clockwise'})",
            f"  slider range    [{res.a.min():.6f}, {res.a.max():.6f}] m "
            f"(stroke {mech.stroke:g} m)",
            f"  energy          E(0) = {res.energy[0]:.9f} J, E(T) = {res.energy[-1]:.9f} J, "
            f"work of F1 = {res.work[-1]:.9f} J",
            f"  energy balance  max |E - E(0) - W| = {residual:.3e} J",
            f"  integrator      {res.stats['accepted']} accepted / {res.stats['rejected']} "
            f"rejected steps, {res.stats['rhs_evals']} right-hand-side evaluations",
            f"  wall time       {elapsed * 1e3:.2f} ms for the run (Python call included)",
            f"  plot            {png}",
        ]
        print("\n".join(lines))
    return res


def _plot_demo(res: OpenLoopResult, path: Path) -> None:
    # The object-oriented API without pyplot: no GUI backend, no global figure state.
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 9.0), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    res.plot(list(axes[:3]))
    axes[2].set_xlabel("")
    ax = axes[3]
    ax.plot(res.t, res.energy, label="total energy E")
    ax.plot(res.t, res.energy[0] + res.work + res.work_other, "--", label="E(0) + work of F1")
    ax.set_ylabel("energy [J]")
    ax.set_xlabel("time t [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    fig.suptitle("slider-crank plant, open loop (F1 held for each sample)")
    fig.savefig(path, dpi=110)


def _cmd_demo(args: argparse.Namespace) -> int:
    from slidercrank import _native

    cap = _native.closed_loop_defaults()["max_samples"]
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise ValueError(f"--dt must be a sample time > 0 s, got {args.dt:g}")
    if args.t_final / args.dt > cap:
        raise ValueError(
            f"--dt {args.dt:g} s over --t-final {args.t_final:g} s is "
            f"{args.t_final / args.dt:.3g} samples, more than the {cap:.3g} of one run"
        )
    run_demo(
        Path(args.out),
        t_final=args.t_final,
        dt=args.dt,
        force_amplitude=args.force_amplitude,
        friction=args.friction,
        quiet=args.quiet,
    )
    return 0


def _add_demo(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "demo",
        help="short open-loop run of the plant: summary and plot",
        description="Runs the plant open loop from the spec's initial state under a "
        "sinusoidal slider force, prints a summary and writes open_loop.png.",
    )
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument("--t-final", type=float, default=10.0, help="duration, s (default: 10)")
    p.add_argument("--dt", type=float, default=1e-3, help="sample time, s (default: 1e-3)")
    p.add_argument(
        "--force-amplitude", type=float, default=5.0, help="amplitude of F1, N (default: 5)"
    )
    p.add_argument("--friction", type=float, default=0.0, help="viscous crank friction, N m s/rad")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing")
    p.set_defaults(func=_cmd_demo)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from slidercrank.reproduce import reproduce

    reproduce(Path(args.out), args.preset, t_final=args.t_final, dt=args.dt, quiet=args.quiet)
    return 0


def _add_reproduce(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the paper's numerical example: figures 4-7, metrics table, targets",
        description="Runs the hybrid SRWNN + SMC, the paper-form computed torque, the WNN "
        "and the full computed torque on each plant: "
        + "; ".join(f"{k} ({v})" for k, v in PLANT_TEXT.items())
        + " (the controllers on the nominal model, not told of the disturbances); writes the "
        "figures 4-7 as PNG, metrics.csv and metrics.md (one row per preset, plant and "
        "controller), and prints the table, the statements on the runs and the verdict on the "
        "targets.",
    )
    p.add_argument(
        "--preset",
        choices=["tuned", "paper", "both"],
        default="tuned",
        help="controller presets (default: tuned)",
    )
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument("--t-final", type=float, default=10.0, help="duration, s (default: 10)")
    p.add_argument("--dt", type=float, default=1e-3, help="sample time, s (default: 1e-3)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing")
    p.set_defaults(func=_cmd_reproduce)


def _cmd_train_hybrid(args: argparse.Namespace) -> int:
    from slidercrank import training

    if not args.t_final > 0:
        raise ValueError(f"--t-final must be a duration > 0 s, got {args.t_final:g}")
    say = (lambda _s: None) if args.quiet else (lambda s: print(s, file=sys.stderr))
    result = training.train_hybrid(
        seed=args.seed,
        validation_seed=args.validation_seed,
        epochs=args.epochs,
        n_references=args.references,
        paper_runs=args.paper_runs,
        n_validation=args.validation,
        t_final=args.t_final,
        lr=(args.lr, args.lr_final),
        progress=not args.quiet,
        log=say,
    )
    # The header names the command with the settings that differ from the defaults.
    parts = ["slidercrank train-hybrid --out", str(args.out)]
    defaults = build_parser().parse_args(["train-hybrid", "--out", "x"])
    names = (
        "seed",
        "validation_seed",
        "epochs",
        "references",
        "paper_runs",
        "validation",
        "t_final",
        "lr",
        "lr_final",
    )
    for name in names:
        v = getattr(args, name)
        if v != getattr(defaults, name):
            parts += [f"--{name.replace('_', '-')}", f"{v:g}" if isinstance(v, float) else str(v)]
    path = training.write_tuned_weights(result, args.out, " ".join(parts))
    if not args.quiet:
        print(result.summary())
        print(f"wrote {path}")
    return 0


def _add_train_hybrid(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from slidercrank import training

    p = sub.add_parser(
        "train-hybrid",
        help="train the tuned hybrid's network on the reference family; write the Rust weights",
        description="Draws the training references from the family (sines, point-to-point "
        "duty cycles, multi-sines; none near the held-out set), runs the teacher on plants "
        "of 0.7-1.5x the nominal masses and inertias with 10 um slider noise and the tuned "
        "observer, trains the (5, 8) SRWNN with Adam and writes the weights as Rust source "
        "(crates/slidercrank-control/src/hybrid/tuned_weights.rs is generated this way). "
        "Prints the fit: RMS force error on the training and validation runs, N.",
    )
    # The recipe's defaults are train_hybrid's, stated once there.
    d = {k: v.default for k, v in inspect.signature(training.train_hybrid).parameters.items()}
    lr, lr_final = d["lr"]
    p.add_argument("--out", required=True, help="the Rust file to write")
    p.add_argument("--seed", type=int, default=d["seed"], help="seed of the training data")
    p.add_argument(
        "--validation-seed",
        type=int,
        default=d["validation_seed"],
        help="seed of the validation data",
    )
    p.add_argument(
        "--epochs", type=int, default=d["epochs"], help=f"training epochs ({d['epochs']})"
    )
    p.add_argument(
        "--references",
        type=int,
        default=d["n_references"],
        help=f"training references, one run each ({d['n_references']})",
    )
    p.add_argument(
        "--paper-runs",
        type=int,
        default=d["paper_runs"],
        help=f"extra training runs on the paper's sine ({d['paper_runs']})",
    )
    p.add_argument(
        "--validation",
        type=int,
        default=d["n_validation"],
        help=f"validation runs ({d['n_validation']})",
    )
    p.add_argument(
        "--t-final",
        type=float,
        default=d["t_final"],
        help=f"length of each run, s ({d['t_final']:g})",
    )
    p.add_argument("--lr", type=float, default=lr, help=f"Adam learning rate, first epoch ({lr:g})")
    p.add_argument(
        "--lr-final",
        type=float,
        default=lr_final,
        help=f"Adam learning rate, last epoch ({lr_final:g})",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing")
    p.set_defaults(func=_cmd_train_hybrid)


def _cmd_design(args: argparse.Namespace) -> int:
    from slidercrank.design import design

    say = (lambda _s: None) if args.quiet else (lambda s: print(s, file=sys.stderr))
    r = design(args.mech_file, args.out, budget=args.budget, progress=not args.quiet, log=say)
    if not args.quiet:
        print((r.out / "report.md").read_text(encoding="utf-8"))
        print(f"wrote {r.out} in {r.seconds:.0f} s")
    return 0


def _add_design(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "design",
        help="design, tune with equal budget and compare every controller for a mechanism file",
        description="Reads a mechanism file (TOML: geometry, masses, force limit, sample time, "
        "reference family, plant mismatch, noise; see slidercrank.design), trains the hybrid's "
        "network on that mechanism, tunes every controller with the same budget and criterion, "
        "evaluates them on held-out references and a Monte Carlo of plants, and writes the "
        "network blobs, design.rs, design.h, report.md with figures and the mechanism file.",
    )
    p.add_argument("mech_file", type=Path, help="the mechanism file (TOML)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--budget", type=int, default=None, help="trials per controller (default: the file's)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress and no report on stdout")
    p.set_defaults(func=_cmd_design)


def _cmd_pil(args: argparse.Namespace) -> int:
    import slidercrank as sc

    if args.port is not None:
        target = sc.Target.serial(args.port, args.baudrate)
    else:
        target = sc.Target.qemu(args.elf)
    t0 = time.perf_counter()
    res = sc.simulate("hybrid", t_final=args.t_final, delay=args.delay, target=target)
    wall = time.perf_counter() - t0
    if not isinstance(res, sc.PilResult):  # (simulate with a target gives one)
        raise RuntimeError("the run on the target gave no step cost")
    m = res.metrics
    print(f"{target.kind}: {res.status}, {len(res.t)} samples in {wall:.1f} s wall")
    print(f"rms_e4 {m['rms_e4']:.3e} m, max_force {m['max_force']:.3g} N")
    print(f"step cost: {res.step_cost}")
    if args.compare:
        host = sc.simulate(
            "hybrid", t_final=args.t_final, delay=args.delay, target=sc.Target.host()
        )
        same = np.array_equal(res.force.view(np.uint64), host.force.view(np.uint64))
        print(f"forces equal the host's f32 run bit for bit: {'yes' if same else 'NO'}")
        if not same:
            return 1
    if args.plot is not None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.5))
        res.plot_step_cost(ax)
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=120, bbox_inches="tight")
        plt.close(fig)
        print(f"wrote {args.plot}")
    return 0


def _add_pil(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "pil",
        help="processor in the loop: the firmware's controller under QEMU (or a board) "
        "controls the simulated plant",
        description="Runs the tuned hybrid in the firmware's pil binary on QEMU's MPS2-AN386 "
        "board (or on a board at --port) while the host integrates the plant, and prints the "
        "metrics and the cost of every step (docs/pil.md).",
    )
    p.add_argument("--elf", type=Path, default=None, help="the pil binary (default: make's)")
    p.add_argument("--port", default=None, help="a board's serial port instead of QEMU")
    p.add_argument("--baudrate", type=int, default=115200, help="the port's baud rate")
    p.add_argument("--t-final", type=float, default=1.0, help="duration, s (default 1)")
    p.add_argument("--delay", type=int, default=0, help="computation delay, samples")
    p.add_argument(
        "--compare", action="store_true", help="also run the host's f32 loop and compare"
    )
    p.add_argument("--plot", type=Path, default=None, help="write the step-cost histogram")
    p.set_defaults(func=_cmd_pil)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2 (argparse's
    own print the usage first)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command.

    Returns
    -------
    argparse.ArgumentParser
        The parser of ``slidercrank [--version] COMMAND ...``; each sub-command sets
        ``func``, the function that runs it.

    Examples
    --------
    >>> from slidercrank.cli import build_parser
    >>> build_parser().parse_args(["demo", "--t-final", "2"]).t_final
    2.0
    """
    parser: argparse.ArgumentParser = _Parser(
        prog="slidercrank",
        description="Slider-crank mechanism: plant simulation and control.",
    )
    from slidercrank import __version__

    parser.add_argument("--version", action="version", version=f"slidercrank {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    _add_demo(sub)
    _add_reproduce(sub)
    _add_train_hybrid(sub)
    _add_design(sub)
    _add_pil(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 on success, 2 for a bad argument value or a failed run (the
        message goes to stderr).

    Raises
    ------
    SystemExit
        From argparse, for ``--help``, ``--version`` or unparsable arguments.

    Examples
    --------
    >>> import tempfile
    >>> from slidercrank.cli import main
    >>> main(["demo", "--t-final", "0.1", "--quiet", "--out", tempfile.mkdtemp()])
    0
    """
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # An unknown option before the command is reported as such (argparse would only say that
    # the command is missing).
    for a in argv:
        if not a.startswith("-"):
            break
        if a not in ("-h", "--help", "--version"):
            parser.error(f"unrecognized arguments: {a}")
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        status: int = args.func(args)
    except (ValueError, RuntimeError, MemoryError, OverflowError) as e:
        print(f"slidercrank {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        # An output folder that cannot be written (a file in the way, no permission, ...).
        where = f" (--out {args.out})" if getattr(args, "out", None) is not None else ""
        print(f"slidercrank {args.command}: error{where}: {e}", file=sys.stderr)
        return 2
    return status


if __name__ == "__main__":
    raise SystemExit(main())
