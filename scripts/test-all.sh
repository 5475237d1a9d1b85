#!/usr/bin/env bash
# Installs everything cdpm needs and runs every test, Rust and Python, on a fresh machine.
#   bash scripts/test-all.sh
# Needs only what a Rust + Python machine has: cargo, python3 with venv/pip, a C compiler.
set -euo pipefail
cd "$(dirname "$0")/.."

# Every Rust target is built once, by `cargo test`. The `cdpm` binary (built for the CLI's
# integration tests) and the `write_fixture` example that pytest runs are taken from that
# build: `cargo build -p cdpm-cli` would resolve the dependencies' features without the
# workspace's dev-dependencies and compile clap, cdr, cdpm-analysis and the CLI again.
echo "== cargo test --workspace: build (unit, integration and doc tests; benches are compiled by clippy)"
artifacts="$(mktemp)"
trap 'rm -f "$artifacts"' EXIT
cargo test --workspace --no-run --message-format=json-render-diagnostics >"$artifacts"
executable() { # kind name: the path of the executable that the build above wrote
  python3 - "$artifacts" "$1" "$2" <<'EOF'
import json, sys
path, kind, name = sys.argv[1:]
found = [m["executable"] for m in map(json.loads, open(path))
         if m.get("reason") == "compiler-artifact" and m.get("executable")
         and m["target"]["name"] == name and kind in m["target"]["kind"]
         and not m["profile"]["test"]]
if not found:
    sys.exit(f"cargo test --no-run built no {kind} named {name}")
print(found[-1])
EOF
}
CDPM_BIN="$(executable bin cdpm)"
CDPM_WRITE_FIXTURE="$(executable example write_fixture)"
export CDPM_BIN CDPM_WRITE_FIXTURE

echo "== cargo test --workspace: run"
cargo test --workspace

echo "== Python: venv, pip install ./crates/cdpm-py[test], pytest (cdpm binary: $CDPM_BIN)"
VENV="${CDPM_VENV:-$PWD/.venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet "./crates/cdpm-py[test]"
if [ -f tests/python/requirements.txt ]; then
  "$VENV/bin/python" -m pip install --quiet -r tests/python/requirements.txt
fi
set +e
"$VENV/bin/python" -m pytest -q tests/python
rc=$?
set -e
# pytest's 5 means "collected no tests": that is a failure of this script, not a pass.
if [ "$rc" -eq 5 ]; then echo "pytest collected no tests" >&2; exit 1; fi
exit "$rc"
