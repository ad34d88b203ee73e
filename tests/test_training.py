"""Training from Python on references of one's choice: teacher data along any closed-loop
reference (one or one per run), the reference family and its held-out set, the duty cycles,
and the tuned network's recipe (``slidercrank train-hybrid``)."""

from __future__ import annotations

import inspect
import math
import re
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc
from slidercrank import training

ROOT = Path(__file__).resolve().parents[1]
TUNED_WEIGHTS_RS = ROOT / "crates/slidercrank-control/src/hybrid/tuned_weights.rs"

# The tuned input spec (InputSpec::extended() of the control crate): e4 in mm, de4 in cm/s,
# the reference normalized by the paper's sine (offset 0.3 m, amplitude 0.3 m, 2.5133 rad/s).
W = 2.5133


def extended_inputs(rec: dict[str, np.ndarray]) -> np.ndarray:
    e4 = rec["a_ref"] - rec["q_meas"][..., 3]
    de4 = rec["da_ref"] - rec["qd_hat"][..., 3]
    return np.stack(
        [
            1e3 * e4,
            1e2 * de4,
            (rec["a_ref"] - 0.3) * (1.0 / 0.3),
            rec["da_ref"] * (1.0 / (0.3 * W)),
            rec["dda_ref"] * (1.0 / (0.3 * W * W)),
        ],
        axis=-1,
    )


def test_inputs_are_the_tuned_input_spec_on_the_recorded_samples() -> None:
    refs = [
        sc.MultiSine(offset=0.3, amplitudes=[0.1, 0.05], omegas=[2.2, 4.1], phases=[0.0, 0.3]),
        sc.PointToPoint(start=0.2, end=0.45, t_start=0.1, duration=0.6),
    ]
    x, y, rec = sc.teacher_data(
        reference=refs, runs=2, t_final=1.0, noise_std=[0, 0, 0, 1e-5], seed=5, record=True
    )
    assert x.shape == (2, 1000, 5) and y.shape == (2, 1000)
    for k in ("t", "a_ref", "theta1_ref", "force", "a"):
        assert rec[k].shape == (2, 1000)
    assert rec["q_meas"].shape == rec["qd_hat"].shape == (2, 1000, 4)
    np.testing.assert_allclose(x, extended_inputs(rec), rtol=1e-12, atol=1e-12)
    # The target is the teacher force over the tuned output scale (10 N).
    np.testing.assert_array_equal(y, rec["force"] / 10.0)
    # The recorded reference is each run's own reference, crank reference included.
    for i, r in enumerate(refs):
        s = r.sample(rec["t"][i])
        for k in ("a", "da", "dda", "theta1", "omega1", "alpha1"):
            np.testing.assert_allclose(rec[k + "_ref"][i], s[k], rtol=1e-12, atol=1e-12)
    # Measured, not true: the noise is in q_meas, the observer's estimate in qd_hat.
    assert 0.8e-5 < np.std(rec["q_meas"][..., 3] - rec["a"]) < 1.2e-5
    assert not np.array_equal(rec["qd_hat"][..., 3], rec["da"])


def test_the_teacher_tracks_a_list_of_point_to_point_moves() -> None:
    ends = [0.5, 0.15, 0.35]
    moves = [sc.PointToPoint(start=0.3, end=e, t_start=0.2, duration=0.8) for e in ends]
    _x, _y, rec = sc.teacher_data(
        reference=moves,
        runs=3,
        t_final=1.5,
        inertia_range=(0.8, 1.4),
        theta0_offset=0.0,
        omega0_offset=0.0,
        seed=2,
        record=True,
    )
    for i, e in enumerate(ends):
        assert rec["a_ref"][i, 0] == pytest.approx(0.3)
        assert rec["a_ref"][i, -1] == pytest.approx(e)
        # The teacher follows on a mismatched plant: within 2 mm all along, at the end point.
        assert np.abs(rec["a"][i] - rec["a_ref"][i]).max() < 2e-3
        assert rec["a"][i, -1] == pytest.approx(e, abs=1e-3)
    # The run's plant factor: drawn per run, in the range, and recorded.
    s = rec["inertia_scale"]
    assert s.shape == (3,) and np.all((s >= 0.8) & (s <= 1.4)) and len(set(s)) == 3
    # A heavier plant needs more force for the same move (compare at the same reference).
    i_lo, i_hi = int(np.argmin(s)), int(np.argmax(s))
    m_lo = sc.teacher_data(
        reference=moves[i_hi],
        runs=1,
        t_final=1.5,
        inertia_range=(s[i_lo], s[i_lo]),
        theta0_offset=0.0,
        omega0_offset=0.0,
        record=True,
    )[2]
    assert np.abs(m_lo["force"][0]).max() < np.abs(rec["force"][i_hi]).max()


