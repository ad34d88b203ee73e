"""Export of an SRWNN for firmware: the weight blob (``to_bytes``/``from_bytes``), the Rust
constant (``to_rust``) and the tuned network (``SRWNN.tuned``).

The Rust side of the round trip is ``crates/slidercrank-control/tests/export.rs``: it loads the
fixtures this file writes (``python tests/test_export.py --write-fixtures``) with the firmware
crate's ``Srwnn::from_le_bytes``, compiles the generated constant with ``include!``, and checks
the outputs recorded here bit for bit. The tests below check that the committed fixtures are
still what this package reads and writes.
"""

from __future__ import annotations

import re
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc

FIXTURES = Path(__file__).resolve().parents[1] / "crates/slidercrank-control/tests/fixtures"
STEM = "trained_3x4"


def fixture_network() -> tuple[sc.SRWNN, np.ndarray]:
    """A (3, 4) network trained with ``sc.train`` (seeded) on the outputs of a teacher
    network with self-feedback, and the inputs the fixture records."""
    teacher = sc.SRWNN(3, 4, seed=11)
    w = teacher.weights
    w[teacher.layout()["theta"]] = np.linspace(-0.6, 0.6, 12)
    teacher.weights = w
    t = np.arange(400)[:, None] * 0.01
    k = np.arange(3)[None, :]
    xs = np.stack([np.sin((1.1 + 0.6 * k) * t + 0.9 * k + s) for s in range(4)])
    ys = []
    for x in xs:
        teacher.reset()
        ys.append(teacher.run(x))
    net = sc.SRWNN(3, 4, seed=12)
    w = net.weights
    w[net.layout()["theta"]] = 0.1
    net.weights = w
    sc.train(net, xs, np.stack(ys), epochs=30, lr=3e-3, optimizer="adam", seed=3)
    x_io = np.stack([np.sin(0.05 * np.arange(200) * (1 + j) + j) for j in range(3)], axis=1)
    return net, x_io


def io_lines(net: sc.SRWNN, x: np.ndarray) -> str:
    """One line per sample: the inputs and the output as f64 bit patterns (hex)."""
    net = net.copy()
    net.reset()
    y = net.run(x)
    rows = np.column_stack([x, y])
    return "".join(" ".join(f"{v:016x}" for v in row.view(np.uint64)) + "\n" for row in rows)


def write_fixtures() -> None:
    net, x = fixture_network()
    FIXTURES.mkdir(parents=True, exist_ok=True)
    (FIXTURES / f"{STEM}_f64.srwnn").write_bytes(net.to_bytes("f64"))
    (FIXTURES / f"{STEM}_f32.srwnn").write_bytes(net.to_bytes("f32"))
    (FIXTURES / f"{STEM}.rs").write_text(net.to_rust("TRAINED"), encoding="utf-8")
    (FIXTURES / f"{STEM}_io.txt").write_text(io_lines(net, x), encoding="utf-8")


def test_committed_fixtures_are_what_python_reads_and_writes() -> None:
    blob = (FIXTURES / f"{STEM}_f64.srwnn").read_bytes()
    net = sc.SRWNN.from_bytes(blob)
    assert net.to_bytes("f64") == blob
    assert net.to_bytes("f32") == (FIXTURES / f"{STEM}_f32.srwnn").read_bytes()
    assert net.to_rust("TRAINED") == (FIXTURES / f"{STEM}.rs").read_text(encoding="utf-8")
    lines = (FIXTURES / f"{STEM}_io.txt").read_text(encoding="utf-8").splitlines()
    bits = np.array([[int(h, 16) for h in ln.split()] for ln in lines], dtype=np.uint64)
    rows = bits.view(np.float64)
    # The outputs Rust checks are the ones this build computes, bit for bit.
    np.testing.assert_array_equal(net.run(rows[:, :3]).view(np.uint64), bits[:, 3])


