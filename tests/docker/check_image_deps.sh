#!/usr/bin/env bash
# Checks, without a Docker engine, that docker/Dockerfile's packages are docker/deps.txt's:
#  (a) every package install in the Dockerfile goes through docker/install-deps.sh with roles
#      that deps.txt has, the image stage installs exactly the `runtime` role, and nothing comes
#      in any other way (apt-get/dpkg/pip/curl/wget in a RUN, ADD of a URL, COPY --from an
#      image, a base image other than debian:12);
#  (b) the runtime role is complete: every library the built binary links (ldd), and the ones
#      it opens at run time (its modules libtracevol_image_oiio.so and libtracevol_video_ffmpeg.so
#      beside it and what they link, the sonames core/render/*.cpp passes to dlopen, Mesa's EGL vendor and llvmpipe
#      driver), comes from a runtime package or from a Depends of one;
#  (c) no build-only package (-dev, or one also listed for build or test) is in the runtime role.
# Usage: check_image_deps.sh TRACEVOL_BINARY [REPO_ROOT]. Needs bash, ldd, ldconfig and dpkg.
set -uo pipefail

binary=${1:?usage: check_image_deps.sh TRACEVOL_BINARY [REPO_ROOT]}
root=${2:-$(cd "$(dirname "$0")/../.." && pwd)}
dockerfile=$root/docker/Dockerfile
deps=$root/docker/deps.txt
install=$root/docker/install-deps.sh
failures=()
fail() { failures+=("$*"); }

for f in "$binary" "$dockerfile" "$deps" "$install"; do
    [[ -f $f ]] || { echo "check_image_deps: no such file: $f" >&2; exit 2; }
done

# ---- (a) the Dockerfile installs nothing but deps.txt's roles ---------------------------------

