#!/usr/bin/env bash
# One-command setup of the vswt workspace (idempotent; a no-op run takes a few seconds).
#
#   1. checks the system tools (python3.11, cmake, ninja, g++); installs them with
#      apt-get when missing and running as root, else stops with the fix;
#   2. creates .venv (python3.11 -m venv) if missing or broken;
#   3. installs exactly the locks: uv (pinned and hashed in requirements.lock) with pip,
#      then requirements.lock and, with --no-deps, requirements-nodeps.lock with uv, every
#      file's hash checked (skipped when the locks' hash matches the stamp; `make lock`
#      regenerates the locks from requirements*.txt);
#   4. rewrites the ROS wheels' exported CMake files to this venv's Python and numpy
#      include dirs (tools/fix_ament_cmake_paths.py, idempotent);
#   5. builds every ament_cmake package in src/ (vswt_interfaces) with cmake + ninja in
#      build/<pkg> and installs it into the venv prefix (skipped when unchanged);
#   6. installs every ament_python package src/*/setup.py into the venv, non-editable
#      (pip --no-deps --no-build-isolation), reinstalling only the changed ones.
#
# Stamps (content hashes) live in .venv/.vswt-stamps, so they go away with the venv.
# Environment: PYTHON (interpreter for the venv, default python3.11), VENV (default .venv).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

PYTHON="${PYTHON:-python3.11}"
VENV="${VENV:-$ROOT/.venv}"
case "$VENV" in /*) ;; *) VENV="$ROOT/$VENV" ;; esac
STAMPS="$VENV/.vswt-stamps"
BUILD="$ROOT/build"
LOGS="$BUILD/logs"
T0=$SECONDS

say() { echo "[setup] $*"; }
die() { echo "[setup] error: $*" >&2; exit 1; }

# Never let anything started here talk to a graph off this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1

hash_files() {  # hash_files FILE... -> one sha256 of names and contents (missing files count)
  local f
  for f in "$@"; do
    if [ -f "$f" ]; then printf '%s %s\n' "$f" "$(sha256sum <"$f" | cut -d' ' -f1)"
    else printf '%s MISSING\n' "$f"; fi
  done | sha256sum | cut -d' ' -f1
}

hash_tree() {  # hash_tree DIR -> sha256 over every file below DIR, build leftovers excluded
  (cd "$1" && find . \( -name build -o -name '*.egg-info' -o -name __pycache__ \
      -o -name .pytest_cache -o -name .hypothesis \) -prune -o -type f -print0 \
    | LC_ALL=C sort -z | xargs -0 -r sha256sum) | sha256sum | cut -d' ' -f1
}

stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPS"; printf '%s\n' "$2" >"$STAMPS/$1"; }

run_logged() {  # run_logged LOG WHAT CMD... : output to LOG, its tail on failure
  local log="$1" what="$2"; shift 2
  mkdir -p "$(dirname "$log")"
  if ! "$@" >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    die "$what failed (full log: ${log#"$ROOT"/})"
  fi
}

# ---------------------------------------------------------------- 1. system tools
missing_cmds=() missing_pkgs=()
command -v cmake >/dev/null 2>&1 || { missing_cmds+=(cmake); missing_pkgs+=(cmake); }
command -v ninja >/dev/null 2>&1 || { missing_cmds+=(ninja); missing_pkgs+=(ninja-build); }
command -v g++ >/dev/null 2>&1 || { missing_cmds+=(g++); missing_pkgs+=(g++); }
command -v gcc >/dev/null 2>&1 || { missing_cmds+=(gcc); missing_pkgs+=(gcc); }
if [ ${#missing_cmds[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    say "installing missing system tools: ${missing_cmds[*]} (apt-get)"
    run_logged "$LOGS/apt.log" "apt-get install ${missing_pkgs[*]}" \
      env DEBIAN_FRONTEND=noninteractive sh -c \
      "apt-get update && apt-get install -y --no-install-recommends ${missing_pkgs[*]}"
    for c in "${missing_cmds[@]}"; do
      command -v "$c" >/dev/null 2>&1 \
        || die "$c still not found after apt-get install ${missing_pkgs[*]}; fix: put it on PATH"
    done
  else
    die "${missing_cmds[*]} not found; fix: sudo apt-get install ${missing_pkgs[*]}"
  fi
fi
command -v "$PYTHON" >/dev/null 2>&1 \
  || die "$PYTHON not found; fix: install Python 3.11 (Debian: apt-get install python3.11 python3.11-venv python3.11-dev) or set PYTHON=/path/to/python3.11"
"$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
  || die "$PYTHON is not Python 3.11 (the ROS 2 wheels are cp311); fix: set PYTHON=/path/to/python3.11"

# ---------------------------------------------------------------- 2. venv
if ! "$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' >/dev/null 2>&1; then
  [ -e "$VENV" ] && { say "removing broken venv ${VENV#"$ROOT"/}"; rm -rf "$VENV"; }
  say "creating venv ${VENV#"$ROOT"/} ($("$PYTHON" -c 'import sys; print(sys.version.split()[0])'))"
  run_logged "$LOGS/venv.log" "python3.11 -m venv" "$PYTHON" -m venv "$VENV"
  "$VENV/bin/python" -c 'import ensurepip' >/dev/null 2>&1 || [ -x "$VENV/bin/pip" ] \
    || die "venv has no pip; fix: apt-get install python3.11-venv"
fi
VPY="$VENV/bin/python"
export AMENT_PREFIX_PATH="$VENV"

# ---------------------------------------------------------------- 3. requirements
# Exactly the locks (`make lock` makes them from requirements*.txt): every transitive
# dependency pinned with its hashes. uv, itself locked in requirements.lock, is installed
# first by pip with its hashes; it then installs requirements.lock and, without their
# declared dependencies, requirements-nodeps.lock. It copies files into the venv (never
# hard links into its cache: step 4 rewrites installed files in place).
REQ_HASH="$(hash_files requirements.lock requirements-nodeps.lock)-$("$VPY" -c 'import sys; print(sys.version.split()[0])')"
if ! stamp_ok requirements "$REQ_HASH"; then
  say "installing the locked Python requirements (requirements.lock, hashes checked; the first run takes a minute or two)"
  mkdir -p "$BUILD"
  awk '/^uv==/ {p = 1} p {print} p && !/\\$/ {exit}' requirements.lock >"$BUILD/uv-requirement.txt"
  grep -q '^uv==' "$BUILD/uv-requirement.txt" || die "requirements.lock does not lock uv; fix: make lock"
  run_logged "$LOGS/pip-uv.log" "pip install uv (requirements.lock, --require-hashes)" \
    "$VPY" -m pip install --no-deps --require-hashes -r "$BUILD/uv-requirement.txt"
  UV=(env UV_LINK_MODE=copy "$VENV/bin/uv" pip install --python "$VPY" --require-hashes --compile-bytecode)
  run_logged "$LOGS/pip-requirements.log" "uv pip install -r requirements.lock" \
    "${UV[@]}" -r requirements.lock
  run_logged "$LOGS/pip-requirements-nodeps.log" "uv pip install --no-deps -r requirements-nodeps.lock" \
    "${UV[@]}" --no-deps -r requirements-nodeps.lock
  stamp_set requirements "$REQ_HASH"
else
  say "Python requirements up to date"
fi

# ---------------------------------------------------------------- 4. CMake path rewrite
"$VPY" "$ROOT/tools/fix_ament_cmake_paths.py" "$VENV" \
  || die "rewriting the wheels' CMake include paths failed"

# ---------------------------------------------------------------- 5. ament_cmake packages
cmake_pkgs=()
for d in src/*/; do
  d="${d%/}"
  [ -f "$d/CMakeLists.txt" ] && [ -f "$d/package.xml" ] && [ ! -f "$d/setup.py" ] && cmake_pkgs+=("$d")
