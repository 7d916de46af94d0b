#!/usr/bin/env bash
# Idempotent bootstrap: .venv with the pinned lock, the CMake include-path fix-up, colcon build.
# A second run with nothing changed only hashes the sources and exits.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv"
say() { printf '[setup] %s\n' "$*"; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }

# --- what the machine must have -------------------------------------------------------------
pick_python() {
  local c
  # 3.11 at least: the pinned netCDF4 and pyproj wheels (forecast inputs) start there.
  for c in ${PYTHON:-} python3.12 python3.11 python3.13 python3; do
    if command -v "$c" >/dev/null 2>&1 &&
       "$c" -c 'import sys; sys.exit(0 if (3, 11) <= sys.version_info[:2] <= (3, 13) else 1)' 2>/dev/null &&
       "$c" -c 'import venv, ensurepip' 2>/dev/null; then
      command -v "$c"; return 0
    fi
  done
  return 1
}
command -v cmake >/dev/null 2>&1 || die "cmake not found: install it (Debian: apt-get install cmake)"
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 ||
  die "no C compiler found: install one (Debian: apt-get install build-essential)"
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 ||
  die "no C++ compiler found: install one (Debian: apt-get install g++)"

# --- nothing changed since the last complete setup: done ---------------------------------------
# Every script runs this file first: hashing the sources cost each mission.sh 0.8 s. A file
# edited, added or removed under src/ (its folder's mtime), the lock or this script is newer
# than the marker of the last setup that completed, which is stamped when that setup began.
READY="$ROOT/build/.setup-complete"
if [[ -f "$READY" && -x "$VENV/bin/python" && -d "$ROOT/install" ]] &&
   [[ -z "$(find src requirements.txt scripts/setup.sh -newer "$READY" -print -quit 2>/dev/null)" ]]; then
  say "ready (nothing changed since $(date -r "$READY" '+%F %T'))"
  exit 0
fi
mkdir -p "$ROOT/build"
STARTED="$(mktemp "$ROOT/build/.setup-started.XXXXXX")"
trap 'rm -f "$STARTED"' EXIT

# --- venv and pinned requirements ------------------------------------------------------------
if [[ ! -x "$VENV/bin/python" ]]; then
  PY="$(pick_python)" || die "no usable Python: need CPython 3.11 to 3.13 with venv and ensurepip (Debian: apt-get install python3 python3-venv), or set PYTHON=/path/to/python3.X"
  say "creating $VENV with $PY ($("$PY" --version 2>&1))"
  "$PY" -m venv "$VENV"
fi
REQ_HASH="$(sha256sum requirements.txt | cut -d' ' -f1)"
if [[ "$(cat "$VENV/.requirements.sha256" 2>/dev/null || true)" != "$REQ_HASH" ]]; then
  say "installing pinned requirements (requirements.txt)"
  # uv (pinned) installs the same lock in a third of pip's time (measured 37 s against 108 s
  # on a 2-core machine; the suite's 20-minute budget counts the bootstrap); pip when uv
  # cannot be had. Either installs requirements.txt and checks its dependencies. Copies, not
  # uv's default hard links into its cache: the fix-up below edits installed files.
  if "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check uv==0.13.8 &&
     "$VENV/bin/uv" pip install --quiet --link-mode copy --python "$VENV/bin/python" \
       -r requirements.txt; then
    :
  else
    say "uv unavailable or failed: installing with pip"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip==23.2.1 >/dev/null 2>&1 || true
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt
  fi
  echo "$REQ_HASH" > "$VENV/.requirements.sha256"
fi
# Bytecode, once per lock: uv writes none, and where PYTHONDONTWRITEBYTECODE is set (as on CI
# hosts) nothing ever does, so every node process compiled some 400 modules at each start
# (2.4 CPU-s of a 4-agent mission's 3.5 per agent; a test mission took 21 s against 12 s with
# bytecode). Some packages ship files for other Pythons that do not compile: not an error.
if [[ "$(cat "$VENV/.bytecode.sha256" 2>/dev/null || true)" != "$REQ_HASH" ]]; then
  say "compiling the venv's bytecode"
  "$VENV/bin/python" -m compileall -q -j 0 "$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" >/dev/null 2>&1 || true
  echo "$REQ_HASH" > "$VENV/.bytecode.sha256"
fi

