"""slidercrank against the tools a researcher would otherwise use, on the same jobs, in one run.

Run:  python benches/peers.py [--quick] [--repeats 3] [--skip jax,callgrind,...]
Needs the peers (optional, for this benchmark only): ``pip install control scipy "jax[cpu]"``;
a missing peer's rows are skipped with a note. ``callgrind`` needs valgrind.

Jobs (each side's best of ``--repeats`` runs, measured alternately in this one process, so
the ratios hold even while the shared machine drifts):

* closed loop, 10 s at 1 kHz, the paper's sine: ours (tuned PID, and the tuned hybrid with
  its sliding-mode observer) against python-control (the plant ``SliderCrank.as_iosys()``, a
  PID with the same gains and the same 40 N limit as an ``nlsys``, ``interconnect`` and
  ``input_output_response``, the way its documentation writes a nonlinear closed loop; it is
  continuous-time, so it is the same job up to the sample-and-hold) and against a SciPy
  sample-and-hold loop (``solve_ivp`` over each 1 ms sample, the PID between samples);
* open loop, 10 s, the hybrid's recorded force held over 1 ms samples: ours against SciPy
  ``solve_ivp`` RK45 and DOP853 at our tolerances (rtol 1e-9, atol 1e-12), restarted at every
  sample like ours (the force jumps there), on the same reduced equation; the accuracy of
  each against ours is printed;
* SRWNN offline training, 5 inputs x 8 product nodes, truncated gradient, plain SGD, the same
  sequences in the same order: ours (``sc.train(mode="truncated")``) against plain NumPy and
  against JAX (float64, the step's gradient by ``jax.grad`` with the memory held constant,
  the epoch one ``jit``-compiled ``lax.scan``); all three are checked to reach the same
  weights after one epoch before timing;
* the hybrid step against its arithmetic: instructions per step under valgrind's callgrind
  (inclusive counts of the controller's update and of the whole closed-loop run, per sample,
  from the difference between a 1 s and a 2 s run) beside the floating-point operation count
  of the SRWNN step's formulas (see ``op_count``).

The peers' right-hand sides call our model (``SliderCrank.reduced_acceleration``, one Rust
call), which is faster than the same equation written in Python: the ratios are lower bounds.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import slidercrank as sc

RTOL, ATOL = 1e-9, 1e-12
T_FINAL, DT = 10.0, 1e-3

rows: list[tuple[str, str, str, str]] = []


def best_time(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def fmt_t(s: float) -> str:
    return f"{s * 1e3:.3g} ms" if s < 1 else f"{s:.3g} s"


def add(job: str, ours: str, peer: str, ratio: str) -> None:
    rows.append((job, ours, peer, ratio))
    print(f"  {job}: ours {ours}, peer {peer}, {ratio}", flush=True)


# ---------------------------------------------------------------------------------------------
# Closed loop
# ---------------------------------------------------------------------------------------------

#: The PID of the closed-loop job, given here once: ours runs it as ``sc.PidConfig`` overrides
#: of the tuned preset (whose anti-windup and 40 N limit the peers copy: back-calculation with
#: ``kt``), the peers as written below. Ours measures through the observer, the peers use the
#: true slider velocity.
PID = {"kp": 49152.0, "ki": 524288.0, "kd": 1536.0, "kt": 50.0, "limit": 40.0}


def our_pid() -> sc.PidConfig:
    return sc.PidConfig(kp=PID["kp"], ki=PID["ki"], kd=PID["kd"])


def reference(t: float | np.ndarray) -> tuple[Any, Any]:
    """The paper's reference a_d = 0.3 + 0.3 sin(2.5133 t) m and its rate."""
    w = 2.5133
    return 0.3 + 0.3 * np.sin(w * t), 0.3 * w * np.cos(w * t)


def pid_force(e: float, de: float, integral: float, g: dict[str, float]) -> tuple[float, float]:
    """PID with the integral clamped to the limit and a saturated output; returns the force
    and the integral's rate (back-calculation anti-windup)."""
    u = g["kp"] * e + g["kd"] * de + integral
    f = min(max(u, -g["limit"]), g["limit"])
    return f, g["ki"] * e + g["kt"] * (f - u)