done
# Interface packages first: everything else may depend on them.
IFS=$'\n' read -r -d '' -a cmake_pkgs < <(printf '%s\n' "${cmake_pkgs[@]}" \
  | awk '{print (/_interfaces$/ ? 0 : 1) "\t" $0}' | LC_ALL=C sort | cut -f2; printf '\0') || true
for d in "${cmake_pkgs[@]}"; do
  [ -n "$d" ] || continue
  pkg="$(basename "$d")"
  h="$(hash_tree "$d")-$REQ_HASH-$VENV-$(hash_files tools/setup_workspace.sh)"
  if stamp_ok "cmake-$pkg" "$h"; then
    say "$pkg up to date"
    continue
  fi
  say "building $pkg (cmake + ninja, ~10-20 s)"
  bdir="$BUILD/$pkg"
  # Reuse the build dir only for content edits: a build dir configured for another
  # source/prefix cannot be reused, and one from before a file was added or removed
  # keeps generated code of deleted interfaces (which `cmake --install` would copy).
  files_now="$(cd "$d" && find . -type f | LC_ALL=C sort | sha256sum | cut -d' ' -f1)"
  if [ ! -f "$bdir/CMakeCache.txt" ] \
     || ! grep -qxF "CMAKE_INSTALL_PREFIX:PATH=$VENV" "$bdir/CMakeCache.txt" \
     || ! grep -qxF "CMAKE_HOME_DIRECTORY:INTERNAL=$ROOT/$d" "$bdir/CMakeCache.txt" \
     || [ "$(cat "$bdir/.vswt-files" 2>/dev/null)" != "$files_now" ]; then
    rm -rf "$bdir"
  fi
  # Remove what the previous build installed, so nothing stale (a deleted .msg) survives.
  if [ -f "$STAMPS/cmake-$pkg.manifest" ]; then
    while IFS= read -r f; do
      case "$f" in "$VENV"/*) rm -f "$f" ;; esac
    done <"$STAMPS/cmake-$pkg.manifest"
    rm -f "$STAMPS/cmake-$pkg" "$STAMPS/cmake-$pkg.manifest"
  fi
  run_logged "$LOGS/$pkg.log" "building $pkg" sh -c '
    set -e
    cmake -S "$1" -B "$2" -G Ninja \
      -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_INSTALL_PREFIX="$3" \
      -DCMAKE_PREFIX_PATH="$3" \
      -DPython3_EXECUTABLE="$3/bin/python" \
      -DPython3_FIND_VIRTUALENV=ONLY \
      -DBUILD_TESTING=OFF
    cmake --build "$2"
    cmake --install "$2"
  ' sh "$ROOT/$d" "$bdir" "$VENV"
  printf '%s\n' "$files_now" >"$bdir/.vswt-files"
  mkdir -p "$STAMPS"
  cp "$bdir/install_manifest.txt" "$STAMPS/cmake-$pkg.manifest"
  stamp_set "cmake-$pkg" "$h"
done

# ---------------------------------------------------------------- 6. ament_python packages
changed_dirs=() changed_names=() changed_hashes=()
present=" "
for d in src/*/; do
  d="${d%/}"
  [ -f "$d/setup.py" ] || continue
  pkg="$(basename "$d")"
  present+="$pkg "
  h="$(hash_tree "$d")-$REQ_HASH"
  if stamp_ok "py-$pkg" "$h"; then continue; fi
  changed_dirs+=("$ROOT/$d"); changed_names+=("$pkg"); changed_hashes+=("$h")
