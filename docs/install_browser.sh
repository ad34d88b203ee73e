#!/usr/bin/env bash
# Debian's chromium and chromium-driver for the site check (docs/check_site.py), installed with
# apt-get when missing (as root; CI is root). Selenium drives them; nothing is downloaded but
# Debian's packages.
set -euo pipefail
if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then
    exit 0
fi
if [[ $(id -u) -ne 0 ]] || ! command -v apt-get >/dev/null; then
    echo "site-check: install Debian's chromium and chromium-driver (needs root and apt-get)" >&2
    exit 1
fi
echo "site-check: installing chromium and chromium-driver (apt-get)"
export DEBIAN_FRONTEND=noninteractive
mkdir -p target
{ apt-get update -qq && apt-get install -y -qq --no-install-recommends chromium chromium-driver fonts-dejavu-core; } \
    >target/apt-chromium.log 2>&1 || {
    echo "site-check: apt-get failed (target/apt-chromium.log)" >&2
    exit 1
}
