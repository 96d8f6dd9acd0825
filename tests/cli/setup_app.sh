#!/bin/sh
# docs/SETUP.md step 7 on the virtual hardware: `flowput serve` as there (the live calibration and
# its table model from step 4, the models of step 6) on a free loopback port, then one of the two
# apps as there, against it, for 20 s. Prints both outputs; exit status the app's (serve's when
# it does not start).
#   setup_app.sh FLOWPUT PYTHON3 PYTHONPATH SOURCE_DIR SETUP_DIR SCENARIO APP MODEL NAME
# MODEL: the shipped shape (models/MODEL.ply, its regions); NAME: the app's name for it.
set -u
flowput=$1 python=$2 pypath=$3 src=$4 dir=$5 scenario=$6 app=$7 model=$8 name=$9
port_file=$dir/port_$app
log=$dir/serve_$app.log
rm -f "$port_file"
"$flowput" serve --source "sim:$scenario" --calibration "$dir/calib.yaml" --table-model "$dir/calib_table_model.bin" \
  --render "$dir/frames_$app" --listen 127.0.0.1:0 --port-file "$port_file" \
  --model "$name=$dir/models/$model.ply" --regions "$name=$src/scenarios/regions/$model.regions.json" >"$log" 2>&1 &
pid=$!
stop() {
  kill -INT "$pid" 2>/dev/null
  wait "$pid"
  echo "--- serve:"
  cat "$log"
}
i=0
while [ ! -s "$port_file" ]; do
  if ! kill -0 "$pid" 2>/dev/null || [ "$i" -ge 240 ]; then
    echo "serve did not start"
    stop
    exit 1
  fi
  sleep 0.5
  i=$((i + 1))
done
PYTHONPATH=$pypath "$python" "$src/python/apps/$app.py" --address "127.0.0.1:$(cat "$port_file")" \
  --model "$dir/models/$model.ply" --seconds 20 2>&1
status=$?
stop
exit $status