done
# Packages that were installed from src/ but are gone from it.
for s in "$STAMPS"/py-*; do
  [ -f "$s" ] || continue
  pkg="${s##*/py-}"
  case "$present" in *" $pkg "*) continue ;; esac
  say "uninstalling $pkg (no longer in src/)"
  run_logged "$LOGS/pip-uninstall-$pkg.log" "pip uninstall $pkg" "$VPY" -m pip uninstall -y "$pkg"
  rm -f "$s"
done
if [ ${#changed_dirs[@]} -gt 0 ]; then
  say "installing ${changed_names[*]}"
  clean_leftovers() { local x; for x in "${changed_dirs[@]}"; do rm -rf "$x/build" "$x"/*.egg-info; done; }
  clean_leftovers   # setuptools builds in the source tree: stale build/lib would ship deleted files
  for n in "${changed_names[@]}"; do rm -f "$STAMPS/py-$n"; done
  run_logged "$LOGS/pip-packages.log" "pip install ${changed_names[*]}" \
    "$VPY" -m pip install --no-deps --no-build-isolation --force-reinstall "${changed_dirs[@]}"
  clean_leftovers
  for i in "${!changed_names[@]}"; do stamp_set "py-${changed_names[$i]}" "${changed_hashes[$i]}"; done
else
  say "Python packages up to date"
fi

bash "$ROOT/tools/setup_node_reader.sh"

# ---------------------------------------------------------------- 7. compiled kernels
# Compile every step kernel once into the user cache (vswt_common.jit: $VSWT_CACHE_DIR/numba,
# default ~/.cache/vswt/numba), so that no node compiles on its first step (a cold compile
# of the QSMC path takes tens of seconds). Again whenever the installed packages changed
# or the cache is gone.
KCACHE="$("$VPY" -c 'from vswt_common.jit import cache_dir; print(cache_dir())')"
KHASH="$(cat "$STAMPS"/py-* 2>/dev/null | sha256sum | cut -d' ' -f1)-$KCACHE"
if stamp_ok kernels "$KHASH" && [ -n "$(ls -A "$KCACHE" 2>/dev/null)" ]; then
  say "compiled kernels up to date ($KCACHE)"
else
  say "compiling the step kernels into $KCACHE (once; about a minute)"
  run_logged "$LOGS/kernels.log" "compiling the step kernels" \
    env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST AMENT_PREFIX_PATH="$VENV" \
    "$VPY" -m vswt_bringup.engine_check --warm
  stamp_set kernels "$KHASH"
fi
say "done in $((SECONDS - T0)) s (venv: ${VENV#"$ROOT"/})"
