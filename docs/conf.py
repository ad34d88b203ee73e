"""Sphinx configuration of the slidercrank documentation site (``make docs``).

Sphinx rather than MkDocs: sphinx-gallery runs ``examples/`` and captures their output and
figures (mkdocs-gallery is its port and lags behind it), MyST renders the project's existing
Markdown pages unchanged, and myst-nb executes the tutorial notebook during the build, failing
it on any error. See ``about-this-site.md``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

from gallery_scraper import FileScraper, gallery_argv  # noqa: E402

import slidercrank  # noqa: E402

project = "slidercrank"
author = "The slidercrank developers"
copyright = "2026, The slidercrank developers"
release = version = slidercrank.__version__ if hasattr(slidercrank, "__version__") else "0.1.0"

extensions = ["myst_nb", "sphinx_gallery.gen_gallery"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb", ".rst": "restructuredtext"}
exclude_patterns = [
    "_build",
    "api",
    "_ext",
    "gallery/*.ipynb",
    "gallery/*.py",
    "**.zip",
    "gallery/sg_execution_times.rst",
]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
# The Markdown pages link to the sources (``crates/...``, ``tests/...``) by relative path;
# those are not pages of the site.
suppress_warnings = ["myst.xref_missing", "myst.header"]

# The tutorial runs in the build; an error in a cell fails the build.
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_execution_in_temp = True

html_theme = "furo"
html_title = "slidercrank"
html_static_path: list[str] = []

_OUT = Path(os.environ.get("SLIDERCRANK_GALLERY_OUT", HERE / "_build" / "gallery-out"))
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "gallery",
    # Run these; the others (the Optuna re-tuning, the scenario table) are not in the gallery.
    "filename_pattern": (
        r"/(reproduction|own_scenario|train_your_own|generalization|sweep|demo)\.py$"
    ),
    "ignore_pattern": r"(retune_baselines|scenarios_table)\.py$",
    "within_subsection_order": "FileNameSortKey",
    "image_scrapers": (FileScraper(_OUT),),
    "reset_argv": gallery_argv(_OUT),
    "abort_on_example_error": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "min_reported_time": 1e9,
}