def test_one_reference_serves_every_run_and_seeds_reproduce() -> None:
    r = sc.Sine(offset=0.3, amplitude=0.1, omega=3.0)
    kw = {"runs": 3, "t_final": 0.5, "noise_std": [0, 0, 0, 1e-5]}
    x1, y1, rec1 = sc.teacher_data(reference=r, seed=9, record=True, **kw)  # type: ignore[arg-type]
    x2, y2 = sc.teacher_data(reference=[r, r, r], seed=9, **kw)  # type: ignore[arg-type]
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_array_equal(y1, y2)
    x3, _y3, rec3 = sc.teacher_data(reference=r, seed=10, record=True, **kw)  # type: ignore[arg-type]
    assert not np.array_equal(x1, x3)
    assert not np.array_equal(rec1["inertia_scale"], rec3["inertia_scale"])
    # The plants depend on the seed only, not on the references.
    rec4 = sc.teacher_data(reference=sc.Sine(), seed=9, record=True, **kw)[2]  # type: ignore[arg-type]
    np.testing.assert_array_equal(rec1["inertia_scale"], rec4["inertia_scale"])


def test_bad_references_are_named() -> None:
    ok = sc.Sine(offset=0.3, amplitude=0.1, omega=2.0)
    out = sc.PointToPoint(start=0.3, end=0.7, duration=1.0)  # beyond the 0.6 m stroke
    base = {"runs": 4, "t_final": 0.1}
    with pytest.raises(ValueError, match=r"^reference must be one reference or a list of one "):
        sc.teacher_data(reference=[ok, ok], **base)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^reference\[3\]: point_to_point reference leaves"):
        sc.teacher_data(reference=[ok, ok, ok, out], **base)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^reference: point_to_point reference leaves"):
        sc.teacher_data(reference=out, **base)  # type: ignore[arg-type]
    # Fits the paper's stroke, not this mechanism's (0.4 m).
    small = sc.SliderCrank(l1=0.2, l2=0.45, lc1=0.1, lc2=0.2)
    with pytest.raises(ValueError, match=r"^reference\[1\]: sine reference leaves"):
        sc.teacher_data(mech=small, reference=[ok, sc.Sine()], runs=2, t_final=0.1)
    with pytest.raises(TypeError, match=r"^reference must be a Sine"):
        sc.teacher_data(reference="sine", **base)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^reference\[2\] must be a Sine"):
        sc.teacher_data(reference=[ok, ok, 0.3, ok], **base)  # type: ignore[list-item]
    with pytest.raises(TypeError, match=r"^record must be a bool"):
        sc.teacher_data(record=1, **base)  # type: ignore[call-overload]


# -------------------------------------------------------------------------------------------
# Duty cycles, the family, the held-out set
# -------------------------------------------------------------------------------------------


