#!/usr/bin/env bash
# Runs two motodyn binaries on the same set of cases and compares every file they write and
# their stdout byte for byte (`cmp`): the check that a refactor or a speed-up changed no
# result. Usage: bench/same_outputs.sh OLD_BINARY NEW_BINARY [WORK_DIR]
#
# The cases: the five presets on dry, wet, snow and ice; the paper runs at rtol 1e-11; a run
# with its figures (PNG and SVG); a run with tire relaxation; every scenario in scenarios/;
# a CSV route; three WMTC rides; a run that fails on its step budget (exit 1); a
# 1000-case sweep on 2 threads; `advise` on the paper's ICE motorcycle.
set -u
old=${1:?usage: bench/same_outputs.sh OLD_BINARY NEW_BINARY [WORK_DIR]}
new=${2:?usage: bench/same_outputs.sh OLD_BINARY NEW_BINARY [WORK_DIR]}
work=${3:-$(mktemp -d)}
mkdir -p "$work"
root=$(cd "$(dirname "$0")/.." && pwd)
cases=()
for p in paper-icem paper-em scooter-125 naked-650 e-scooter-31kw; do
  for s in dry wet snow ice; do
    cases+=("run --preset $p --surface $s --no-plots")
  done
done
cases+=("run --preset paper-icem --surface dry --rtol 1e-11 --no-plots")
cases+=("run --preset paper-em --surface wet --rtol 1e-11 --no-plots")
cases+=("run --preset paper-icem --surface wet")
cases+=("run --preset paper-icem --surface wet --set tire.relaxation_length_m=0.2 --no-plots")
cases+=("run --preset paper-icem --surface dry --set run.max_steps=50 --no-plots")
for f in "$root"/scenarios/*.toml; do
  cases+=("run $f --no-plots")
done
cases+=("run --preset naked-650 --route $root/scenarios/route-bends.csv --no-plots")
cases+=("cycle wmtc-part1 --preset scooter-125 --no-plots")
cases+=("cycle wmtc-part2 --preset e-scooter-31kw --no-plots")
cases+=("cycle wmtc-part3 --preset naked-650 --no-plots")
cat > "$work/sweep.toml" <<'TOML'
format = 1
[base]
preset = "paper-icem"
[axes]
surface = ["dry", "wet", "snow", "ice"]
"body.mass_kg" = { from = 150.0, to = 249.9, count = 250 }
TOML
cases+=("sweep $work/sweep.toml --threads 2")
cases+=("advise --preset paper-icem")
differ=0
i=0
for c in "${cases[@]}"; do
  i=$((i + 1))
  for side in old new; do
    bin=$old
    [ "$side" = new ] && bin=$new
    # both write to the same directory (stdout names it), kept under old/ and new/ after
    d="$work/$side/$i"
    rm -rf "$d" "$work/out"
    mkdir -p "$work/$side"
    # shellcheck disable=SC2086
    (cd "$root" && "$bin" $c --out "$work/out" > "$d.stdout" 2> "$d.stderr"; echo "exit $?" >> "$d.stdout")
    if [ -e "$work/out" ]; then mv "$work/out" "$d"; else mkdir "$d"; fi
    # a sweep's rate is the machine's, not a result
    sed -i -E 's/in [0-9.]+ s \([0-9]+ cases\/s\)/in (time)/' "$d.stdout"
  done
  if ! diff -r "$work/old/$i" "$work/new/$i" > /dev/null || ! cmp -s "$work/old/$i.stdout" "$work/new/$i.stdout"; then
    echo "DIFFERENT: $c  ($work/old/$i, $work/new/$i)"
    differ=$((differ + 1))
  fi
done
echo "$i cases, $differ different (outputs in $work)"
[ "$differ" -eq 0 ]