# --- CMake fix-up: the wheels name the include dirs of the machine they were built on ----------
"$VENV/bin/python" - "$VENV" <<'PY'
import glob, os, re, sys, sysconfig
import numpy
venv = sys.argv[1]
py_inc = sysconfig.get_paths()['include']
np_inc = numpy.get_include()
# Any other machine's or venv's include dirs (the wheels' build hosts, or a venv this one was
# copied from), not only /opt/python/...
pat_py = re.compile(r'/[^;"]*?/include/python3\.\d+')
pat_np = re.compile(r'/[^;"]*?/numpy/_core/include')
fixed = 0
for path in glob.glob(f'{venv}/share/*/cmake/*rosidl_generator_pyExport.cmake'):
    text = open(path).read()
    new = pat_np.sub(np_inc, pat_py.sub(py_inc, text))
    if new != text:
        # A new file, renamed over: never write through a link into a package cache.
        with open(path + '.fixed', 'w') as f:
            f.write(new)
        os.replace(path + '.fixed', path)
        fixed += 1
if fixed:
    print(f'[setup] fixed include paths in {fixed} CMake export files')
PY

# --- a browser for the live web viewer's test (test_responder_screen) only -------------------
# Debian's chromium, driven by the pinned playwright (no browser download). Only as root with
# apt-get; elsewhere, or when it fails, that one test is skipped and says why. SPILL_BROWSER=0
# skips this step.
if [[ ${SPILL_BROWSER:-1} != 0 && ! -x /usr/bin/chromium && $(id -u) == 0 ]] &&
   command -v apt-get >/dev/null 2>&1; then
  mkdir -p "$ROOT/build"
  say "installing Debian chromium for the web viewer test (SPILL_BROWSER=0 skips this)"
  if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends chromium \
      >"$ROOT/build/apt-chromium.log" 2>&1; then
    (apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
      --no-install-recommends chromium) >>"$ROOT/build/apt-chromium.log" 2>&1 ||
      say "chromium could not be installed (build/apt-chromium.log): the browser test will be skipped"
  fi
fi

# --- colcon build, only the packages whose sources changed --------------------------------------
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export PATH="$VENV/bin:$PATH"
STAMPS="$ROOT/build/.source-hashes"
mkdir -p "$STAMPS"
changed=()
for pkgxml in src/*/package.xml; do
  pkg="$(basename "$(dirname "$pkgxml")")"
  h="$(find "src/$pkg" -type f ! -path '*/__pycache__/*' ! -name '*.pyc' -print0 | sort -z |
       xargs -0 sha256sum | sha256sum | cut -d' ' -f1)"
  if [[ "$(cat "$STAMPS/$pkg" 2>/dev/null || true)" != "$h" || ! -d "install/$pkg" ]]; then
    changed+=("$pkg")
  fi
  echo "$h" > "$STAMPS/$pkg.new.$$"
done
if ((${#changed[@]})); then
  say "colcon build: ${changed[*]}"
  # Executables a package no longer has (moved to another package) must not linger.
  for pkg in "${changed[@]}"; do
    grep -q '<build_type>ament_python</build_type>' "src/$pkg/package.xml" && rm -rf "install/$pkg/lib/$pkg"
  done
  if ! colcon --log-base build/log build --symlink-install --base-paths src \
      --packages-select "${changed[@]}" \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
        -Dpybind11_DIR="$("$VENV/bin/python" -m pybind11 --cmakedir)" \
      --event-handlers console_cohesion- status- summary+ > build/colcon.log 2>&1; then
    tail -40 build/colcon.log >&2
    die "colcon build failed (full log: build/colcon.log)"
  fi
  # The project's own modules too (their __pycache__ is beside the sources, ignored by git).
  for pkg in "${changed[@]}"; do
    if [[ -d "build/$pkg/$pkg" ]]; then
      "$VENV/bin/python" -m compileall -q "build/$pkg/$pkg" >/dev/null || die "$pkg does not compile"
    fi
  done
  for pkg in "${changed[@]}"; do mv "$STAMPS/$pkg.new.$$" "$STAMPS/$pkg"; done
fi
rm -f "$STAMPS"/*.new."$$"  # this setup's own: another may be hashing beside it
mv -f "$STARTED" "$READY"
say "ready ($(ls -d install/*/ 2>/dev/null | wc -l) packages in install/)"