def test_duty_cycle_is_the_minimum_jerk_moves_with_dwells() -> None:
    r = training.duty_cycle([0.3, 0.55, 0.05], 0.9, 0.3, t_final=6.0)
    # Moves 0.3 -> 0.55, 0.55 -> 0.05, 0.05 -> 0.3 (back to the start), then again.
    legs = [(0.3, 0.55), (0.55, 0.05), (0.05, 0.3), (0.3, 0.55)]
    for k, (a, b) in enumerate(legs):
        t0 = 1.2 * k
        p2p = sc.PointToPoint(start=a, end=b, t_start=t0, duration=0.9)
        t = t0 + np.linspace(0.0, 1.2, 97)
        got, want = r.sample(t), p2p.sample(t)
        np.testing.assert_allclose(got["a"], want["a"], atol=1e-12)
        # The table's derivative estimates are second order in its 1 ms spacing, first order
        # at the ends of the moves where the jerk jumps (60 (b - a) / T^3 to 0): within 0.5%
        # of the peak acceleration there.
        np.testing.assert_allclose(got["da"], want["da"], atol=1e-5)
        peak = np.abs(want["dda"]).max()
        np.testing.assert_allclose(got["dda"], want["dda"], atol=5e-3 * peak)
        inner = (t > t0 + 0.01) & (t < t0 + 0.89)
        np.testing.assert_allclose(got["dda"][inner], want["dda"][inner], atol=1e-4 * peak)
    r.validate(sc.SliderCrank())
    with pytest.raises(ValueError, match="^points"):
        training.duty_cycle([0.3], 1.0, 0.0, t_final=1.0)
    with pytest.raises(ValueError, match="^dwell"):
        training.duty_cycle([0.3, 0.4], 1.0, -1.0, t_final=1.0)
    with pytest.raises(ValueError, match="^move_time"):
        training.duty_cycle([0.3, 0.4], 0.0, 0.1, t_final=1.0)


def test_held_out_set_is_the_fixed_one() -> None:
    h = training.held_out()
    assert [m.describe() for m in h] == [
        "sine 0.3 + 0.3 sin(3.1 t)",
        "sine 0.35 + 0.15 sin(1.9 t)",
        "sine 0.2 + 0.08 sin(4.5 t)",
        "point-to-point 0.1 -> 0.5 -> 0.1 m, 1.2 s moves, 0.5 s dwell",
        "point-to-point 0.3 -> 0.55 -> 0.05 -> 0.3 m, 0.9 s moves, 0.3 s dwell",
        "multi-sine 0.3 + 0.15 sin(2 t) + 0.08 sin(5.3 t + 1)",
        "multi-sine 0.25 + 0.1 sin(1.3 t) + 0.1 sin(3.7 t + 0.5) + 0.03 sin(7.1 t)",
    ]
    mech = sc.SliderCrank()
    for m in h:
        m.reference.validate(mech)


def test_the_training_family_is_valid_reproducible_and_excludes_the_held_out_set() -> None:
    mech = sc.SliderCrank()
    # The family of the shipped network: the size and seed slidercrank train-hybrid draws.
    n = inspect.signature(training.train_hybrid).parameters["n_references"].default
    fam = training.reference_family(n=n, seed=training.TRAIN_SEED)
    again = training.reference_family(n=n, seed=training.TRAIN_SEED)
    assert [m.params for m in fam] == [m.params for m in again]
    assert [m.params for m in training.reference_family(n=24, seed=1)] != [m.params for m in fam]
    assert {m.kind for m in fam} == set(training.FAMILY_KINDS)
    full = [m for m in fam if m.kind == "sine" and m.params["amplitude"] == 0.3]
    assert len(full) >= 2  # full-stroke sines through the dead centres
    held = training.held_out()
    for m in fam:
        m.reference.validate(mech)
        d = min(training.parameter_distance(m, h) for h in held)
        assert d >= training.HELD_OUT_DISTANCE, (m.describe(), d)
        if m.kind != "sine" or m.params["amplitude"] != 0.3:
            # Away from the dead centres by 5% of the stroke.
            a = m.reference.sample(np.arange(0.0, 10.0, 1e-3))["a"]
            assert a.min() >= 0.03 - 1e-9 and a.max() <= 0.57 + 1e-9, m.describe()
    # The teacher follows every reference within 40 N on the 1.5x plant (the family's bound).
    _x, _y, rec = sc.teacher_data(
        reference=[m.reference for m in fam],
        runs=n,
        t_final=10.0,
        dt=2e-3,
        inertia_range=(1.5, 1.5),
        observer=False,
        theta0_offset=0.0,
        omega0_offset=0.0,
        record=True,
    )
    assert np.abs(rec["force"]).max() <= 40.0
    # The distance can fail: a held-out reference, slightly changed, is near it.
    h2 = held[1]
    near = training.FamilyMember("sine", dict(h2.params, omega=2.0), sc.Sine(0.35, 0.15, 2.0))
    assert training.parameter_distance(near, h2) < training.HELD_OUT_DISTANCE


