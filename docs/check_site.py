"""The documentation site, checked in a real headless browser (``make site-check``).

Opens every page of the built site (``docs/_build/html``) that is reachable from its entry
page, in headless Chromium through Selenium and the Debian ``chromium-driver``, and fails if

* a page does not load (no ``<title>``, or Chromium shows its own error page);
* an image on a page does not appear (``<img>`` not complete or with zero natural width);
* a link to a file of the site leads nowhere (the file does not exist), or a link to an
  anchor of a page names an id the page does not have.

The Sphinx pages and the pdoc pages are crawled; rustdoc's pages (hundreds, generated, with
their own link checks under ``-D warnings``) are only checked as link targets.

    python docs/check_site.py [docs/_build/html]
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

#: Pages under these folders are link targets only (not crawled).
NOT_CRAWLED = ("rust/",)
#: Pages the crawl must reach from the entry page (the site's parts), and the Rust entry pages
#: that must exist.
REQUIRED = ("tutorial.html", "gallery/index.html", "firmware-guide.html", "api/slidercrank.html",
            "gallery/reproduction.html")  # fmt: skip
RUST = ("rust/slidercrank_control/index.html", "rust/slidercrank_sim/index.html")


def _driver() -> object:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--allow-file-access-from-files", "--window-size=1280,900"):  # fmt: skip
        opts.add_argument(a)
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    if binary is None:
        sys.exit("check_site: no chromium on PATH (make site-check installs it)")
    opts.binary_location = binary
    driver = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    return webdriver.Chrome(service=Service(driver), options=opts)


_PAGE_JS = """
const imgs = [...document.images]
    .map(i => [i.currentSrc || i.src, i.complete && i.naturalWidth > 0]);
const links = [...document.querySelectorAll('a[href]')].map(a => a.href);
const ids = [...document.querySelectorAll('[id]')].map(e => e.id)
    .concat([...document.querySelectorAll('a[name]')].map(e => e.name));
return [document.title, imgs, links, ids, document.readyState];
"""


def main(argv: list[str]) -> int:
    root = Path(argv[0] if argv else "docs/_build/html").resolve()
    entry = root / "index.html"
    if not entry.is_file():
        print(f"check_site: no site at {entry} (run make docs)", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    drv = _driver()
    errors: list[str] = []
    todo = [entry]
    seen: set[Path] = set()
    anchors: dict[Path, set[str]] = {}
    wanted: list[tuple[Path, Path, str]] = []  # (page, target, fragment)
    n_images = 0
    try:
        while todo:
            page = todo.pop()
            if page in seen:
                continue
            seen.add(page)
            rel = page.relative_to(root).as_posix()
            drv.get(page.as_uri())  # type: ignore[attr-defined]
            title, imgs, links, ids, state = drv.execute_script(_PAGE_JS)  # type: ignore[attr-defined]
            anchors[page] = set(ids)
            if state != "complete" or not title:
                errors.append(f"{rel}: did not load (state {state!r}, title {title!r})")
                continue
            for src, ok in imgs:
                n_images += 1
                if not ok:
                    errors.append(f"{rel}: image does not appear: {src}")
            for href in links:
                url, frag = urldefrag(href)
                u = urlparse(url)
                if u.scheme != "file":
                    continue  # the site's external links (docs.rs, the repository)
                target = Path(unquote(u.path))
                if target.is_dir():
                    target = target / "index.html"
                try:
                    trel = target.relative_to(root).as_posix()
                except ValueError:
                    errors.append(f"{rel}: link leaves the site: {href}")
                    continue
                if not target.exists():
                    errors.append(f"{rel}: broken link: {trel}")
                    continue
                if target.suffix == ".html":
                    if frag:
                        wanted.append((page, target, unquote(frag)))
                    if not trel.startswith(NOT_CRAWLED):
                        todo.append(target)
        # Anchors on pages that were not crawled (rustdoc's) are not checked.
        for page, target, frag in wanted:
            if target in anchors and frag not in anchors[target]:
                errors.append(
                    f"{page.relative_to(root).as_posix()}: no anchor #{frag} in "
                    f"{target.relative_to(root).as_posix()}"
                )
    finally:
        drv.quit()  # type: ignore[attr-defined]
    crawled = {p.relative_to(root).as_posix() for p in seen}
    errors += [f"{r}: not reached from index.html" for r in REQUIRED if r not in crawled]
    errors += [f"{r}: missing" for r in RUST if not (root / r).is_file()]
    for e in errors:
        print(f"check_site: {e}", file=sys.stderr)
    print(
        f"check_site: {len(seen)} pages loaded in headless Chromium, {n_images} images, "
        f"{len(errors)} problems ({time.perf_counter() - t0:.1f} s)"
    )
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
