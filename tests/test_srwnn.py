"""Tests of the SRWNN bindings: forward pass against a plain NumPy implementation, gradients
against finite differences (both modes), save/load, errors, training, determinism."""

from __future__ import annotations

import copy
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc

PAPER_W = np.array(
    [0.1999, 3.5, 3.7, 1.3, 7.1, 6.0, 0.7, 1.8999, 0.15, 6.4, 12.7, 10.4, 5.5, 0.9, 2.3, 1.2]
)


def np_split(w: np.ndarray, ni: int, nw: int) -> tuple[np.ndarray, ...]:
    """The groups of the flat vector [a_k, m_jk, d_jk, theta_jk, w_j] (j major)."""
    nn = ni * nw
    a = w[:ni]
    m = w[ni : ni + nn].reshape(nw, ni)
    d = w[ni + nn : ni + 2 * nn].reshape(nw, ni)
    th = w[ni + 2 * nn : ni + 3 * nn].reshape(nw, ni)
    ww = w[ni + 3 * nn :]
    return a, m, d, th, ww


def np_run(w: np.ndarray, x: np.ndarray, ni: int, nw: int) -> np.ndarray:
    """Plain NumPy version of eqs. (18)-(23), from zero memory."""
    a, m, d, th, ww = np_split(w, ni, nw)
    mem = np.zeros((nw, ni))
    out = []
    for xn in x:
        u = xn[None, :] + th * mem
        z = (u - m) / d
        phi = -z * np.exp(-0.5 * z * z)
        mem = phi
        out.append(ww @ phi.prod(axis=1) + a @ xn)
    return np.array(out)


def signal(n: int, ni: int, amp: float = 1.0, phase: float = 0.0) -> np.ndarray:
    t = np.arange(n)[:, None] * 0.01
    k = np.arange(ni)[None, :]
    return amp * np.sin((1.3 + 0.7 * k) * t + 0.4 * k + phase)


def test_paper_preset_is_eq_58() -> None:
    net = sc.SRWNN.paper()
    assert (net.n_inputs, net.n_wavelons, net.n_weights) == (2, 2, 16)
    np.testing.assert_array_equal(net.weights, PAPER_W)
    p = net.parts()
    np.testing.assert_array_equal(p["m"], [[3.7, 1.3], [7.1, 6.0]])
    np.testing.assert_array_equal(p["w"], [2.3, 1.2])
    assert net.layout()["theta"] == slice(10, 14)


@pytest.mark.parametrize(("ni", "nw", "seed"), [(2, 2, 1), (3, 4, 2), (5, 8, 3), (1, 16, 4)])
def test_forward_matches_numpy(ni: int, nw: int, seed: int) -> None:
    net = sc.SRWNN(ni, nw, seed=seed)
    x = signal(300, ni)
    want = np_run(net.weights, x, ni, nw)
    got = net.run(x)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_forward_paper_weights_and_memory_carried() -> None:
    net = sc.SRWNN.paper()
    x = signal(200, 2, amp=0.3)
    # The paper's weights make the memory chaotic (see docs/srwnn.md): round-off differences
    # between two implementations grow along a long sequence. So the map itself is checked
    # step by step from the network's own memory, and the sequence over a short window.
    a, m, d, th, ww = np_split(PAPER_W, 2, 2)
    for xn in x:
        mem = net.memory
        z = (xn[None, :] + th * mem - m) / d
        phi = -z * np.exp(-0.5 * z * z)
        want = ww @ phi.prod(axis=1) + a @ xn
        got = net.run(xn[None, :])[0]
        assert abs(got - want) <= 1e-12 * (1 + abs(want))
        np.testing.assert_allclose(net.memory, phi, rtol=1e-12, atol=1e-13)
    net.reset()
    np.testing.assert_array_equal(net.memory, np.zeros((2, 2)))
    want = np_run(PAPER_W, x[:30], 2, 2)
    np.testing.assert_allclose(net.run(x[:30]), want, rtol=1e-10, atol=1e-12)
    # Two calls carry the memory: bit-identical to one call over the whole input.
    net.reset()
    whole = net.run(x)
    net.reset()
    parts = np.concatenate([net.run(x[:77]), net.run(x[77:])])
    assert whole.tobytes() == parts.tobytes()


