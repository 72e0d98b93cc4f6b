#!/usr/bin/env bash
# Checks the README's set-up on a fresh Debian 12: debootstraps a minimal bookworm root,
# copies the committed tree (git archive HEAD) into it and runs `make test` there in a chroot,
# as root, the way the README says. No Docker needed; needs root, debootstrap and the network.
# Usage: docker/check-fresh-debian.sh [ROOT_DIR] (default: a new folder under /tmp, removed
# afterwards unless KEEP=1). MIRROR overrides http://deb.debian.org/debian.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
root=${1:-$(mktemp -d /tmp/tracevol-fresh.XXXXXX)}
mirror=${MIRROR:-http://deb.debian.org/debian}
[[ $(id -u) -eq 0 ]] || { echo "check-fresh-debian: run as root (debootstrap, chroot)" >&2; exit 2; }
command -v debootstrap >/dev/null || { echo "check-fresh-debian: apt-get install debootstrap" >&2; exit 2; }

mounted=()
cleanup() {
    for ((i = ${#mounted[@]} - 1; i >= 0; --i)); do umount -l "${mounted[$i]}" || true; done
    [[ ${KEEP:-0} == 1 ]] || rm -rf --one-file-system "$root"
}
trap cleanup EXIT

if [[ ! -x $root/bin/bash ]]; then
    echo "check-fresh-debian: debootstrap bookworm into $root"
    debootstrap --variant=minbase bookworm "$root" "$mirror"
fi
for d in proc sys dev; do
    mount --bind "/$d" "$root/$d"
    mounted+=("$root/$d")
done
cp /etc/resolv.conf "$root/etc/resolv.conf"
rm -rf "$root/src"
mkdir -p "$root/src"
git -C "$repo" archive HEAD | tar -x -C "$root/src"

in_root() { chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root "$@"; }
# The README's test command, as it stands there (a fresh Debian 12 has no make: the script
# installs it with the rest).
echo "check-fresh-debian: the README's test command in the fresh root"
in_root bash -c 'cd /src && bash docker/install-deps.sh && make test'
echo "check-fresh-debian: ok"