def python_control_closed_loop(mech: sc.SliderCrank, g: dict[str, float]) -> Any:
    import control as ct

    plant = mech.as_iosys(name="plant")

    def ctrl_upd(t: float, x: Any, u: Any, params: Any) -> Any:
        a_d, da_d = reference(t)
        _, di = pid_force(a_d - u[0], da_d - u[1], x[0], g)
        return [di]

    def ctrl_out(t: float, x: Any, u: Any, params: Any) -> Any:
        a_d, da_d = reference(t)
        f, _ = pid_force(a_d - u[0], da_d - u[1], x[0], g)
        return [f]

    pid = ct.nlsys(ctrl_upd, ctrl_out, inputs=["a", "da"], outputs=["F1"], states=["i"], name="pid")
    loop = ct.interconnect([plant, pid], inputs=[], outputs=["a", "theta1", "F1"], name="loop")
    t = np.arange(round(T_FINAL / DT) + 1) * DT
    x0 = [*sc.default_initial_state(mech), 0.0]

    def run() -> Any:
        return ct.input_output_response(
            loop, t, 0.0, x0, solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL}
        )

    return run


def scipy_closed_loop(mech: sc.SliderCrank, g: dict[str, float], method: str) -> Any:
    from scipy.integrate import solve_ivp

    def rhs(t: float, y: Any, f: float) -> list[float]:
        return [y[1], mech.reduced_acceleration(y[0], y[1], f)]

    n = round(T_FINAL / DT)

    def run() -> np.ndarray:
        y = np.array(sc.default_initial_state(mech))
        integral = 0.0
        a_out = np.empty(n)
        for k in range(n):
            t = k * DT
            r = mech.reduced(y[0])
            a, da = r["a"], r["da"] * y[1]
            a_d, da_d = reference(t)
            f, di = pid_force(a_d - a, da_d - da, integral, g)
            integral += DT * di
            a_out[k] = a
            sol = solve_ivp(rhs, (t, t + DT), y, method=method, rtol=RTOL, atol=ATOL, args=(f,))
            y = sol.y[:, -1]
        return a_out

    return run


def bench_closed_loop(args: argparse.Namespace) -> None:
    print("closed loop, 10 s at 1 kHz, the paper's sine", flush=True)
    mech = sc.SliderCrank()
    g = PID
    pid_run = sc.simulate(our_pid())
    hyb_run = sc.simulate("hybrid")
    assert pid_run.completed and hyb_run.completed
    # The peers track the same reference: ours must be it.
    a_d, _ = reference(pid_run.t)
    assert np.max(np.abs(a_d - pid_run.a_d)) < 1e-6, "reference differs from ours"
    t_pid = best_time(lambda: sc.simulate(our_pid()), args.repeats)
    t_hyb = best_time(lambda: sc.simulate("hybrid"), args.repeats)
    print(
        f"  ours: PID {fmt_t(t_pid)} (rms e4 {pid_run.metrics['rms_e4']:.2e} m), hybrid "
        f"{fmt_t(t_hyb)} (rms e4 {hyb_run.metrics['rms_e4']:.2e} m)",
        flush=True,
    )
    peer_repeats = 1 if args.quick else max(1, args.repeats - 1)
    try:
        run = python_control_closed_loop(mech, g)
        resp = run()
        rms = float(np.sqrt(np.mean((reference(resp.time)[0] - resp.outputs[0])[2500:] ** 2)))
        t_ct = best_time(run, peer_repeats)
        for name, t_ours in (("PID", t_pid), ("hybrid", t_hyb)):
            add(
                f"closed loop 10 s, python-control nlsys+interconnect (PID, rms e4 {rms:.1e} m) "
                f"vs ours ({name})",
                fmt_t(t_ours),
                fmt_t(t_ct),
                f"{t_ct / t_ours:,.0f}x",
            )
    except ImportError as e:
        print(f"  python-control skipped: {e}")
    try:
        run = scipy_closed_loop(mech, g, "RK45")
        a = run()
        rms = float(np.sqrt(np.mean((reference(np.arange(len(a)) * DT)[0] - a)[2500:] ** 2)))
        t_sp = best_time(run, peer_repeats)
        for name, t_ours in (("PID", t_pid), ("hybrid", t_hyb)):
            add(
                f"closed loop 10 s, SciPy solve_ivp RK45 sample-and-hold loop (PID, rms e4 "
                f"{rms:.1e} m) vs ours ({name})",
                fmt_t(t_ours),
                fmt_t(t_sp),
                f"{t_sp / t_ours:,.0f}x",
            )
    except ImportError as e:
        print(f"  SciPy skipped: {e}")


# ---------------------------------------------------------------------------------------------
# Open loop
# ---------------------------------------------------------------------------------------------


