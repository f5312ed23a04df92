#!/usr/bin/env bash
# The ecosystem integration job: each library in a venv of its own, then its tests in tests/integration.
#   .venv-rllib, .venv-torchrl, .venv-tianshou, .venv-zoo: one per library, as a user would have it
#   (RLlib pins gymnasium, so none of them can share the main .venv).
# CPU torch goes in first, as in scripts/setup.sh. A venv whose stamp is newer than pyproject.toml
# and this script is reused; pip's cache keeps repeated installs short.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

venv() {  # venv NAME EXTRAS
  local dir=".venv-$1" stamp=".venv-$1/.rover-rescue-installed"
  if [ -f "$stamp" ] && [ "$stamp" -nt pyproject.toml ] && [ "$stamp" -nt "$0" ]; then
    return
  fi
  [ -x "$dir/bin/python" ] || "$PY" -m venv "$dir"
  "$dir/bin/python" -m pip install -q --upgrade pip
  "$dir/bin/python" -m pip install -q "torch==2.13.0"
  "$dir/bin/python" -m pip install -q -e ".[$2]" pytest
  touch "$stamp"
}

start=$(date +%s)
for lib in rllib torchrl tianshou zoo; do
  venv "$lib" "$lib"
done
echo "integration venvs ready in $(( $(date +%s) - start )) s"
.venv-rllib/bin/python -m pytest -q -p no:cacheprovider tests/integration/test_rllib.py
.venv-torchrl/bin/python -m pytest -q -p no:cacheprovider tests/integration/test_torchrl.py
.venv-tianshou/bin/python -m pytest -q -p no:cacheprovider tests/integration/test_tianshou.py
.venv-zoo/bin/python -m pytest -q -p no:cacheprovider tests/integration/test_rl_zoo.py
echo "integration job done in $(( $(date +%s) - start )) s"