declare -A known_roles=()
while read -r pkg role _; do
    [[ -z $pkg || $pkg == \#* ]] && continue
    known_roles[$role]=1
done <"$deps"

# Instructions with their continuation lines joined, comments dropped: "LINE<TAB>INSTRUCTION".
instructions=()
line_no=0 start=0 current=""
while IFS= read -r line || [[ -n $line ]]; do
    ((++line_no))
    if [[ -z $current ]]; then
        [[ $line =~ ^[[:space:]]*(#|$) ]] && continue
        start=$line_no
    elif [[ $line =~ ^[[:space:]]*# ]]; then
        continue  # a comment inside a continued instruction
    fi
    if [[ $line =~ \\[[:space:]]*$ ]]; then
        current+="${line%\\*} "
    else
        instructions+=("$start"$'\t'"$current$line")
        current=""
    fi
done <"$dockerfile"
[[ -n $current ]] && instructions+=("$start"$'\t'"$current")

# Package managers and downloaders that would bring software past deps.txt.
forbidden='(^|[^[:alnum:]_./-])(apt-get|apt|aptitude|dpkg|pip|pip3|pipx|conda|npm|gem|cargo|curl|wget|git)([[:space:]]|$)'
declare -A stages=()
stage_count=0 last_stage_line=0 runtime_installs=()
for entry in "${instructions[@]}"; do
    at=${entry%%$'\t'*}
    text=${entry#*$'\t'}
    keyword=$(awk '{print toupper($1)}' <<<"$text")
    where="docker/Dockerfile:$at"
    case $keyword in
        FROM)
            read -r _ image as name _ <<<"$text"
            if [[ -z ${stages[$image]:-} && ! $image =~ ^debian:12(-slim)?$ ]]; then
                fail "$where: base image '$image' is not debian:12 or debian:12-slim (or an earlier stage)"
            fi
            [[ ${as^^} == AS && -n $name ]] && stages[$name]=1
            stages[$stage_count]=1
            ((++stage_count))
            last_stage_line=$at
            runtime_installs=()
            ;;
        RUN)
            # Each install-deps.sh call with its arguments, up to the next shell separator.
            calls=$(grep -oE 'install-deps\.sh[^;&|)]*' <<<"$text" || true)
            rest=$(sed -E 's/install-deps\.sh[^;&|)]*//g' <<<"$text")
            if [[ $rest =~ $forbidden ]]; then
                fail "$where: '${BASH_REMATCH[2]}' in a RUN: packages come only from docker/install-deps.sh ROLE"
            fi
            while read -r _ args; do
                [[ -z ${args// /} && -z $calls ]] && continue
                read -ra words <<<"$args"
                roles=()
                for w in "${words[@]}"; do
                    if [[ $w == --list ]]; then continue; fi
                    if [[ -z ${known_roles[$w]:-} ]]; then
                        fail "$where: install-deps.sh role '$w' is not a role of docker/deps.txt"
                    fi
                    roles+=("$w")
                done
                if ((${#roles[@]} == 0)); then
                    fail "$where: install-deps.sh without a role installs every role; name them"
                fi
                runtime_installs+=("${roles[*]}")
            done <<<"$calls"
            ;;
        ADD | COPY)
            if [[ $text =~ --from=([^[:space:]]+) && -z ${stages[${BASH_REMATCH[1]}]:-} ]]; then
                fail "$where: $keyword --from=${BASH_REMATCH[1]} copies from an image, not a stage of this file"
            fi
            if [[ $keyword == ADD && $text =~ (https?://|git@|ftp://) ]]; then
                fail "$where: ADD of a URL downloads software past docker/deps.txt"
            fi
            ;;
    esac
done
if ((stage_count == 0)); then
    fail "docker/Dockerfile: no FROM"
elif [[ ${runtime_installs[*]:-} != runtime ]]; then
    fail "docker/Dockerfile:$last_stage_line: the image stage must install exactly the runtime" \
        "role (install-deps.sh runtime), found: '${runtime_installs[*]:-nothing}'"
fi

# ---- (c) no build-only package in the runtime role --------------------------------------------

mapfile -t runtime < <(bash "$install" --list runtime)
mapfile -t build_only < <(bash "$install" --list build test)
((${#runtime[@]} > 0)) || fail "docker/deps.txt: the runtime role is empty"
for p in "${runtime[@]}"; do
    [[ $p == *-dev || $p == *-dbg ]] && fail "docker/deps.txt: '$p' is a development package in the runtime role"
    for b in "${build_only[@]}"; do
        [[ $p == "$b" ]] && fail "docker/deps.txt: '$p' is listed for build or test and for runtime"
    done
done

# ---- (b) the runtime role covers what the binary loads ----------------------------------------

# The closure of the runtime role over Depends and Pre-Depends of the installed packages
# (alternatives and virtual packages count through whichever installed package satisfies them).
declare -A depends=() provides=() installed=() closure=()
while IFS=$'\t' read -r pkg status dep pre prov; do
    [[ $status == "install ok installed" ]] || continue
    installed[$pkg]=1
    depends[$pkg]="$dep, $pre"
    IFS=',' read -ra ps <<<"$prov"
    for v in "${ps[@]}"; do
        v=${v%%(*}
        v=${v// /}
        [[ -n $v ]] && provides[$v]+=" $pkg"
    done
done < <(dpkg-query -W -f='${Package}\t${Status}\t${Depends}\t${Pre-Depends}\t${Provides}\n')

queue=()
for p in "${runtime[@]}"; do
    if [[ -z ${installed[$p]:-} ]]; then
        fail "docker/deps.txt: runtime package '$p' is not installed here, so what it brings" \
            "cannot be checked (bash docker/install-deps.sh runtime)"
        continue
    fi
    closure[$p]=1
    queue+=("$p")
done
while ((${#queue[@]} > 0)); do
    p=${queue[0]}
    queue=("${queue[@]:1}")
    IFS=',|' read -ra alternatives <<<"${depends[$p]}"
    for a in "${alternatives[@]}"; do
        a=${a%%(*}
        a=${a%%:*}  # "python3:any"
        a=${a// /}
        [[ -z $a ]] && continue
        for q in $a ${provides[$a]:-}; do
            if [[ -n ${installed[$q]:-} && -z ${closure[$q]:-} ]]; then
                closure[$q]=1
                queue+=("$q")
            fi
        done
    done
done

# What the binary needs at run time: its ldd closure, plus the libraries it dlopens and theirs.
libs=()
add_ldd() {  # FILE: every library ldd resolves for it
    local out
    out=$(ldd "$1" 2>&1) || true
    while read -r line; do
        if [[ $line == *"not found"* ]]; then
            fail "${1#"$root"/}: ldd: ${line%% *} not found"
        elif [[ $line =~ =\>\ (/[^ ]+) ]]; then
            libs+=("${BASH_REMATCH[1]}")
        elif [[ $line =~ ^(/[^ ]+)\ \( ]]; then
            libs+=("${BASH_REMATCH[1]}")  # the dynamic loader
        fi
    done <<<"$out"
}
add_ldd "$binary"
# The modules the binary opens with dlopen, built beside it: images (OpenImageIO) on first use,
# videos (FFmpeg) when one is written.
for name in libtracevol_image_oiio.so libtracevol_video_ffmpeg.so; do
    module=$(dirname "$binary")/$name
    if [[ -f $module ]]; then
        add_ldd "$module"
    else
        fail "$module (a module the binary opens with dlopen) is missing"
    fi
done

# Sonames the render backends dlopen (core/render/*.cpp), so that a new one is checked too.
mapfile -t opened < <(find "$root/core/render" -name '*.cpp' ! -name '*_test.cpp' -exec cat {} + |
    grep -v '^ *//' |
    grep -ohE '"lib[A-Za-z0-9_+-]+\.so\.[0-9]+"' | tr -d '"' | sort -u)
# glvnd's libEGL loads Mesa's vendor library (named in 50_mesa.json), which loads llvmpipe.
opened+=(libEGL_mesa.so.0)
for so in "${opened[@]}"; do
    path=$(ldconfig -p | awk -v so="$so" '$1 == so && /x86-64|64bit|AArch64/ {print $NF; exit}')
    [[ -z $path ]] && path=$(ldconfig -p | awk -v so="$so" '$1 == so {print $NF; exit}')
    if [[ -z $path ]]; then
        fail "$so (opened at run time) is not installed: ldconfig -p does not list it"
    else
        libs+=("$path")
        add_ldd "$path"
    fi
done
multiarch=$(dirname "$(ldconfig -p | awk '$1 == "libc.so.6" {print $NF; exit}')")
dri=""
for d in "/usr${multiarch#/usr}/dri" "$multiarch/dri" /usr/lib/dri; do
    [[ -f $d/swrast_dri.so ]] && { dri=$d/swrast_dri.so; break; }
done
if [[ -z $dri ]]; then
    fail "swrast_dri.so (Mesa's llvmpipe, loaded by libEGL_mesa) is not installed"
else
    libs+=("$dri")
    add_ldd "$dri"
fi
vendor=/usr/share/glvnd/egl_vendor.d/50_mesa.json
[[ -f $vendor ]] && libs+=("$vendor") || fail "$vendor (glvnd's pointer to Mesa's EGL) is missing"

# Owning packages, asked in one dpkg -S call. A file may be recorded under /lib or /usr/lib
# (merged /usr) or under the name a symlink points to, so each is asked under all of them.
declare -A seen=() candidates=()
asked=()
for l in "${libs[@]}"; do
    [[ -n ${seen[$l]:-} ]] && continue
    seen[$l]=1
    real=$(readlink -f "$l")
    c=()
    for p in "$l" "$real"; do
        c+=("$p")
        if [[ $p == /usr/* ]]; then c+=("${p#/usr}"); else c+=("/usr$p"); fi
    done
    candidates[$l]="${c[*]}"
    asked+=("${c[@]}")
done
declare -A owner=()
while read -r line; do
    [[ $line == diversion* || $line != *": /"* ]] && continue
    pkgs=${line%%: /*}
    file=/${line#*: /}
    pkgs=${pkgs// /}
    owner[$file]=${pkgs//,/ }
done < <(printf '%s\n' "${asked[@]}" | sort -u | xargs -d '\n' dpkg -S 2>/dev/null)

checked=0
declare -A used=()
for l in "${!candidates[@]}"; do
    pkgs=""
    for c in ${candidates[$l]}; do
        [[ -n ${owner[$c]:-} ]] && { pkgs=${owner[$c]}; break; }
    done
    if [[ -z $pkgs ]]; then
        fail "$l: no installed package owns it (dpkg -S); a library outside the package list"
        continue
    fi
    ok=0 names=()
    for p in $pkgs; do
        p=${p%%:*}  # "libosmesa6:amd64"
        names+=("$p")
        [[ -n ${closure[$p]:-} ]] && { ok=1; used[$p]=1; }
    done
    ((ok)) || fail "$l comes from '${names[*]}', which is neither in the runtime role of" \
        "docker/deps.txt nor a Depends of one"
    ((++checked))
done

if ((${#failures[@]} > 0)); then
    printf 'check_image_deps: %s\n' "${failures[@]}" >&2
    echo "check_image_deps: FAILED (${#failures[@]} problems)" >&2
    exit 1
fi
echo "check_image_deps: ok: ${#instructions[@]} Dockerfile instructions install only through" \
    "install-deps.sh; $checked files the binary loads come from ${#used[@]} packages, all in the" \
    "Depends closure (${#closure[@]} packages) of the ${#runtime[@]} runtime packages"
