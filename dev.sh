#!/usr/bin/env bash
# One entry point for a fresh machine: sets everything up, then runs a job.
#   bash dev.sh demo   — the main job on the shipped five-room domain
#   bash dev.sh test   — the whole test suite
#   bash dev.sh setup  — only the set-up (a .venv with rltops[all,dev], and Graphviz's `dot`)
set -euo pipefail
cd "$(dirname "$0")"

VENV="${RLTOPS_VENV:-.venv}"
PYTHON="${PYTHON:-python3}"

torch_requirement() {
    # the deep extra's pin, read from pyproject.toml (one place says which torch)
    grep -o '"torch==[^"]*"' pyproject.toml | head -n 1 | tr -d '"'
}

setup() {
    if [ ! -x "$VENV/bin/python" ]; then
        echo "dev.sh: creating $VENV" >&2
        if ! "$PYTHON" -m venv "$VENV" 2>/dev/null; then
            rm -rf "$VENV"
            "$PYTHON" -m pip install --quiet virtualenv
            "$PYTHON" -m virtualenv --quiet "$VENV"
        fi
    fi
    local stamp="$VENV/.rltops-installed"
    if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
        echo "dev.sh: installing rltops[all,dev] into $VENV" >&2
        "$VENV/bin/python" -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
        # torch first, pinned: the CPU build on disk. Installed after (or beside) a package that
        # asks for torch without the pin, pip would fetch a CUDA build of several GB instead.
        "$VENV/bin/python" -m pip install --quiet "$(torch_requirement)"
        "$VENV/bin/python" -m pip install --quiet -e '.[all,dev]'
        touch "$stamp"
    fi
    if ! command -v dot >/dev/null 2>&1; then
        if command -v apt-get >/dev/null 2>&1; then
            echo "dev.sh: installing Debian's graphviz for the dot program" >&2
            local sudo=""
            if [ "$(id -u)" != 0 ] && command -v sudo >/dev/null 2>&1; then sudo="sudo"; fi
            $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq >/dev/null \
                && $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq graphviz >/dev/null \
                || echo "dev.sh: could not install graphviz; pictures other than DOT are skipped" >&2
        else
            echo "dev.sh: no apt-get; install Graphviz for SVG/PNG pictures" >&2
        fi
    fi
}

demo() {
    # The paper's gridworld end to end: plan (Figures 3 and 4), learn room 4 (experiment 1),
    # re-use its behaviours for room 3 (experiment 2), then run the learnt behaviour greedily.
    local rl="$VENV/bin/rltops"
    "$rl" check domains/*.tops
    "$rl" plan domains/five_rooms.tops --goal room4 --render out/five_rooms_room4.svg
    "$rl" plan domains/five_rooms.tops --goal room3 --render out/five_rooms_room3.svg
    "$rl" learn domains/five_rooms.tops --goal room4 --save out/q-room4 --out out/learn-room4
    "$rl" learn domains/five_rooms.tops --goal room3 --load out/q-room4 --save out/q-room3 \
        --out out/learn-room3
    "$rl" run domains/five_rooms.tops --goal room3 --load out/q-room3 --start 3,2
    echo "dev.sh: pictures, curves and Q-modules are in out/" >&2
}

tests() {
    "$VENV/bin/python" -m pytest -n 2 "$@"
}

cmd="${1:-demo}"
shift || true
case "$cmd" in
    setup) setup ;;
    demo) setup; demo ;;
    test) setup; tests "$@" ;;
    *) echo "usage: bash dev.sh [setup|demo|test]" >&2; exit 2 ;;
esac