def test_non_contiguous_and_integer_inputs_are_accepted() -> None:
    net = sc.SRWNN(3, 2, seed=9)
    x = signal(50, 6)[:, ::2]  # strided view
    assert not x.flags.c_contiguous
    np.testing.assert_allclose(net.run(x), np_run(net.weights, x, 3, 2), rtol=1e-12, atol=1e-12)
    net.reset()
    assert net.run([[1, 0, -1]]).shape == (1,)


def fd_grad(f, w: np.ndarray, h: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    g = np.zeros_like(w)
    for i in range(w.size):
        wp, wm = w.copy(), w.copy()
        wp[i] += h
        wm[i] -= h
        g[i] = (f(wp) - f(wm)) / (2 * h)
    return g


@pytest.mark.parametrize(("ni", "nw"), [(2, 2), (3, 4)])
def test_truncated_gradient_vs_finite_differences(ni: int, nw: int) -> None:
    net = sc.SRWNN(ni, nw, seed=11)
    net.run(signal(40, ni))
    mem, sens = net.memory, net.sensitivities
    assert np.abs(mem).max() > 1e-3
    x_n = np.array([0.3, -0.2, 0.5, 0.1][:ni])
    w0 = net.weights

    def y_of(w: np.ndarray) -> float:
        t = sc.SRWNN(ni, nw, weights=w)
        t.set_state(mem, sens)
        y, _ = t.gradient(x_n, mode="truncated")
        return y

    _, g = net.copy().gradient(x_n, mode="truncated")
    np.testing.assert_allclose(g, fd_grad(y_of, w0, 1e-6), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(("ni", "nw"), [(2, 2), (2, 3)])
def test_exact_gradient_vs_finite_differences_over_sequence(ni: int, nw: int) -> None:
    net = sc.SRWNN(ni, nw, seed=21)
    w = net.weights
    w[net.layout()["theta"]] = np.linspace(-1.2, 1.5, ni * nw)  # real self-feedback
    net.weights = w
    net.reset()
    x = signal(150, ni)
    net.run(x[:-1])
    _, g = net.gradient(x[-1], mode="exact")
    assert net.sensitivity_clips == 0

    def y_last(wv: np.ndarray) -> float:
        return float(sc.SRWNN(ni, nw, weights=wv).run(x)[-1])

    want = fd_grad(y_last, w, 1e-6)
    np.testing.assert_allclose(g, want, rtol=1e-6, atol=1e-7 * np.abs(want).max())
    # The truncated gradient is a different thing here.
    net.reset()
    net.run(x[:-1])
    _, gt = net.gradient(x[-1], mode="truncated")
    assert np.linalg.norm(gt - want) > 1e-3 * np.linalg.norm(want)


def test_gradient_linear_and_output_parts() -> None:
    net = sc.SRWNN.paper()
    y, g = net.gradient([0.01, -0.02])
    np.testing.assert_array_equal(g[:2], [0.01, -0.02])  # dy/da_k = x_k
    assert math.isfinite(y)


def test_save_load_round_trip_is_exact(tmp_path: Path) -> None:
    net = sc.SRWNN(3, 4, seed=5, d_min=0.01)
    w = net.weights
    w[0] = 0.1 + 0.2  # a float with a long repr
    w[5] = 1.0 / 3.0
    net.weights = w
    net.run(signal(33, 3))
    path = tmp_path / "net.json"
    net.save(path)
    back = sc.SRWNN.load(path)
    assert back.weights.tobytes() == net.weights.tobytes()
    assert back.memory.tobytes() == net.memory.tobytes()
    assert back.sensitivities.tobytes() == net.sensitivities.tobytes()
    assert (back.n_inputs, back.n_wavelons, back.d_min) == (3, 4, 0.01)
    x = signal(20, 3, phase=1.0)
    assert back.run(x).tobytes() == net.run(x).tobytes()
    text = path.read_text()
    assert '"format": "slidercrank.srwnn"' in text
    with pytest.raises(ValueError, match="format"):
        sc.SRWNN.from_dict({"format": "other"})
    d = net.to_dict()
    del d["weights"]
    with pytest.raises(ValueError, match="weights"):
        sc.SRWNN.from_dict(d)


def test_pickle_round_trip() -> None:
    net = sc.SRWNN(2, 3, seed=4)
    net.run(signal(10, 2))
    back = pickle.loads(pickle.dumps(net))
    assert back.weights.tobytes() == net.weights.tobytes()
    assert back.memory.tobytes() == net.memory.tobytes()


def test_copy_is_independent() -> None:
    net = sc.SRWNN(2, 2, seed=1)
    c = copy.deepcopy(net)
    c.weights = np.zeros(c.n_weights) + 0.5
    assert not np.array_equal(c.weights, net.weights)


def test_dilation_guard_is_visible() -> None:
    w = PAPER_W.copy()
    w[6] = 0.0
    w[7] = -1e-9
    net = sc.SRWNN(2, 2, weights=w, d_min=1e-3)
    np.testing.assert_array_equal(net.weights[6:8], [1e-3, -1e-3])
    assert np.isfinite(net.run(signal(10, 2))).all()


def test_bad_input_raises_naming_the_argument() -> None:
    net = sc.SRWNN(2, 2)
    with pytest.raises(ValueError, match=r"^x must have shape \(N, 2\)"):
        net.run(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="^x must be finite"):
        net.run([[0.0, np.nan]])
    with pytest.raises(TypeError, match="^x "):
        net.run("abc")
    with pytest.raises(ValueError, match=r"^x_n must have shape \(2,\)"):
        net.gradient([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="^x_n must be finite"):
        net.gradient([np.inf, 0.0])
    with pytest.raises(ValueError, match="^mode must be 'exact' or 'truncated'"):
        net.gradient([0.0, 0.0], mode="full")
    with pytest.raises(ValueError, match=r"^weights must have shape \(16,\)"):
        net.weights = np.zeros(15)
    with pytest.raises(ValueError, match="^weights must be finite"):
        net.weights = np.full(16, np.nan)
    with pytest.raises(ValueError, match="supported"):
        sc.SRWNN(7, 2)
    with pytest.raises(ValueError, match="^n_wavelons"):
        sc.SRWNN(2, 7)
    with pytest.raises(ValueError, match="^n_inputs"):
        sc.SRWNN(0, 2)
    with pytest.raises(TypeError, match="^n_inputs must be an integer"):
        sc.SRWNN(2.0, 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^d_min must be positive"):
        sc.SRWNN(2, 2, d_min=0.0)
    with pytest.raises(ValueError, match="^memory"):
        net.set_state(np.ones((2, 2)), np.zeros((2, 2, 3)))
    # A huge but finite input overflows z: rejected, state untouched.
    net.run(signal(5, 2))
    before = net.memory
    with pytest.raises(ValueError, match="non-finite"):
        net.run([[1e308, 0.0]])
    np.testing.assert_array_equal(net.memory, before)


def test_train_bad_arguments() -> None:
    net = sc.SRWNN(2, 2)
    x, y = signal(20, 2), np.zeros(20)
    with pytest.raises(ValueError, match="^y_target must have shape"):
        sc.train(net, x, np.zeros(19), epochs=1)
    with pytest.raises(ValueError, match="^x "):
        sc.train(net, np.zeros((20, 3)), y, epochs=1)
    with pytest.raises(ValueError, match="^x must be finite"):
        sc.train(net, np.full((20, 2), np.nan), y, epochs=1)
    with pytest.raises(ValueError, match="^y_target must be finite"):
        sc.train(net, x, np.full(20, np.inf), epochs=1)
    with pytest.raises(ValueError, match="unknown key"):
        sc.train(net, x, y, epochs=1, lr={"a": 0.1, "q": 0.1})
    with pytest.raises(ValueError, match="missing the key"):
        sc.train(net, x, y, epochs=1, lr={"a": 0.1})
    with pytest.raises(ValueError, match=r"^lr\['d'\] must be finite and >= 0"):
        sc.train(net, x, y, epochs=1, lr={"a": 0.1, "m": 0.1, "d": -1.0, "theta": 0.1, "w": 0.1})
    with pytest.raises(ValueError, match="^optimizer"):
        sc.train(net, x, y, epochs=1, optimizer="lbfgs")
    with pytest.raises(ValueError, match="^momentum"):
        sc.train(net, x, y, epochs=1, optimizer="momentum", momentum=1.0)
    with pytest.raises(ValueError, match="^epochs"):
        sc.train(net, x, y, epochs=-1)
    with pytest.raises(TypeError, match="^net"):
        sc.train("net", x, y)  # type: ignore[arg-type]
    # Divergence (too large a step) is reported against lr, weights from before the bad step.
    big = np.random.default_rng(0).normal(size=(500, 2)) * 3
    with pytest.raises(ValueError, match="^lr is too large"):
        sc.train(net, big, np.sin(big[:, 0]) * 1e6, epochs=5, lr=1e3)
    assert np.isfinite(net.weights).all()
    with pytest.raises(ValueError, match=r"^x\[1\] must have shape"):
        sc.train(net, [x, x[:, :1]], [y, y], epochs=1)


def teacher_set(teacher: sc.SRWNN, n_seq: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    xs = np.stack([signal(n, teacher.n_inputs, phase=s) for s in range(n_seq)])
    ys = []
    for xi in xs:
        teacher.reset()
        ys.append(teacher.run(xi))
    return xs, np.stack(ys)


def test_training_recovers_a_teacher_network() -> None:
    teacher = sc.SRWNN(2, 3, seed=5)
    xs, ys = teacher_set(teacher, 5, 300)
    student = sc.SRWNN(2, 3, weights=teacher.weights + 0.1 * np.cos(np.arange(teacher.n_weights)))
    l0 = student.evaluate(xs, ys)
    lr = {"a": 0.05, "m": 0.05, "d": 0.05, "theta": 0.05, "w": 0.05}
    hist = sc.train(student, xs, ys, epochs=150, lr=lr, seed=1)
    l1 = student.evaluate(xs, ys)
    assert hist.shape == (150,)
    assert hist[-1] < hist[0]
    # Stated bound: below 1e-5 and below 1e-3 of the starting loss.
    assert l1 < 1e-5 and l1 < 1e-3 * l0, (l0, l1)


def test_same_seed_same_result_and_callbacks() -> None:
    teacher = sc.SRWNN(2, 2, seed=6)
    xs, ys = teacher_set(teacher, 4, 80)
    x_list = list(xs)
    y_list = list(ys)

    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        s = sc.SRWNN(2, 2, seed=7)
        h = sc.train(s, x_list, y_list, epochs=8, lr=0.02, seed=seed, optimizer="adam")
        return h, s.weights

    a, b, c = run(3), run(3), run(4)
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
    assert a[1].tobytes() != c[1].tobytes()

    seen: list[tuple[int, float]] = []
    s = sc.SRWNN(2, 2, seed=7)
    h = sc.train(s, xs, ys, epochs=10, lr=0.02, callback=lambda e, loss: seen.append((e, loss)))
    assert [e for e, _ in seen] == list(range(10))
    np.testing.assert_array_equal([loss for _, loss in seen], h)
    # Returning False stops.
    h = sc.train(s, xs, ys, epochs=10, lr=0.02, callback=lambda e, loss: e < 2)
    assert h.shape == (3,)

    # An exception in the callback propagates.
    def boom(e: int, loss: float) -> None:
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        sc.train(s, xs, ys, epochs=5, callback=boom)
    # A progress bar does not change the result.
    s1, s2 = sc.SRWNN(2, 2, seed=7), sc.SRWNN(2, 2, seed=7)
    h1 = sc.train(s1, xs, ys, epochs=3, progress=True)
    h2 = sc.train(s2, xs, ys, epochs=3)
    np.testing.assert_array_equal(h1, h2)


def test_teacher_data_from_the_plant_and_extended_inputs_learn() -> None:
    x, y = sc.teacher_data(runs=2, t_final=1.0, dt=5e-3, seed=1)
    assert x.shape == (2, 200, 5) and y.shape == (2, 200)
    assert np.isfinite(x).all() and np.isfinite(y).all()
    # Tuned spec: e4 in mm (the teacher tracks within 20 mm), the reference inputs in [-1, 1],
    # the target in units of the tuned output scale (10 N: a few units).
    assert np.abs(x[..., 0]).max() < 20.0
    assert np.abs(x[..., 2:]).max() <= 1.0 + 1e-9
    assert 0.1 < np.sqrt(np.mean(y**2)) < 10.0
    xp, yp = sc.teacher_data(runs=2, t_final=1.0, dt=5e-3, seed=1, inputs="paper")
    assert xp.shape == (2, 200, 2)
    # Same runs: the paper's inputs are e4, de4 in SI units, its target the force in N.
    np.testing.assert_allclose(xp[..., 0] * 1e3, x[..., 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(yp, 10.0 * y, rtol=1e-12)
    # Scaled data, a (5, 8) network: training lowers the loss.
    net = sc.SRWNN(5, 8, seed=1)
    sx = np.sqrt(np.mean(x**2, axis=(0, 1)))
    l0 = net.evaluate(x / sx, y)
    sc.train(net, x / sx, y, epochs=40, lr=1e-3, optimizer="adam")
    assert net.evaluate(x / sx, y) < 0.5 * l0


def test_teacher_data_of_another_mechanism_with_noise() -> None:
    mech = sc.SliderCrank(l1=0.2, l2=0.45, lc1=0.1, lc2=0.2, m3=2.0)
    x, y = sc.teacher_data(mech=mech, runs=2, t_final=2.0, seed=3, inertia_range=(1.0, 1.0))
    # The reference spans this mechanism's stroke (0.4 m): a_d normalized by the tuned spec's
    # (a_d - 0.3) / 0.3 reaches (0 - 0.3) / 0.3 = -1 and (0.4 - 0.3) / 0.3 = 1/3.
    np.testing.assert_allclose([x[..., 2].min(), x[..., 2].max()], [-1.0, 1.0 / 3.0], atol=2e-3)
    # The teacher tracks this mechanism (its own nominal model): e4 below 1 mm after 0.5 s.
    assert np.abs(x[:, 500:, 0]).max() < 1.0
    xn, yn = sc.teacher_data(
        mech=mech, runs=2, t_final=2.0, seed=3, inertia_range=(1.0, 1.0), noise_std=[0, 0, 0, 1e-5]
    )
    np.testing.assert_array_equal(yn, y)  # the teacher acts on the true state
    d = (xn - x)[..., 0] * 1e-3  # the slider noise, m
    assert 0.9e-5 < np.std(d) < 1.1e-5
    assert not np.array_equal(xn[..., 1], x[..., 1])  # the observer sees the noise


def test_teacher_data_errors_name_the_argument() -> None:
    for kwargs, exc, pattern in [
        ({"inputs": "all"}, ValueError, "^inputs must be one of 'tuned', 'paper'"),
        ({"dt": -1.0}, ValueError, "^dt"),
        ({"t_final": 1e9}, ValueError, "^t_final"),
        ({"runs": 0}, ValueError, "^runs"),
        ({"runs": 1.5}, TypeError, "^runs"),
        ({"inertia_range": (1.2, 0.8)}, ValueError, "^inertia_range"),
        ({"inertia_range": 3}, TypeError, "^inertia_range"),
        ({"noise_std": -1.0}, ValueError, "^noise_std"),
        ({"noise_std": [1.0, 2.0]}, ValueError, "^noise_std"),
        ({"teacher": {"kq": 1.0}}, ValueError, "^teacher has unknown key"),
        ({"teacher": {"kp": -1.0}}, ValueError, "^kp"),
        ({"mech": "paper"}, TypeError, "^mech"),
        ({"reference": "sine"}, TypeError, "^reference must be a Sine"),
    ]:
        with pytest.raises(exc, match=pattern):
            sc.teacher_data(**({"runs": 1, "t_final": 0.1} | kwargs))  # type: ignore[arg-type]


def test_one_network_shared_by_threads_takes_turns() -> None:
    # Four threads run one network at once (run releases the GIL for long inputs): no
    # "Already borrowed"; the calls take turns, so the four outputs are those of four runs
    # one after the other (each carries the memory on), in some order.
    import concurrent.futures as cf

    net = sc.SRWNN(2, 3, seed=4)
    x = np.random.default_rng(0).normal(size=(20_000, 2))
    serial_net = net.copy()
    serial = [serial_net.run(x) for _ in range(4)]
    with cf.ThreadPoolExecutor(4) as ex:
        got = [f.result() for f in [ex.submit(net.run, x) for _ in range(4)]]
    # The first run starts from a zero memory, the later ones from the previous run's.
    assert not np.array_equal(serial[0], serial[1])
    remaining = list(range(4))
    for y in got:
        k = next(i for i in remaining if np.array_equal(y, serial[i]))
        remaining.remove(k)
    # Training in one thread while others read and run: no error either.
    xs, ys = x[None, :2000], np.sin(x[None, :2000, 0])
    with cf.ThreadPoolExecutor(3) as ex:
        fut = [
            ex.submit(sc.train, net, xs, ys, epochs=3),
            ex.submit(net.run, x),
            ex.submit(lambda: net.weights),
        ]
        for f in fut:
            f.result()