def test_the_family_redraws_what_it_must_exclude_and_what_the_actuator_cannot_follow() -> None:
    first = training.reference_family(n=1, seed=4, kinds=("multi_sine",), t_final=2.0)
    other = training.reference_family(
        n=1, seed=4, kinds=("multi_sine",), t_final=2.0, exclude=first
    )
    assert training.parameter_distance(first[0], other[0]) >= training.HELD_OUT_DISTANCE
    # With a 1 N actuator nothing fits.
    with pytest.raises(ValueError, match="no sine reference met the bounds"):
        training.reference_family(n=1, seed=4, kinds=("sine",), t_final=2.0, max_force=1.0)
    for kwargs, pattern in [
        ({"n": 0}, "^n must"),
        ({"seed": -1}, "^seed must"),
        ({"kinds": ("square",)}, "^kinds has unknown kind 'square'"),
        ({"heavy": 0.0}, "^heavy must"),
    ]:
        with pytest.raises(ValueError, match=pattern):
            training.reference_family(**kwargs)  # type: ignore[arg-type]


def test_a_family_for_another_mechanism_fits_its_stroke() -> None:
    small = sc.SliderCrank(l1=0.15, l2=0.4, lc1=0.075, lc2=0.2, m1=0.6, m2=0.6, m3=0.8)
    fam = training.reference_family(small, n=6, seed=3, t_final=4.0)
    for m in fam:
        m.reference.validate(small)
        a = m.reference.sample(np.arange(0.0, 4.0, 1e-2), small)["a"]
        assert a.min() >= 0.0 and a.max() <= small.stroke + 1e-12


# -------------------------------------------------------------------------------------------
# The tuned network's recipe
# -------------------------------------------------------------------------------------------


def test_a_short_run_of_the_recipe_fits_and_writes_rust(tmp_path: Path) -> None:
    r = training.train_hybrid(n_references=3, n_validation=2, epochs=6, t_final=2.0, progress=False)
    assert r.net.n_inputs == 5 and r.net.n_wavelons == 8 and len(r.loss) == 6
    assert np.all(np.isfinite(r.loss)) and r.loss[-1] < r.loss[0]
    assert r.validation_rms_N < r.untrained_validation_rms_N
    assert r.train_rms_N < r.force_rms_N
    src = training.tuned_weights_source(r, "slidercrank train-hybrid --out w.rs")
    assert "`slidercrank train-hybrid --out w.rs`" in src
    assert re.search(r"pub const TUNED_WEIGHTS: Weights<f64, 5, 8> =\s+Weights \{", src)
    assert "slidercrank_control::" not in src and "_CONFIG" not in src
    # The literals read back to the network's weights exactly.
    nums = [
        float(v)
        for v in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", re.split(r"=\s+Weights \{", src)[1])
    ]
    np.testing.assert_array_equal(nums, r.net.weights)


def test_cli_train_hybrid_writes_the_file(tmp_path: Path) -> None:
    from slidercrank.cli import main

    out = tmp_path / "w.rs"
    argv = [
        "train-hybrid",
        "--out",
        str(out),
        "--references",
        "3",
        "--validation",
        "1",
        "--epochs",
        "1",
        "--t-final",
        "1",
        "--quiet",
    ]
    assert main(argv) == 0
    text = out.read_text()
    assert text.startswith("//! Offline-trained SRWNN weights of the tuned hybrid preset")
    assert "--epochs 1" in text and "--references 3" in text
    assert main(["train-hybrid", "--out", str(out), "--epochs", "-1", "--quiet"]) == 2


def test_the_shipped_weights_come_from_the_cli_command() -> None:
    head = TUNED_WEIGHTS_RS.read_text().splitlines()[:6]
    assert any("`slidercrank train-hybrid --out" in line for line in head), head
    assert not (ROOT / "crates/slidercrank-sim/examples/train_hybrid.rs").exists()
    # The file is what SRWNN.tuned() loads.
    src = TUNED_WEIGHTS_RS.read_text()
    nums = [
        float(v)
        for v in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", re.split(r"=\s+Weights \{", src)[1])
    ]
    np.testing.assert_array_equal(nums, sc.SRWNN.tuned().weights)
    assert math.isfinite(sum(nums))
