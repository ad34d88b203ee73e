"""The hybrid's normalization derived from the mechanism (docs/normalization.md) and carried
by the network: weight blob version 2, ``SRWNN.input_spec``, ``to_rust``, teacher data and the
closed loop. Version-1 blobs still load, with the preset's normalization."""

from __future__ import annotations

import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc

FIXTURES = Path(__file__).resolve().parents[1] / "crates/slidercrank-control/tests/fixtures"
SMALL = {"l1": 0.15, "l2": 0.45, "lc1": 0.075, "lc2": 0.225}


def test_the_paper_mechanism_gives_the_tuned_constants() -> None:
    n = sc.hybrid_normalization()
    assert n["features"] == ["e4", "de4", "ref_pos", "ref_vel", "ref_acc"]
    # InputSpec::extended's constants, bit for bit (as hybrid.rs computes them).
    assert n["offset"] == [0.0, 0.0, 0.3, 0.0, 0.0]
    assert n["scale"] == [1e3, 1e2, 1.0 / 0.3, 1.0 / (0.3 * 2.5133), 1.0 / (0.3 * 2.5133 * 2.5133)]
    assert n["output_scale"] == 10.0
    assert n["force_rms"] == pytest.approx(7.9, abs=0.1)
    # ... which is what the shipped tuned network carries.
    spec = sc.SRWNN.tuned().input_spec
    assert spec is not None
    assert {k: spec[k] for k in ("features", "offset", "scale", "output_scale")} == {
        k: n[k] for k in ("features", "offset", "scale", "output_scale")
    }


def test_the_derivation_follows_the_documented_equations() -> None:
    mech = sc.SliderCrank(**SMALL)
    omega, kappa, rate = 2.0, 1.0 / 600.0, 10.0
    n = sc.hybrid_normalization(mech, omega=omega, force_limit=40.0)
    s = mech.stroke
    h = s / 2
    assert n["offset"][2] == pytest.approx(h, rel=1e-15)
    expected = [1 / (kappa * s), 1 / (kappa * s * rate), 1 / h, 1 / (h * omega), 1 / (h * omega**2)]
    np.testing.assert_allclose(n["scale"], expected, rtol=1e-14)
    # c_y = min(F_max, up125(F_rms)).
    f = n["force_rms"]
    up = min(v * 10.0**k for k in range(-3, 4) for v in (1, 2, 5) if v * 10.0**k >= f)
    assert n["output_scale"] == pytest.approx(min(40.0, up))
    # The limit caps it; the rules are arguments.
    assert sc.hybrid_normalization(mech, omega=omega, force_limit=0.5)["output_scale"] == 0.5
    fine = sc.hybrid_normalization(mech, omega=omega, error_fraction=kappa / 2)
    assert fine["scale"][0] == pytest.approx(2 * n["scale"][0])
    # Heavier plant, larger force: twice the masses and inertias, twice F_rms.
    heavy = sc.hybrid_normalization(mech.scaled_inertia(2.0), omega=omega)
    assert heavy["force_rms"] == pytest.approx(2 * f, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"omega": 0.0}, "omega"), ({"force_limit": -1.0}, "force_limit"),
     ({"error_rate": math.nan}, "error_rate"), ({"error_fraction": 0.0}, "error_fraction")],
)  # fmt: skip
def test_bad_arguments_are_named(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        sc.hybrid_normalization(**kwargs)


def test_version_1_and_version_2_blobs_both_load() -> None:
    # A version-1 blob (the committed fixture, written before version 2): no normalization.
    v1 = (FIXTURES / "trained_3x4_f64.srwnn").read_bytes()
    assert struct.unpack_from("<H", v1, 4)[0] == 1
    net1 = sc.SRWNN.from_bytes(v1)
    assert net1.input_spec is None
    assert net1.to_bytes() == v1
    # The tuned network carries its normalization: version 2, read back equal in both dtypes.
    tuned = sc.SRWNN.tuned()
    for dtype, size in (("f64", 8), ("f32", 4)):
        b = tuned.to_bytes(dtype)
        assert struct.unpack_from("<H", b, 4)[0] == 2
        assert len(b) == 16 + (2 + tuned.n_weights + 1 + 2 * 5) * size + 5 + 4
        assert struct.unpack_from("<I", b, len(b) - 4)[0] == zlib.crc32(b[:-4])
        assert list(b[-9:-4]) == [0, 1, 3, 4, 5]  # e4, de4, ref_pos, ref_vel, ref_acc
        back = sc.SRWNN.from_bytes(b)
        assert back.input_spec is not None
        assert back.input_spec["output_scale"] == 10.0
        if dtype == "f64":
            assert back == tuned and back.input_spec == tuned.input_spec
    # A derived spec round-trips; removing it goes back to version 1.
    spec = sc.hybrid_normalization(sc.SliderCrank(**SMALL), omega=2.0)
    net = tuned.with_input_spec(spec)
    assert sc.SRWNN.from_bytes(net.to_bytes()).input_spec == net.input_spec
    assert net.input_spec["offset"][2] == pytest.approx(0.15)
    bare = net.with_input_spec(None)
    assert bare.input_spec is None and struct.unpack_from("<H", bare.to_bytes(), 4)[0] == 1


def test_bad_input_specs_are_refused_by_name() -> None:
    net = sc.SRWNN.tuned()
    spec = sc.hybrid_normalization()
    with pytest.raises(ValueError, match="features"):
        net.with_input_spec({**spec, "features": ["e4"] * 4})
    with pytest.raises(ValueError, match="features"):
        net.with_input_spec({**spec, "features": ["e4", "de4", "ref_pos", "ref_vel", "jerk"]})
    with pytest.raises(ValueError, match="scale"):
        net.with_input_spec({**spec, "scale": [1.0, 0.0, 1.0, 1.0, 1.0]})
    with pytest.raises(ValueError, match="output_scale"):
        net.with_input_spec({**spec, "output_scale": -1.0})
    with pytest.raises(ValueError, match="lacks"):
        net.with_input_spec({"features": spec["features"]})
    # A corrupted feature code is refused with the blob's checksum fixed.
    b = bytearray(net.to_bytes())
    b[-5] = 99
    b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])))
    with pytest.raises(ValueError, match="feature code 99"):
        sc.SRWNN.from_bytes(bytes(b))


