"""SRWNN offline training: plain NumPy versus Rust (through ``slidercrank.train``).

Both run the same algorithm on the same data: per-sample gradient descent (eqs. 25-28) with
the exact (RTRL) gradient, one learning rate per group, memory reset per sequence, no
shuffling. The NumPy version is vectorized over the wavelons (the recursion over samples
cannot be vectorized). It is checked to reach the same weights as Rust before timing.

Run:  python benches/numpy_srwnn.py [--sizes 2x2 5x8] [--samples 4000] [--epochs 3] [--repeats 3]
Prints samples per second of each and the speed ratio (single-threaded on both sides).

The machine this runs on is shared, and either side can be slowed by whatever else runs
during its measurement (repeated single runs gave ratios from 79x to 110x). So the two sides
are measured alternately ``--repeats`` times and each side's best (highest) rate is used for
the ratio, the usual way to time on a noisy machine; the spread is printed too.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time

import numpy as np

import slidercrank as sc


def numpy_train(
    w0: np.ndarray,
    xs: list[np.ndarray],
    ys: list[np.ndarray],
    ni: int,
    nw: int,
    lr: float,
    epochs: int,
) -> tuple[np.ndarray, list[float]]:
    """Plain NumPy implementation of the training loop (exact RTRL gradient, SGD)."""
    nn = ni * nw
    w = w0.copy()
    d_min = 1e-3
    hist = []
    for _ in range(epochs):
        acc = 0.0
        count = 0
        for x, y in zip(xs, ys):
            mem = np.zeros((nw, ni))
            sens = np.zeros((3, nw, ni))
            for xn, yn in zip(x, y):
                a = w[:ni]
                m = w[ni : ni + nn].reshape(nw, ni)
                d = w[ni + nn : ni + 2 * nn].reshape(nw, ni)
                th = w[ni + 2 * nn : ni + 3 * nn].reshape(nw, ni)
                ww = w[ni + 3 * nn :]
                inv_d = 1.0 / d
                z = (xn + th * mem - m) * inv_d
                g = np.exp(-0.5 * z * z)
                phi = -z * g
                dphi = (z * z - 1.0) * g
                p_m = dphi * (th * sens[0] - 1.0) * inv_d
                p_d = dphi * (th * sens[1] - z) * inv_d
                p_t = dphi * (mem + th * sens[2]) * inv_d
                prod = phi.prod(axis=1)
                out = ww @ prod + a @ xn
                # prod over i != k without division
                left = np.cumprod(np.hstack([np.ones((nw, 1)), phi[:, :-1]]), axis=1)
                right = np.cumprod(np.hstack([np.ones((nw, 1)), phi[:, :0:-1]]), axis=1)[:, ::-1]
                c = ww[:, None] * left * right
                grad = np.concatenate(
                    [xn, (c * p_m).ravel(), (c * p_d).ravel(), (c * p_t).ravel(), prod]
                )
                e = yn - out
                acc += 0.5 * e * e
                count += 1
                w = w + lr * e * grad
                dd = w[ni + nn : ni + 2 * nn]
                small = np.abs(dd) < d_min
                dd[small] = np.where(np.signbit(dd[small]) & (dd[small] != 0), -d_min, d_min)
                mem = phi
                sens = np.stack([p_m, p_d, p_t])
        hist.append(acc / count)
    return w, hist


def data(ni: int, nw: int, samples: int, n_seq: int) -> tuple[sc.SRWNN, list, list]:
    teacher = sc.SRWNN(ni, nw, seed=100 + ni + nw)
    n = samples // n_seq
    t = np.arange(n)[:, None] * 0.01
    k = np.arange(ni)[None, :]
    xs, ys = [], []
    for s in range(n_seq):
        x = np.sin((1.3 + 0.7 * k) * t + 0.4 * k + s)
        teacher.reset()
        xs.append(x)
        ys.append(teacher.run(x))
    return teacher, xs, ys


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
    return f"{model or platform.processor()}, nproc {os.cpu_count()}, load {os.getloadavg()}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", nargs="+", default=["2x2", "5x8"])
    ap.add_argument("--samples", type=int, default=4000)
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--rust-epochs", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), "|", machine())
    print(f"numpy {np.__version__}, slidercrank {sc.__version__}")
    for size in args.sizes:
        ni, nw = (int(v) for v in size.split("x"))
        _, xs, ys = data(ni, nw, args.samples, 4)
        n_samples = sum(len(y) for y in ys)
        lr = 0.01
        student = sc.SRWNN(ni, nw, seed=7)
        w0 = student.weights

        # Correctness first: one epoch each, same order, must agree.
        w_np, h_np = numpy_train(w0, xs, ys, ni, nw, lr, 1)
        chk = sc.SRWNN(ni, nw, weights=w0)
        h_rs = sc.train(chk, xs, ys, epochs=1, lr=lr, shuffle=False)
        err = np.abs(w_np - chk.weights).max()
        assert err < 1e-9 * max(1.0, np.abs(w_np).max()), f"NumPy and Rust disagree: {err}"
        assert abs(h_np[0] - h_rs[0]) <= 1e-9 * abs(h_np[0]) + 1e-15

        np_rates, rs_rates = [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            numpy_train(w0, xs, ys, ni, nw, lr, args.epochs)
            np_rates.append(args.epochs * n_samples / (time.perf_counter() - t0))

            rs = sc.SRWNN(ni, nw, weights=w0)
            t0 = time.perf_counter()
            sc.train(rs, xs, ys, epochs=args.rust_epochs, lr=lr, shuffle=False)
            rs_rates.append(args.rust_epochs * n_samples / (time.perf_counter() - t0))
        np_rate, rs_rate = max(np_rates), max(rs_rates)
        print(
            f"({ni}, {nw}) exact-gradient SGD, {n_samples} samples/epoch, best of {args.repeats}: "
            f"NumPy {np_rate:,.0f} samples/s, Rust {rs_rate:,.0f} samples/s, "
            f"ratio {rs_rate / np_rate:,.0f}x (max |dW| NumPy vs Rust after 1 epoch {err:.1e})"
        )
        print(
            f"    all runs: NumPy {', '.join(f'{r:,.0f}' for r in np_rates)}; "
            f"Rust {', '.join(f'{r:,.0f}' for r in rs_rates)}"
        )


if __name__ == "__main__":
    main()
