#!/usr/bin/env bash
# The package as a user gets it: a wheel built from a copy of the checkout, installed (not
# editable) into a fresh virtual environment, run from a folder outside the checkout with no map
# on the search path. The shipped scenarios must come from the package (run by name, listed) and
# the papers' commands must run the stand-ins' own settings; with the sample maps beside the
# checkout, `run vc2006 --map-dir` and `maps fetch` (from a server on 127.0.0.1) are run too.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
server=""
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "wheel_check: FAILED: $*" >&2
  exit 1
}
start=$SECONDS

# build from a copy: the checkout gets no build/ or egg-info of this build
mkdir "$work/src"
cp -r "$repo/pyproject.toml" "$repo/README.md" "$repo/rescue_des" "$repo/scenarios" "$work/src/"
for extra in "$repo"/LICEN[CS]E*; do if [ -e "$extra" ]; then cp "$extra" "$work/src/"; fi; done
find "$work/src" -name __pycache__ -prune -exec rm -rf {} +
python3 -m venv "$work/venv"
py="$work/venv/bin/python"
"$py" -m pip install --quiet --upgrade pip
"$py" -m pip wheel --quiet --no-deps -w "$work/dist" "$work/src"
wheel="$(ls "$work"/dist/rescue_des-*.whl)"
"$py" - "$wheel" <<'EOF' || fail "the wheel lacks its scenarios or map manifest"
import sys, zipfile
names = zipfile.ZipFile(sys.argv[1]).namelist()
need = ["rescue_des/scenarios/vc2006.toml", "rescue_des/scenarios/belbic_vc.toml", "rescue_des/data/rcrs-maps.json"]
missing = [n for n in need if n not in names]
stray = [n for n in names if n.startswith("scenarios/")]
sys.exit(f"missing {missing}, stray {stray}" if missing or stray else 0)
EOF
"$py" -m pip install --quiet "$wheel"
rm -rf "$work/src"  # nothing of the checkout's copy may be what runs

# a folder outside the checkout, a home with no maps, no map search path from the environment
mkdir -p "$work/run/here" "$work/home"
cd "$work/run/here"
rd() {
  env -u RESCUE_DES_MAPS -u RESCUE_DES_MAPS_URL -u PYTHONPATH HOME="$work/home" XDG_DATA_HOME="$work/home/share" \
    "$work/venv/bin/rescue-des" "$@"
}
where="$(env -u PYTHONPATH "$py" -c 'import rescue_des; print(rescue_des.__file__)')"
case "$where" in "$work/venv/"*) ;; *) fail "rescue_des imported from $where, not the installed wheel" ;; esac

rd scenario list >list.txt
grep -q "vc2006_belbic" list.txt && grep -q "belbic_vc" list.txt || fail "scenario list: $(cat list.txt)"
rd run --cycles 3 --no-record --json >default.json
grep -q '"scenario": "virtual_city"' default.json || fail "run: $(cat default.json)"
rd run belbic_vc --cycles 3 --no-record --json >by_name.json
grep -q '"scenario": "belbic_vc"' by_name.json || fail "run belbic_vc: $(cat by_name.json)"
if rd run vc2006 --no-record 2>missing.txt; then fail "run vc2006 ran without its map"; fi
grep -q "'vc-legacy' not found" missing.txt && grep -q "maps fetch VC-legacy" missing.txt ||
  fail "run vc2006 without its map: $(cat missing.txt)"

tiny=(--runs 2 --landscape-seeds 0 --record none --cycles 5 --jobs 1)
rd reproduce belbic "${tiny[@]}" --out belbic >belbic.txt
grep -q "On the generated stand-in" belbic.txt || fail "reproduce belbic: $(head -5 belbic.txt)"
grep -q "Setting: 2 ambulance teams, 4 police (1 free), 5 fire brigades" belbic.txt ||
  fail "reproduce belbic ran another setting: $(grep Setting belbic.txt)"
rd reproduce prl "${tiny[@]}" --out prl >prl.txt
grep -q "On the generated stand-in" prl.txt && grep -q "virtual_city_b" prl.txt ||
  fail "reproduce prl: $(head -5 prl.txt)"
echo "wheel_check: shipped scenarios, run by name, reproduce belbic (2 AT / 4 PF / 5 FB) and prl (two stand-ins): ok"

maps="$repo/../shared/maps"
if [ -f "$maps/vc-legacy/node.bin" ] && [ -f "$maps/test-gml/map.gml" ]; then
  rd run vc2006 --map-dir "$maps" --cycles 3 --no-record --json >vc2006.json
  grep -q '"scenario": "vc2006"' vc2006.json || fail "run vc2006 --map-dir: $(cat vc2006.json)"
  # maps fetch from a mirror on 127.0.0.1: the server's test map at its pinned commit
  mirror="$work/mirror/0680463a4186f440fd615407c26fde3ee26a7a3b/maps/test/map"
  mkdir -p "$mirror"
  cp "$maps/test-gml/map.gml" "$maps/test-gml/scenario.xml" "$mirror/"
  port="$("$py" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
  "$py" -m http.server --bind 127.0.0.1 --directory "$work/mirror" "$port" >/dev/null 2>&1 &
  server=$!
  for _ in $(seq 50); do
    "$py" -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$port/')" 2>/dev/null && break
    sleep 0.1
  done
  rd maps fetch test-gml --base-url "http://127.0.0.1:$port" >fetch.txt
  grep -q "SHA-256 checked" fetch.txt || fail "maps fetch: $(cat fetch.txt)"
  rd maps list >maps.txt
  grep -q "installed at $work/home/share/rescue_des/maps/test-gml" maps.txt || fail "maps list: $(cat maps.txt)"
  printf '[map]\nformat = "gml"\npath = "test-gml"\n' >on_fetched.toml
  rd map info on_fetched.toml --json >info.json
  grep -q '"buildings": 37' info.json || fail "map info on the fetched map: $(cat info.json)"
  echo "wheel_check: run vc2006 --map-dir, maps fetch (127.0.0.1), maps list, the fetched map found: ok"
else
  echo "wheel_check: run vc2006 --map-dir and maps fetch skipped (no sample maps at $maps)"
fi
echo "wheel_check: passed in $((SECONDS - start)) s"
