"""``slidercrank design``: a mechanism file validated by key, and a tiny design end to end
(seconds): every file written, the same seed gives the same files."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc
from slidercrank.cli import main
from slidercrank.design import load_mechanism_file

pytest.importorskip("optuna")

#: The C ABI's crate (its header, and the design fixture of its checks).
FFI = Path(__file__).resolve().parents[1] / "crates" / "slidercrank-ffi"

TINY = """\
[mechanism]
l1 = 0.15
l2 = 0.45
lc1 = 0.075
lc2 = 0.225
[actuator]
force_limit = 40
[references]
omega = 2.0
train = 2
tune = 1
held_out = 1
t_final = 1.0
[plants]
inertia_range = [0.8, 1.2]
monte_carlo = 2
[design]
seed = 3
budget = 2
epochs = 1
controllers = ["hybrid", "pid"]
"""


def test_a_tiny_design_writes_every_file_and_is_reproducible(tmp_path: Path) -> None:
    f = tmp_path / "small.toml"
    f.write_text(TINY)
    a = sc.design(f, tmp_path / "a", progress=False, log=None)
    assert main(["design", str(f), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(
        ["network_f64.srwnn", "network_f32.srwnn", "design.rs", "design.h", "report.md",
         "mech.toml", "tuned.json", "tracking.png", "monte_carlo.png", "tuning.png"]
    )  # fmt: skip
    for n in names:
        assert (tmp_path / "a" / n).read_bytes() == (tmp_path / "b" / n).read_bytes(), n
    # The network carries the mechanism's normalization, in both blobs.
    norm = sc.hybrid_normalization(sc.SliderCrank(l1=0.15, l2=0.45, lc1=0.075, lc2=0.225),
                                   omega=2.0)  # fmt: skip
    net = sc.SRWNN.from_bytes((tmp_path / "a" / "network_f64.srwnn").read_bytes())
    assert net == a.network and net.input_spec is not None
    assert net.input_spec["offset"] == norm["offset"]
    assert net.input_spec["output_scale"] == norm["output_scale"]
    assert sc.SRWNN.from_bytes((tmp_path / "a" / "network_f32.srwnn").read_bytes()).n_weights == 133
    report = (tmp_path / "a" / "report.md").read_text()
    assert "| hybrid |" in report and "| pid |" in report and "2 trials" in report
    assert {r["controller"] for r in a.table} == {"hybrid", "pid"}
    assert all(len(r.study.trials) == 2 for r in a.tuning.values())
    rs = (tmp_path / "a" / "design.rs").read_text()
    assert "pub const DESIGN_WEIGHTS_INPUTS" in rs and "pub const HYBRID_KB: f32" in rs
    assert "pub fn design_config() -> Result<(slidercrank_control::hybrid::HybridConfig" in rs
    # The header initializes the C ABI's ScDesign; its feature codes are the blob's (the
    # control crate's Feature::code), its gain the tuned one.
    h_text = (tmp_path / "a" / "design.h").read_text()
    assert "static const ScDesign SC_DESIGN = {" in h_text
    line = next(ln for ln in h_text.splitlines() if ".input_features = " in ln)
    codes = [int(v) for v in line.split("{")[1].split("}")[0].split(",")]
    assert codes == list((tmp_path / "a" / "network_f64.srwnn").read_bytes()[-9:-4])
    kb = next(ln for ln in h_text.splitlines() if ".kb_n_s_m = " in ln)
    assert np.float32(kb.split("= ")[1].rstrip("f,")) == np.float32(a.tuning["hybrid"].config.kb)
    cc = shutil.which("cc")
    if cc is not None:
        h = tmp_path / "a" / "design.h"
        c = tmp_path / "use.c"
        c.write_text('#include "design.h"\nfloat f(void) { return SC_DESIGN.weights[0] + '
                     "SC_DESIGN.input_scale[4] + SC_DESIGN.kb_n_s_m; }\n")  # fmt: skip
        subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only",
                        f"-I{h.parent}", f"-I{FFI / 'include'}", str(c)], check=True)  # fmt: skip


def test_the_c_abi_design_fixture_is_what_the_command_writes(tmp_path: Path) -> None:
    # `make ffi` and `make firmware` run the committed fixture; it must stay what the command
    # writes for its mechanism file (regenerate it as mech.toml says when the generator changes).
    fixture = FFI / "tests" / "design"
    sc.design(fixture / "mech.toml", tmp_path, progress=False, log=None)
    for n in ("design.h", "design.rs"):
        assert (tmp_path / n).read_text() == (fixture / n).read_text(), (
            f"{n} differs from {fixture / n}: regenerate it (see mech.toml there)"
        )


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[mechanism]\nl1 = 'long'\n", "mechanism.l1"),
        ("[mechanism]\nl1 = 0.5\nl2 = 0.4\n", "mechanism."),
        ("[mechanism]\nlength = 1.0\n", "mechanism.length"),
        ("[mechanism]\n[actuator]\nforce_limit = -1\n", "actuator.force_limit"),
        ("[mechanism]\n[plants]\ninertia_range = [1.3, 0.7]\n", "plants.inertia_range"),
        ("[mechanism]\n[design]\ncontrollers = ['lqr']\n", "design.controllers"),
        ("[mechanism]\n[design]\nbudget = 1.5\n", "design.budget"),
        ("[mechanism]\n[gearbox]\nratio = 2\n", "gearbox"),
        ("[actuator]\nforce_limit = 1\n", "mechanism"),
        ("[mechanism\n", "TOML"),
    ],
)
def test_bad_mechanism_files_name_the_key(tmp_path: Path, text: str, key: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        load_mechanism_file(f)
    assert main(["design", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
