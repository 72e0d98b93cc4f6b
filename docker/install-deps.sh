#!/usr/bin/env bash
# Installs the packages of docker/deps.txt that are missing, for the roles asked
# (default: build test runtime). Usage: docker/install-deps.sh [--list] [ROLE...]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
list_only=0
if [[ ${1:-} == --list ]]; then list_only=1; shift; fi
roles=("$@")
[[ ${#roles[@]} -gt 0 ]] || roles=(build test runtime)

wanted=()
while read -r pkg role _; do
  [[ -z $pkg || $pkg == \#* ]] && continue
  for r in "${roles[@]}"; do [[ $role == "$r" ]] && wanted+=("$pkg"); done
done <"$here/deps.txt"

if ((list_only)); then printf '%s\n' "${wanted[@]}"; exit 0; fi

missing=()
for pkg in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || missing+=("$pkg")
done
if ((${#missing[@]} == 0)); then
  echo "deps: all ${#wanted[@]} packages present"
  exit 0
fi
echo "deps: installing ${missing[*]}"
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null; then SUDO=sudo; else
    echo "deps: missing packages and not root; run as root: apt-get install ${missing[*]}" >&2
    exit 1
  fi
else SUDO=; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y --no-install-recommends "${missing[@]}"
