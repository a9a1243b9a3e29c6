#!/usr/bin/env bash
# Installs what beamseg needs on Debian (run as root, or it uses sudo): lavapipe, the Vulkan
# loader, the Khronos validation layer, glslang and a font for the plots.
#
# lavapipe comes from Mesa 25.0 or later: the same shaders run 1.1-1.8x faster on it than on
# Debian 12's Mesa 22.3, with the same images bit for bit (docs/lavapipe.md, "The driver").
# Debian 13 ships Mesa 25 itself; on Debian 12 the script enables bookworm-backports, with the
# mirror that the machine's own apt sources already use, and takes Mesa from there.
# A cold process pays 11-16 ms more on Mesa 25 (its pipelines take longer to create), so one
# that renders a single small image is a little slower there: BEAMSEG_MESA=distro keeps the
# release's own Mesa.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
say() { echo "install-deps: $*" >&2; }

# shellcheck disable=SC1091
codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
mesa_from=()
if [ "$codename" = bookworm ] && [ "${BEAMSEG_MESA:-}" != distro ]; then
    list=/etc/apt/sources.list.d/beamseg-backports.list
    if [ ! -f "$list" ] && ! grep -rqs 'bookworm-backports' /etc/apt/sources.list /etc/apt/sources.list.d/; then
        # The first Debian mirror of the main suite, from a deb822 file or a one-line list.
        uri=$(awk '/^URIs:/ {u = $2} /^Suites:/ && / bookworm( |$)/ && u != "" {print u; exit}' \
            /etc/apt/sources.list.d/*.sources 2>/dev/null || true)
        if [ -z "$uri" ]; then
            uri=$(awk '{sub(/\[[^]]*\] */, "")} $1 == "deb" && $3 == "bookworm" {print $2; exit}' \
                /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null || true)
        fi
        if [ -z "$uri" ]; then
            say "no apt source for bookworm found to take the mirror from;"
            say "enable bookworm-backports yourself (Mesa 25 comes from there) and run this again"
            exit 1
        fi
        echo "deb $uri bookworm-backports main" | $SUDO tee "$list" >/dev/null
        say "enabled bookworm-backports ($list) for Mesa 25"
    fi
    mesa_from=(-t bookworm-backports)
fi

$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${mesa_from[@]}" mesa-vulkan-drivers >/dev/null
$SUDO apt-get install -y -qq --no-install-recommends \
    libvulkan1 vulkan-validationlayers glslang-tools fonts-dejavu-core ca-certificates >/dev/null

version=$(dpkg-query -W -f '${Version}' mesa-vulkan-drivers)
major=${version%%.*}
major=${major#*:}
if [ "$major" -lt 25 ]; then
    say "mesa-vulkan-drivers $version is installed; beamseg's figures are for Mesa 25 or later"
else
    say "mesa-vulkan-drivers $version"
fi
