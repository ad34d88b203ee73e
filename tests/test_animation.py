"""res.animate(): the frames, their size, and the slider drawn where the record says (read
back from the GIF's pixels, not only from the artists)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import slidercrank as sc
from slidercrank import figures

#: The slider's fill colour in the drawing (figures.draw_mechanism), RGB.
SLIDER_RGB = (0xE6, 0x9F, 0x00)


@pytest.fixture(scope="module")
def run() -> sc.SimulationResult:
    return sc.simulate("hybrid", t_final=1.0)


def _slider_columns(frame: Image.Image, x0: float, x1: float) -> np.ndarray:
    """Columns, within the mechanism panel, of the pixels of the slider's colour."""
    rgb = np.asarray(frame.convert("RGB"), dtype=float)
    near = np.linalg.norm(rgb - np.asarray(SLIDER_RGB, dtype=float), axis=2) < 30
    cols = np.flatnonzero(near.any(axis=0))
    return cols[(cols >= x0) & (cols <= x1)]


def test_frames_size_and_slider_position(run: sc.SimulationResult, tmp_path: Path) -> None:
    path = tmp_path / "run.gif"
    anim = run.animate(path, fps=8.0)
    duration = float(run.t[-1] - run.t[0])
    assert anim.frames == round(duration * 8.0) == 8
    with Image.open(path) as gif:
        assert gif.n_frames == anim.frames
        assert gif.size == anim.size == (800, 400)
        mech = sc.SliderCrank()
        slider_w_px = None
        for i in range(anim.frames):
            gif.seek(i)
            k = int(anim.samples[i])
            # The frame shows the last sample at or before its time.
            assert run.t[k] <= run.t[0] + i / 8.0 + 1e-9 < run.t[min(k + 1, len(run.t) - 1)] + 1e-9
            # The drawn slider's centre is the wrist pin of the record: a + l2 - l1.
            assert anim.slider_x[i] == pytest.approx(run.a[k] + mech.l2 - mech.l1, abs=1e-12)
            # ... and that is where the slider's pixels are in the written frame.
            cols = _slider_columns(gif, *anim.panel_px)
            assert cols.size > 10, i
            centre = 0.5 * (cols.min() + cols.max())
            assert centre == pytest.approx(anim.slider_px[i], abs=2.5), i
            slider_w_px = slider_w_px or cols.max() - cols.min()
    # The slider moves: over the first second of the sine it travels about 0.27 m.
    travel = max(anim.slider_x) - min(anim.slider_x)
    assert travel == pytest.approx(float(np.ptp(run.a[anim.samples])), rel=1e-9) and travel > 0.1
    assert max(anim.slider_px) - min(anim.slider_px) > slider_w_px


def test_refuses_a_record_of_another_mechanism(tmp_path: Path) -> None:
    # A record whose slider is moved by 0.1 m no longer fits the mechanism: refused, rather
    # than drawn with the rod stretched.
    bad = sc.simulate("hybrid", t_final=0.2)
    bad.q[:, 3] += 0.1
    with pytest.raises(ValueError, match="mech is not the run's plant"):
        bad.animate(tmp_path / "bad.gif")


def test_options_checked(run: sc.SimulationResult, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="fps"):
        run.animate(tmp_path / "x.gif", fps=0)
    with pytest.raises(TypeError, match="speed"):
        run.animate(tmp_path / "x.gif", speed="fast")
    with pytest.raises(ValueError, match="t_range"):
        run.animate(tmp_path / "x.gif", t_range=(0.5, 2.0))
    with pytest.raises(ValueError, match="mech is not the run's plant"):
        run.animate(tmp_path / "x.gif", mech=sc.SliderCrank(l1=0.2))
    with pytest.raises(TypeError, match="mech"):
        run.animate(tmp_path / "x.gif", mech="paper")
    if shutil.which("ffmpeg") is None:
        with pytest.raises(ValueError, match="ffmpeg"):
            run.animate(tmp_path / "x.mp4")


def test_t_range_and_speed(run: sc.SimulationResult, tmp_path: Path) -> None:
    anim = run.animate(tmp_path / "part.gif", fps=10.0, speed=2.0, t_range=(0.2, 0.8))
    assert anim.frames == 3  # 0.6 s of the run at 2x speed, 10 frames per second
    assert run.t[anim.samples[0]] == pytest.approx(0.2)


def test_mechanism_drawing_is_labelled() -> None:
    with figures.style():
        _, ax = figures.new_figure(1, 1)
        art = figures.draw_mechanism(ax, sc.SliderCrank(), 2.0, labels=True)
    texts = {t.get_text() for t in ax.texts}
    assert {"O", "A", "B", "slider", "θ1", "a", "F1"} <= texts
    assert any(t.startswith("crank, l1 = 0.3") for t in texts)
    assert any(t.startswith("connecting rod, l2 = 0.5") for t in texts)
    assert art.slider_x() == pytest.approx(sc.SliderCrank().slider_position(2.0) + 0.2)