def test_a_network_trained_here_round_trips_exactly() -> None:
    net, x = fixture_network()
    back = sc.SRWNN.from_bytes(net.to_bytes())
    assert back == net
    np.testing.assert_array_equal(back.run(x), net.run(x))
    # bytearray and memoryview work too.
    blob = net.to_bytes()
    assert sc.SRWNN.from_bytes(bytearray(blob)) == sc.SRWNN.from_bytes(memoryview(blob))
    # f32: the weights rounded to nearest, read back exactly.
    n32 = sc.SRWNN.from_bytes(net.to_bytes("f32"))
    np.testing.assert_array_equal(n32.weights, net.weights.astype(np.float32).astype(np.float64))
    assert n32 != net
    assert n32.to_bytes("f32") == net.to_bytes("f32")


def test_blob_layout_matches_the_documentation() -> None:
    net = sc.SRWNN(2, 3, seed=4, d_min=2e-3, sensitivity_limit=1e6)
    for dtype, code, fmt in (("f64", 8, "d"), ("f32", 4, "f")):
        b = net.to_bytes(dtype)
        n = net.n_weights
        assert len(b) == 16 + (2 + n) * code + 4
        magic, version, dt, reserved, ni, nw, length = struct.unpack_from("<4sHBBHHI", b)
        assert (magic, version, dt, reserved, ni, nw, length) == (b"SRWN", 1, code, 0, 2, 3, n)
        vals = struct.unpack_from(f"<{n + 2}{fmt}", b, 16)
        cast = np.float64 if dtype == "f64" else np.float32
        np.testing.assert_array_equal(vals[2:], net.weights.astype(cast))
        assert vals[:2] == (cast(2e-3), cast(1e6))
        (crc,) = struct.unpack_from("<I", b, len(b) - 4)
        assert crc == zlib.crc32(b[:-4])  # the checksum is zlib's CRC-32


NAN = struct.pack("<d", float("nan"))


def reseal(b: bytearray) -> bytes:
    b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])))
    return bytes(b)


@pytest.mark.parametrize(
    ("edit", "reason"),
    [
        (lambda b: b[:10], "shorter than the 16-byte header"),
        (lambda b: b"XXXX" + b[4:], "magic"),
        (lambda b: b[:4] + b"\x03\x00" + b[6:], "format version 3"),
        # Version 2 exists (with a normalization): a version-1 body is too short for it.
        (lambda b: b[:4] + b"\x02\x00" + b[6:], "header implies"),
        (lambda b: b[:6] + b"\x05" + b[7:], "unknown dtype code 5"),
        (lambda b: b[:-1], "header implies"),
        (lambda b: b + b"\x00", "header implies"),
        (lambda b: b[:20] + bytes([b[20] ^ 1]) + b[21:], "corrupted"),
        (lambda b: reseal(bytearray(b[:40] + NAN + b[48:])), r"non-finite weight \(flat index 1\)"),
        (lambda b: reseal(bytearray(b[:24] + NAN + b[32:])), "sensitivity_limit"),
        (lambda b: reseal(bytearray(b[:16] + struct.pack("<d", 0.0) + b[24:])), "d_min"),
    ],
)
def test_bad_blobs_are_value_errors(edit: object, reason: str) -> None:
    blob = sc.SRWNN.paper().to_bytes()
    with pytest.raises(ValueError, match=f"^data is not a valid SRWNN weight blob: .*{reason}"):
        sc.SRWNN.from_bytes(edit(blob))  # type: ignore[operator]


def test_unsupported_sizes_and_bad_arguments() -> None:
    # A valid blob of a size this build does not instantiate (7 inputs).
    ni, nw = 7, 1
    n = ni + 3 * ni * nw + nw
    b = bytearray(struct.pack("<4sHBBHHI", b"SRWN", 1, 8, 0, ni, nw, n))
    b += struct.pack("<2d", 1e-3, 1e8) + struct.pack(f"<{n}d", *([1.0] * n)) + b"\0\0\0\0"
    with pytest.raises(ValueError, match="^data .*size this build does not support"):
        sc.SRWNN.from_bytes(reseal(b))
    with pytest.raises(TypeError, match="^data must be bytes"):
        sc.SRWNN.from_bytes("SRWN")  # type: ignore[arg-type]
    net = sc.SRWNN.paper()
    with pytest.raises(ValueError, match="^dtype must be 'f32' or 'f64'"):
        net.to_bytes("f16")
    with pytest.raises(TypeError, match="^dtype"):
        net.to_bytes(4)  # type: ignore[arg-type]
    big = sc.SRWNN(2, 2, weights=np.full(16, 1e300))
    with pytest.raises(ValueError, match="^dtype .*cannot hold the weight at index 0 "):
        big.to_bytes("f32")
    assert sc.SRWNN.from_bytes(big.to_bytes("f64")) == big
    for bad in ("", "1X", "fn", "_", "a-b", "Ä"):
        with pytest.raises(ValueError, match="^name must be a Rust identifier"):
            net.to_rust(bad)
    with pytest.raises(TypeError, match="^name"):
        net.to_rust(3)  # type: ignore[arg-type]