def bench_open_loop(args: argparse.Namespace) -> None:
    print("open loop, 10 s, 1 ms held force", flush=True)
    try:
        from scipy.integrate import solve_ivp
    except ImportError as e:
        print(f"  SciPy skipped: {e}")
        return
    mech = sc.SliderCrank()
    force = sc.simulate("hybrid").force
    ours = sc.open_loop(force, DT, mech)
    t_ours = best_time(lambda: sc.open_loop(force, DT, mech), args.repeats)

    def rhs(t: float, y: Any, f: float) -> list[float]:
        return [y[1], mech.reduced_acceleration(y[0], y[1], f)]

    for method in ("RK45", "DOP853"):

        def run(method: str = method) -> np.ndarray:
            y = np.array(sc.default_initial_state(mech))
            theta = np.empty(len(force) + 1)
            theta[0] = y[0]
            for k, f in enumerate(force):
                sol = solve_ivp(
                    rhs, (k * DT, (k + 1) * DT), y, method=method, rtol=RTOL, atol=ATOL,
                    args=(float(f),),
                )  # fmt: skip
                y = sol.y[:, -1]
                theta[k + 1] = y[0]
            return theta

        theta = run()
        a = np.array([mech.slider_position(th) for th in theta])
        err = float(np.max(np.abs(a - ours.a)))
        t_sp = best_time(run, 1 if args.quick else max(1, args.repeats - 1))
        add(
            f"open loop 10 s, SciPy solve_ivp {method} rtol 1e-9 (a within {err:.1e} m of ours)",
            fmt_t(t_ours),
            fmt_t(t_sp),
            f"{t_sp / t_ours:,.0f}x",
        )


# ---------------------------------------------------------------------------------------------
# SRWNN training
# ---------------------------------------------------------------------------------------------

NI, NW, LR, D_MIN = 5, 8, 0.01, 1e-3


