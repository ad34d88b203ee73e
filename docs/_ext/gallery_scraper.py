"""The gallery's glue: what arguments each example runs with, and a scraper that puts the
images an example wrote to disk (PNG and GIF) into its page.

The examples write their figures with ``slidercrank.figures.save`` into ``--out``; they do not
leave pyplot figures open, so sphinx-gallery's matplotlib scraper would find nothing.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

# Small settings, so that the whole gallery runs in about a minute: (arguments, output).
_ARGS: dict[str, list[str]] = {
    "reproduction": ["--t-final", "3", "--dpi", "100"],
    "own_scenario": ["--t-final", "5"],
    "train_your_own": ["--quick", "--no-progress"],
    "generalization": ["--mc", "12", "--no-check"],
    "sweep": ["--t-final", "5", "--draws", "2"],
    "demo": ["--t-final", "5"],
}


class gallery_argv:
    """``reset_argv``: the example's arguments, its output folder under ``out``."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)

    def __repr__(self) -> str:  # stable, so Sphinx's environment is not rebuilt for nothing
        return f"gallery_argv({str(self.out)!r})"

    def __call__(self, gallery_conf: dict[str, Any], script_vars: dict[str, Any]) -> list[str]:
        name = Path(script_vars["src_file"]).stem
        out = self.out / name
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        # Where each example's --out points: a folder, or the one file it writes.
        target = {
            "train_your_own": out / "train_your_own.png",
            "generalization": out / "generalization.md",
        }.get(name, out)
        extra = ["--fig", str(out / "generalization.png")] if name == "generalization" else []
        return ["--out", str(target), *_ARGS.get(name, []), *extra]


class FileScraper:
    """Moves the PNG and GIF files an example wrote into its ``--out`` folder into the
    gallery (sorted by name: the summary and the animation come with the figures)."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)

    def __repr__(self) -> str:
        return f"FileScraper({str(self.out)!r})"

    def __call__(self, block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
        from sphinx_gallery.scrapers import figure_rst

        name = Path(block_vars["src_file"]).stem
        found = sorted((self.out / name).glob("*.png")) + sorted((self.out / name).glob("*.gif"))
        images = []
        it = block_vars["image_path_iterator"]
        for f in found:
            if f.suffix == ".gif" and name == "reproduction":
                # The entry page shows the reproduction's animation.
                front = Path(gallery_conf["src_dir"]) / "_generated" / f.name
                front.parent.mkdir(exist_ok=True)
                shutil.copy(f, front)
            dest = Path(next(it)).with_suffix(f.suffix)
            shutil.move(str(f), dest)
            images.append(str(dest))
        return figure_rst(images, gallery_conf["src_dir"])
