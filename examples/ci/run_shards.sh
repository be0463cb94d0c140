#!/usr/bin/env bash
# The CI example's shards, one after another on this machine, then merged into one report:
#
#   examples/ci/run_shards.sh [CASES [OUT [REGRESS-FLAGS...]]]
#
# CASES defaults to examples/regression/cases.toml, OUT to out/shards; each shard's report goes
# to OUT/shard-I and the merged one to OUT/merged (both replaced when they hold an earlier
# phongpack report). Flags after OUT go to every regress (e.g. --baselines DIR). SHARDS (default 4)
# sets the number of shards, PHONGPACK the command (default: phongpack).
# Exit status: 0 every case passed, 1 one failed (every shard still runs), 2 bad input.
set -uo pipefail
cases=${1:-examples/regression/cases.toml}
out=${2:-out/shards}
shift $(( $# < 2 ? $# : 2 ))
shards=${SHARDS:-4}
read -r -a phongpack <<< "${PHONGPACK:-phongpack}"
mkdir -p "$out"
status=0
reports=()
for ((i = 1; i <= shards; i++)); do
  "${phongpack[@]}" regress "$cases" --shard "$i/$shards" --report "$out/shard-$i" "$@"
  code=$?
  if [ "$code" -ge 2 ]; then exit "$code"; fi   # bad input: the other shards would say the same
  if [ "$code" -gt "$status" ]; then status=$code; fi
  reports+=("$out/shard-$i")
done
"${phongpack[@]}" report merge "$out/merged" "${reports[@]}" --overwrite
code=$?
if [ "$code" -ge 2 ]; then exit "$code"; fi
if [ "$code" -gt "$status" ]; then status=$code; fi
exit "$status"
