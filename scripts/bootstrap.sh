#!/usr/bin/env bash
# Idempotent set-up, sourced by scripts/sweep.sh and scripts/test.sh:
# Debian's LIGGGHTS + OpenMPI, OpenFOAM (v1912, for `granuflow check-case`), and granuflow
# (editable) in ./.venv.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

apt_install() {
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  echo "bootstrap: apt-get install $*" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

missing=()
command -v liggghts >/dev/null 2>&1 || missing+=(liggghts)
command -v mpirun >/dev/null 2>&1 || missing+=(openmpi-bin)
# OpenFOAM validates generated CFDEM cases offline (measured here: 11.5 s incl. apt-get update).
command -v foamDictionary >/dev/null 2>&1 || missing+=(openfoam)
python3 -c "import venv, ensurepip" >/dev/null 2>&1 || missing+=(python3-venv)
[ ${#missing[@]} -eq 0 ] || apt_install "${missing[@]}"

if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv" >&2
  # System site packages: reuse what the machine already has (numpy, scipy, ...).
  python3 -m venv --system-site-packages .venv
fi
stamp=".venv/.granuflow-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "bootstrap: pip install -e .[test,workflow]" >&2
  .venv/bin/python -m pip install -q --disable-pip-version-check -e ".[test,workflow]"
  touch "$stamp"
fi
export PATH="$ROOT/.venv/bin:$PATH"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# Debian's OpenFOAM tools need only this of OpenFOAM's environment (its bashrc prints errors).
export WM_PROJECT_DIR="${WM_PROJECT_DIR:-/usr/share/openfoam}"
