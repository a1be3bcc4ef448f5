#!/usr/bin/env bash
# End to end on one machine: start `raabb serve` in the background, prove (the gate),
# write vectors, simulate the mock DUT, check its decisions on the server and locally,
# show that a faulty DUT fails the gate, stop the server. Needs raabb installed.
#   MANT=7 EXP=8 ALG=robust N=2000 BUILD=build ./run.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${BUILD:-$here/build}"
fmt=(--mant "${MANT:-7}" --exp "${EXP:-8}" --subnormals ftz --algorithm "${ALG:-robust}")
py=(python "$here/hwci.py")
export PYTHONPATH="$here${PYTHONPATH:+:$PYTHONPATH}"
rm -rf "$build" && mkdir -p "$build"

echo "== start raabb serve (any free loopback port)"
raabb serve --port 0 --drain-delay 0 --grace 10 2> "$build/serve.log" &
server=$!
stop() { kill -TERM "$server" 2>/dev/null && wait "$server" 2>/dev/null || true; }
trap stop EXIT
addr=$("${py[@]}" wait --log "$build/serve.log" --timeout 60)
echo "serving on $addr"

echo "== prove: the job goes on only if the verdict is proved"
"${py[@]}" prove --server "$addr" "${fmt[@]}" > "$build/prove.json"
python -c 'import json, sys; d = json.load(open(sys.argv[1])); print("verdict:", d["verdict"], "in", d["seconds"], "s"); sys.exit(d["verdict"] != "proved")' "$build/prove.json"

echo "== the same Prove as README.md's Python one-liner (answered from the proof cache now)"
python -c "import json, sys; from cli.client import Client; from raabb.formats import Format; v = Client('$addr').prove('${ALG:-robust}', Format(${EXP:-8}, ${MANT:-7}, 'ftz')); print(json.dumps(v.as_dict(), indent=2)); sys.exit(v.exit_code)" > "$build/prove-oneliner.json"
python -c 'import json, sys; d = json.load(open(sys.argv[1])); print("verdict:", d["verdict"], "cached:", d["cached"])' "$build/prove-oneliner.json"
if command -v grpcurl > /dev/null; then
  echo "== and with grpcurl (server reflection)"
  grpcurl -plaintext -d @ "$addr" raabb.v1.Verifier/Prove < "$here/prove-request.json" | head -n 3
else
  echo "(grpcurl not installed: its Prove command is in README.md)"
fi

echo "== vectors"
raabb vectors "${fmt[@]}" --workload hard --n "${N:-2000}" --tiny flush --out "$build/vectors"

echo "== simulate the DUT (the mock; put your simulator here)"
python "$here/tb_plain.py" "$build/vectors"

echo "== check the DUT's decisions on the server"
"${py[@]}" check --server "$addr" "$build/vectors" "$build/vectors/hit_miss.txt"

echo "== and locally"
raabb check "$build/vectors" --rtl-results "$build/vectors" "${fmt[@]}" | tail -n 2

echo "== a DUT stuck at miss on row 0 must fail the gate"
set +e
python "$here/tb_plain.py" "$build/vectors" --fault stuck0:0 --out "$build/faulty.txt" > "$build/faulty.log"
sim=$?
raabb check "$build/vectors" --rtl-results "$build/faulty.txt" "${fmt[@]}" > "$build/faulty-check.txt"
gate=$?
set -e
grep -E "^(RTL |  0: )" "$build/faulty-check.txt" || true
echo "faulty DUT: scoreboard exit $sim, raabb check exit $gate"
if [ "$gate" -eq 0 ] || [ "$sim" -eq 0 ]; then echo "the gate missed an injected fault"; exit 1; fi

echo "== stop raabb serve"
stop
trap - EXIT
echo "hardware-ci example: OK"
