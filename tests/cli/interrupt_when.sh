#!/bin/sh
# Runs a command and sends it SIGINT once FILE exists (a frame written, a port announced), so that
# a test of Ctrl-C does not depend on how long the command takes to start on a loaded machine.
# Gives up after 240 s without FILE (SIGINT then too, exit status 124). Passes the command's
# output through; exit status the command's.
#   interrupt_when.sh FILE COMMAND [ARG...]
set -u
file=$1
shift
rm -f "$file"
"$@" &
pid=$!
i=0
while [ ! -e "$file" ]; do
  if ! kill -0 "$pid" 2>/dev/null; then
    wait "$pid"
    exit $?
  fi
  if [ "$i" -ge 480 ]; then
    echo "interrupt_when.sh: $file did not appear in 240 s" >&2
    kill -INT "$pid"
    wait "$pid"
    exit 124
  fi
  i=$((i + 1))
  sleep 0.5
done
kill -INT "$pid"
wait "$pid"