def test_to_rust_is_bit_exact_text() -> None:
    net = sc.SRWNN(2, 3, seed=8)
    src = net.to_rust("MY_NET")
    assert "pub const MY_NET: slidercrank_control::srwnn::Weights<f64, 2, 3>" in src
    assert "pub const MY_NET_CONFIG: slidercrank_control::srwnn::SrwnnConfig<f64>" in src
    # Every weight appears as the shortest literal that reads back to the same double.
    body = src.split("Weights {", 1)[1].split("};", 1)[0]
    for part in ("a:", "m:", "d:", "theta:", "w:"):
        assert part in body
    nums = [
        float(tok)
        for tok in body.replace("[", " ").replace("]", " ").replace(",", " ").split()
        if tok[0].isdigit() or tok[0] == "-"
    ]
    np.testing.assert_array_equal(nums, net.weights)
    src32 = net.to_rust("MY_NET", dtype="f32")
    assert "Weights<f32, 2, 3>" in src32 and "SrwnnConfig<f32>" in src32


def test_equality_covers_weights_configuration_and_state() -> None:
    a, b = sc.SRWNN(2, 2, seed=1), sc.SRWNN(2, 2, seed=1)
    assert a == b and a != sc.SRWNN(2, 2, seed=2) and a != sc.SRWNN(2, 3, seed=1)
    assert a != sc.SRWNN(2, 2, seed=1, d_min=2e-3)
    assert (a == "net") is False
    a.run(np.ones((3, 2)))
    assert a != b  # memory differs: the next outputs would differ
    a.reset()
    assert a == b
    with pytest.raises(TypeError):
        hash(a)


def test_tuned_network_is_the_tuned_hybrids() -> None:
    net = sc.SRWNN.tuned()
    assert (net.n_inputs, net.n_wavelons) == (5, 8)
    # The shipped constant (tuned_weights.rs, written by slidercrank train-hybrid).
    src = (
        Path(__file__).resolve().parents[1] / "crates/slidercrank-control/src/hybrid/"
        "tuned_weights.rs"
    ).read_text()
    body = re.split(r"=\s+Weights \{", src)[1]
    np.testing.assert_array_equal(
        net.weights, [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", body)]
    )
    assert not np.any(net.parts()["theta"])
    assert sc.SRWNN.tuned() == net
    # It was trained on teacher data along a family of references: on references of the
    # family drawn with the validation seed it explains most of the force over all runs
    # (measured: RMS error 0.29 of the RMS force; an untrained network of this size leaves 0.93).
    from slidercrank import training

    fam = training.reference_family(n=3, seed=training.VALIDATION_SEED, t_final=3.0)
    x, y = sc.teacher_data(
        reference=[m.reference for m in fam],
        runs=3,
        t_final=3.0,
        seed=2,
        theta0_offset=0.0,
        omega0_offset=0.0,
        noise_std=[0, 0, 0, 1e-5],
    )
    err = np.sqrt(2 * net.evaluate(x[:, 500:], y[:, 500:]))
    ratio = err / np.sqrt(np.mean(y[:, 500:] ** 2))
    assert ratio < 0.5, ratio
    untrained = sc.SRWNN(5, 8, seed=1)
    assert np.sqrt(np.mean((untrained.run(x[0]) - y[0]) ** 2)) > 0.8 * np.sqrt(np.mean(y[0] ** 2))


if __name__ == "__main__":
    if sys.argv[1:] == ["--write-fixtures"]:
        write_fixtures()
        print(f"wrote the fixtures in {FIXTURES}")
    else:
        sys.exit("usage: python tests/test_export.py --write-fixtures")