def test_to_rust_carries_the_input_spec() -> None:
    src = sc.SRWNN.tuned().to_rust("DESIGNED")
    assert "pub const DESIGNED_INPUTS: slidercrank_control::hybrid::InputSpec<f64, 5>" in src
    assert "slidercrank_control::hybrid::Feature::RefAcc" in src
    assert "pub const DESIGNED_OUTPUT_SCALE: f64 = 10.0;" in src
    assert "_INPUTS" not in sc.SRWNN.paper().to_rust("PAPER")


def test_teacher_data_with_the_paper_spec_equals_the_tuned_inputs() -> None:
    kw = {"runs": 1, "t_final": 0.3, "seed": 3}
    x0, y0 = sc.teacher_data(**kw)
    x1, y1 = sc.teacher_data(**kw, input_spec=sc.hybrid_normalization())
    np.testing.assert_array_equal(x0, x1)
    np.testing.assert_array_equal(y0, y1)
    # Another mechanism's spec puts the reference features in [-1, 1] on its full stroke.
    mech = sc.SliderCrank(**SMALL)
    spec = sc.hybrid_normalization(mech, omega=2.0)
    ref = sc.Sine(offset=0.15, amplitude=0.15, omega=2.0)
    x, _ = sc.teacher_data(mech=mech, reference=ref, input_spec=spec, **kw)
    assert np.abs(x[0, :, 2:]).max() <= 1.0 + 1e-9
    with pytest.raises(ValueError, match="input_spec"):
        sc.teacher_data(**kw, input_spec={"features": ["e4"]})


def test_the_closed_loop_runs_with_the_network_normalization() -> None:
    kw = {"t_final": 0.5, "noise_std": [0, 0, 0, 1e-5], "seed": 2}
    default = sc.simulate("hybrid", **kw)
    given = sc.simulate(sc.HybridConfig(network=sc.SRWNN.tuned()), **kw)
    assert given == default
    spec = dict(sc.SRWNN.tuned().input_spec or {})
    spec["output_scale"] = 20.0
    doubled = sc.simulate(
        sc.HybridConfig(network=sc.SRWNN.tuned().with_input_spec(spec), adapt=False), **kw
    )
    plain = sc.simulate(sc.HybridConfig(adapt=False), **kw)
    assert doubled.u_nn[0] == pytest.approx(2 * plain.u_nn[0], rel=1e-12)
    assert plain.u_nn[0] != 0.0
