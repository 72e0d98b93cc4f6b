#!/usr/bin/env bash
# Writes MODULE.libs: the sonames of every library MODULE needs (its ldd closure), each after
# all of its own dependencies (sorted by the size of its own closure). image_io_module.cpp
# dlopens them one by one before the module: the dynamic loader holds its lock for a whole
# dlopen, and every pthread_create waits for that lock (to set up the new thread's TLS), so one
# dlopen of OpenImageIO's ~260 libraries would stall the CPU stages' thread starts for the whole
# load; one library at a time stalls them for one library's load at most. Only a speed-up: a
# missing or stale list loads the same module, in one dlopen. Usage: library_order.sh MODULE
set -euo pipefail
module=${1:?usage: library_order.sh MODULE}
out=$module.libs
tmp=$out.tmp.$$
ldd "$module" | awk '$2 == "=>" && $3 ~ /^\// {print $1, $3}' |
    while read -r name path; do
        echo "$(ldd "$path" 2>/dev/null | wc -l) $name"
    done | sort -n -s -k1,1 | awk '{print $2}' >"$tmp"
mv "$tmp" "$out"