def train_data(samples: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    teacher = sc.SRWNN(NI, NW, seed=100 + NI + NW)
    n_seq = 4
    n = samples // n_seq
    t = np.arange(n)[:, None] * 0.01
    k = np.arange(NI)[None, :]
    xs, ys = [], []
    for s in range(n_seq):
        x = np.sin((1.3 + 0.7 * k) * t + 0.4 * k + s)
        teacher.reset()
        xs.append(x)
        ys.append(teacher.run(x))
    return xs, ys


def unpack(w: Any, xp: Any) -> tuple[Any, Any, Any, Any, Any]:
    nn = NI * NW
    a = w[:NI]
    m = w[NI : NI + nn].reshape(NW, NI)
    d = w[NI + nn : NI + 2 * nn].reshape(NW, NI)
    th = w[NI + 2 * nn : NI + 3 * nn].reshape(NW, NI)
    ww = w[NI + 3 * nn :]
    return a, m, d, th, ww


def guard_dilations(w: Any, xp: Any) -> Any:
    """|d| >= d_min, keeping the sign (+d_min for an exact 0), as ours does."""
    nn = NI * NW
    d = w[NI + nn : NI + 2 * nn]
    fixed = xp.where(xp.abs(d) < D_MIN, xp.where(xp.signbit(d) & (d != 0), -D_MIN, D_MIN), d)
    if xp is np:
        w = w.copy()
        w[NI + nn : NI + 2 * nn] = fixed
        return w
    return w.at[NI + nn : NI + 2 * nn].set(fixed)


def numpy_train(w0: np.ndarray, xs: list[np.ndarray], ys: list[np.ndarray], epochs: int) -> Any:
    """Plain NumPy SGD with the truncated gradient (the memory held constant), vectorized over
    the wavelons."""
    w = w0.copy()
    for _ in range(epochs):
        for x, y in zip(xs, ys, strict=True):
            mem = np.zeros((NW, NI))
            for xn, yn in zip(x, y, strict=True):
                a, m, d, th, ww = unpack(w, np)
                inv_d = 1.0 / d
                z = (xn + th * mem - m) * inv_d
                g = np.exp(-0.5 * z * z)
                phi = -z * g
                dphi = (z * z - 1.0) * g
                prod = phi.prod(axis=1)
                out = ww @ prod + a @ xn
                left = np.cumprod(np.hstack([np.ones((NW, 1)), phi[:, :-1]]), axis=1)
                right = np.cumprod(np.hstack([np.ones((NW, 1)), phi[:, :0:-1]]), axis=1)[:, ::-1]
                c = ww[:, None] * left * right * dphi * inv_d
                grad = np.concatenate([xn, (-c).ravel(), (-c * z).ravel(), (c * mem).ravel(), prod])
                w = guard_dilations(w + LR * (yn - out) * grad, np)
                mem = phi
    return w


def jax_trainer(xs: list[np.ndarray], ys: list[np.ndarray]) -> Callable[[Any, int], Any]:
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    x_all = jnp.asarray(np.stack(xs))
    y_all = jnp.asarray(np.stack(ys))

    def forward(w: Any, xn: Any, mem: Any) -> tuple[Any, Any]:
        a, m, d, th, ww = unpack(w, jnp)
        z = (xn + th * jax.lax.stop_gradient(mem) - m) / d
        phi = -z * jnp.exp(-0.5 * z * z)
        return ww @ jnp.prod(phi, axis=1) + a @ xn, phi

    def loss(w: Any, xn: Any, yn: Any, mem: Any) -> tuple[Any, Any]:
        out, phi = forward(w, xn, mem)
        return 0.5 * (yn - out) ** 2, phi

    step_grad = jax.grad(loss, has_aux=True)

    def step(carry: tuple[Any, Any], xy: tuple[Any, Any]) -> tuple[tuple[Any, Any], None]:
        w, mem = carry
        g, phi = step_grad(w, xy[0], xy[1], mem)
        return (guard_dilations(w - LR * g, jnp), phi), None

    def sequence(w: Any, xy: tuple[Any, Any]) -> tuple[Any, None]:
        (w, _), _ = jax.lax.scan(step, (w, jnp.zeros((NW, NI))), xy)
        return w, None

    @jax.jit
    def epoch(w: Any) -> Any:
        w, _ = jax.lax.scan(sequence, w, (x_all, y_all))
        return w

    def train(w0: Any, epochs: int) -> Any:
        w = jnp.asarray(w0)
        for _ in range(epochs):
            w = epoch(w)
        return np.asarray(w.block_until_ready())

    return train


def bench_training(args: argparse.Namespace) -> None:
    print(f"SRWNN training ({NI}, {NW}), truncated gradient, SGD lr {LR}", flush=True)
    xs, ys = train_data(1000 if args.quick else 4000)
    n = sum(len(y) for y in ys)
    w0 = sc.SRWNN(NI, NW, seed=7).weights

    def ours(epochs: int) -> np.ndarray:
        net = sc.SRWNN(NI, NW, weights=w0)
        sc.train(net, xs, ys, epochs=epochs, lr=LR, mode="truncated", shuffle=False)
        return np.asarray(net.weights)

    w_ours = ours(1)
    w_np = numpy_train(w0, xs, ys, 1)
    err_np = float(np.max(np.abs(w_np - w_ours)))
    assert err_np < 1e-9 * max(1.0, float(np.max(np.abs(w_ours)))), f"NumPy differs: {err_np}"
    ours_epochs = 20 if args.quick else 100
    r_ours = ours_epochs * n / best_time(lambda: ours(ours_epochs), args.repeats)
    r_np = n / best_time(lambda: numpy_train(w0, xs, ys, 1), max(1, args.repeats - 1))
    add(
        f"SRWNN training (5, 8) truncated, NumPy (weights within {err_np:.0e} of ours)",
        f"{r_ours:,.0f} samples/s",
        f"{r_np:,.0f} samples/s",
        f"{r_ours / r_np:,.0f}x",
    )
    if "jax" in args.skip:
        return
    try:
        train = jax_trainer(xs, ys)
    except ImportError as e:
        print(f"  JAX skipped: {e}")
        return
    t0 = time.perf_counter()
    w_jax = train(w0, 1)
    compile_s = time.perf_counter() - t0
    err_jax = float(np.max(np.abs(w_jax - w_ours)))
    assert err_jax < 1e-8 * max(1.0, float(np.max(np.abs(w_ours)))), f"JAX differs: {err_jax}"
    jax_epochs = 5 if args.quick else 20
    r_jax = jax_epochs * n / best_time(lambda: train(w0, jax_epochs), args.repeats)
    add(
        f"SRWNN training (5, 8) truncated, JAX jit+lax.scan f64 (weights within "
        f"{err_jax:.0e} of ours, first call with compilation {compile_s:.1f} s)",
        f"{r_ours:,.0f} samples/s",
        f"{r_jax:,.0f} samples/s",
        f"{r_ours / r_jax:,.1f}x",
    )


# ---------------------------------------------------------------------------------------------
# Hybrid step under callgrind
# ---------------------------------------------------------------------------------------------


def op_count(ni: int = 5, nw: int = 8) -> dict[str, int]:
    """Floating-point operations of one SRWNN step (forward, exact gradient, update) written
    out from its formulas (docs/srwnn.md), counting +, -, *, / and exp as one each; per
    wavelon input (n = ni * nw of them):

    * forward: 1/d (1), z = (x + theta mem - m) / d (4), g = exp(-z^2/2) (3 with the exp),
      phi = -z g (1), phi' = (z^2 - 1) g (2): 11;
    * exact sensitivities: dz/d(m, d, theta) (3 x 3), P = phi' dz (3): 12;
    * product rule without division (prefix and suffix products, 3) and the three gradient
      entries w_j dPhi/dz dz/d. (3 x 2): 9;
    * update w += lr e g of the three weights (3 x 2): 6;

    plus per product node the product (ni - 1), w_j Phi_j (2) and its update (2), per input
    a_k x_k (2) and its update (2), and the error and lr e (2). The observer and the
    sliding-mode law are not counted (their instructions are reported apart).
    """
    n = ni * nw
    srwnn = n * (11 + 12 + 9 + 6) + nw * ((ni - 1) + 2 + 2) + ni * (2 + 2) + 2
    return {"srwnn_flops": srwnn}


CALLGRIND_SCRIPT = """
import slidercrank as sc
sc.simulate("hybrid", t_final={t_final})
"""

#: Functions whose inclusive instruction counts are read (symbols of the extension module):
#: the hybrid controller's update (SRWNN forward, gradient, adaptation, sliding-mode law) and
#: the whole closed-loop run (plus observer, plant integration between samples, record).
CALLGRIND_FUNCTIONS = {
    "hybrid controller update": re.compile(r"Hybrid<.*as slidercrank_control::control::Controller"),
    "closed-loop sample (controller, observer, plant, record)": re.compile(r"run_scenario"),
}


def callgrind_counts(t_final: float) -> dict[str, int]:
    """Inclusive instructions of CALLGRIND_FUNCTIONS in one closed loop of ``t_final`` s."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cg.out")
        cmd = [
            "valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
            sys.executable, "-c", CALLGRIND_SCRIPT.format(t_final=t_final),
        ]  # fmt: skip
        subprocess.run(cmd, check=True, capture_output=True)
        ann = subprocess.run(
            ["callgrind_annotate", "--inclusive=yes", "--threshold=100", out],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    counts: dict[str, int] = {}
    for line in ann.splitlines():
        m = re.match(r"\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.*)$", line)
        if not m:
            continue
        for key, pat in CALLGRIND_FUNCTIONS.items():
            if key not in counts and pat.search(m.group(2)):
                counts[key] = int(m.group(1).replace(",", ""))
    return counts


def bench_callgrind(args: argparse.Namespace) -> None:
    print("hybrid step under callgrind", flush=True)
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        print("  skipped: valgrind not installed")
        return
    # Two run lengths: the difference per sample removes setup and the first call's costs.
    short, long = (0.5, 1.0) if args.quick else (1.0, 2.0)
    a = callgrind_counts(short)
    b = callgrind_counts(long)
    steps = round((long - short) / DT)
    ops = op_count()["srwnn_flops"]
    for key in CALLGRIND_FUNCTIONS:
        if key not in a or key not in b:
            print(f"  {key}: no callgrind count found (symbols stripped?)")
            continue
        per = (b[key] - a[key]) / steps
        extra = (
            f"; the SRWNN step's formulas: {ops:,} flops, {per / ops:.1f} instructions per flop"
            if key.startswith("hybrid")
            else ""
        )
        add(
            f"{key}, tuned 5x8 network, exact gradient, callgrind{extra}",
            f"{per:,.0f} instructions/step",
            "",
            "",
        )


def machine() -> str:
    model = ""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        model = next(
            (ln.split(":", 1)[1].strip() for ln in out.splitlines() if ln.startswith("Model name")),
            "",
        )
    except OSError:
        pass
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"{model or platform.processor()}, nproc {os.cpu_count()}, load average {load}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter jobs and fewer repeats")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--skip", default="", help="comma-separated: closed,open,training,jax,callgrind"
    )
    args = ap.parse_args()
    args.skip = set(filter(None, args.skip.split(",")))
    start = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"{start} | {machine()} | python {platform.python_version()}", flush=True)
    for name, fn in (
        ("closed", bench_closed_loop),
        ("open", bench_open_loop),
        ("training", bench_training),
        ("callgrind", bench_callgrind),
    ):
        if name not in args.skip:
            fn(args)
    print()
    print(f"`python benches/peers.py{' --quick' if args.quick else ''}`, {start}, {machine()}")
    print()
    print("| job | ours | peer | ours faster by |")
    print("| --- | --- | --- | --- |")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
